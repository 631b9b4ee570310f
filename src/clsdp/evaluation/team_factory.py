"""Build the evaluated team of a method from its training run (picklable, for worker processes)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from clsdp.config import ExperimentConfig
from clsdp.evaluation.team import Team, team_for

METHOD_LABELS = {"clsdp": "CLS-DP (ours)", "wo_cls": "Ours w/o CLS", "dp": "DP", "large_dp": "LargeDP",
                 "state_dp": "State-only DP (diagnostic)"}


NO_PRIOR = "no prior"


def encoder_description(cfg: ExperimentConfig) -> str:
    """The prior encoders' name, or, for methods without a prior, the policy's image encoder."""
    if cfg.prior_encoder_name != "none":
        return cfg.prior_encoder_name
    if cfg.action_expert.observation == "state":
        return f"{NO_PRIOR}; no image: privileged object poses"
    return f"{NO_PRIOR}; image {cfg.action_expert.image_encoder.name}(trained)"


@dataclass(frozen=True)
class TeamFactory:
    """Calling it loads the run's checkpoints into a `Team` (done once per worker process)."""

    run_dir: Path
    method: str
    num_agents: int
    sampler: str | None = None
    num_inference_steps: int | None = None
    latent_from: str = "sample"
    """CLS-DP only: z sampled from the prior (the method) or its mean (an analysis)."""

    def __call__(self) -> Team:
        from clsdp.training.checkpoint import load_team_policies

        policies = load_team_policies(self.run_dir, self.method, self.num_agents, self.sampler, self.num_inference_steps)
        for policy in policies if isinstance(policies, list) else []:
            policy.agent.latent_from = self.latent_from
        return team_for(policies, self.num_agents)

    def describe(self) -> dict:
        """Preset, encoder name and parameter counts of the run (loads it, so a bad run fails early)."""
        from clsdp.config import is_centralized
        from clsdp.training.checkpoint import latest_checkpoint, policy_run_dir, read_checkpoint_config, training_only_parameters

        team = self()
        first = policy_run_dir(self.run_dir, self.method, None if is_centralized(self.method) else 0)
        cfg = read_checkpoint_config(latest_checkpoint(first))[0]
        return {
            "preset": cfg.preset,
            "encoder": encoder_description(cfg),
            "deployment_parameters": team.parameter_count(),
            "training_only_parameters": training_only_parameters(self.run_dir, self.method, self.num_agents),
        }
