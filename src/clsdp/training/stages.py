"""The two CLS-DP stages as `Stage`s of the shared loop.

* `contextualizer_stage`: the CVAE, loss = beta(step) * KL + reconstruction, beta warmed up
  linearly over the first `kl_warmup_fraction` of the steps.
* `action_expert_stage`: the diffusion policy of the config's method, loss = masked
  noise-prediction MSE: for `clsdp` the action-expert with the frozen prior of a stage-1
  checkpoint (EMA weights); for `wo_cls` the same expert without a latent; for `dp` /
  `large_dp` the centralized `CentralizedDP` over the joint data (no stage 1 for these three).
"""

from __future__ import annotations

from pathlib import Path

from clsdp.config import ExperimentConfig, is_centralized
from clsdp.data.normalizer import Normalizer
from clsdp.models.action_expert import ActionExpert, CLSDPAgent
from clsdp.models.centralized import CentralizedDP
from clsdp.models.contextualizer import Contextualizer, kl_beta_at
from clsdp.training.checkpoint import load_contextualizer
from clsdp.training.loop import Stage

STAGES = ("contextualizer", "action-expert")


def contextualizer_stage(cfg: ExperimentConfig, normalizer: Normalizer) -> Stage:
    model = Contextualizer(cfg.contextualizer, normalizer)
    ctx_cfg = cfg.contextualizer
    return Stage(
        name="contextualizer", model=model, train=cfg.stage1,
        loss_kwargs=lambda step, total: {"kl_beta": kl_beta_at(step, total, ctx_cfg)},
    )


def action_expert_stage(cfg: ExperimentConfig, normalizer: Normalizer, contextualizer_ckpt: Path | None) -> Stage:
    """Needs `contextualizer_ckpt` exactly for `clsdp` (the latent-conditioned expert)."""
    if is_centralized(cfg.method):
        if contextualizer_ckpt is not None:
            raise ValueError(f"method {cfg.method!r} uses no contextualizer")
        return Stage(name="action-expert", model=CentralizedDP(cfg.action_expert, normalizer), train=cfg.stage2)
    prior, extra = None, {}
    if cfg.action_expert.use_latent:
        if contextualizer_ckpt is None:
            raise ValueError("the action-expert stage needs a trained contextualizer checkpoint")
        ctx = load_contextualizer(contextualizer_ckpt, cfg.dims.num_agents, cfg.dims.action_dim)
        ctx_dims, ours = ctx.config.dims, cfg.dims
        if ctx.config.latent_dim != cfg.action_expert.latent_dim or ctx_dims.history != ours.history:
            raise ValueError(f"{contextualizer_ckpt}: latent dim / history differ from the action-expert config")
        prior, extra = ctx.prior, {"contextualizer_checkpoint": str(contextualizer_ckpt)}
    model = CLSDPAgent(ActionExpert(cfg.action_expert, normalizer), prior)
    return Stage(name="action-expert", model=model, train=cfg.stage2, extra_config=extra)


def build_stage(name: str, cfg: ExperimentConfig, normalizer: Normalizer, contextualizer_ckpt: Path | None) -> Stage:
    if name == "contextualizer":
        if cfg.method != "clsdp":
            raise ValueError(f"method {cfg.method!r} has no contextualizer stage; train only the action-expert")
        return contextualizer_stage(cfg, normalizer)
    if name == "action-expert":
        return action_expert_stage(cfg, normalizer, contextualizer_ckpt)
    raise ValueError(f"unknown stage {name!r}; choose one of {STAGES}")

