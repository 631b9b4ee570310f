"""The per-agent diffusion action-expert that CLS-DP, "w/o CLS" and the state-only diagnostic share.

`PerAgentExpertMethod` builds one `CLSDPAgent` (action-expert, plus the frozen prior when the
config has a latent) per agent and deploys it as a `CLSDPPolicy` that reads only its own view.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import torch
from torch import nn

from clsdp.config import ExperimentConfig
from clsdp.methods.spec import POLICY_STAGE, DeploySettings, MethodSpec, StageModel
from clsdp.models.action_expert import ActionExpert, CLSDPAgent
from clsdp.models.contextualizer import ContextualizerPrior
from clsdp.models.parameters import count_parameters
from clsdp.models.policy import CLSDPPolicy
from clsdp.normalizer import Normalizer


class PerAgentExpertMethod(MethodSpec):
    """Decentralized: one action-expert per agent on its own camera, joints and the instruction."""

    def without_latent(self, preset: ExperimentConfig, **expert_changes: Any) -> ExperimentConfig:
        """The preset's action-expert with no latent (no prior, no cross-attention), tagged as this method."""
        expert = preset.action_expert.without_latent(**expert_changes)
        return dataclasses.replace(preset, action_expert=expert, method=self.name)

    def check_config(self, cfg: ExperimentConfig) -> None:
        super().check_config(cfg)
        if cfg.action_expert.use_latent:
            raise ValueError(f"method {self.name!r} has no latent: build its config with configure()")

    def build_agent(self, cfg: ExperimentConfig, normalizer: Normalizer, prior: ContextualizerPrior | None) -> StageModel:
        """The action-expert stage around `prior` (None: no latent)."""
        return StageModel(CLSDPAgent(ActionExpert(cfg.action_expert, normalizer), prior))

    def build(self, stage: str, cfg: ExperimentConfig, normalizer: Normalizer, previous: nn.Module | None = None,
              load_pretrained: bool = True) -> StageModel:
        self.check_stage(stage)
        return self.build_agent(cfg, normalizer, None)

    def make_policy(self, model: nn.Module, settings: DeploySettings) -> CLSDPPolicy:
        model.latent_from = settings.latent_from
        return CLSDPPolicy(model, settings.sampler, settings.num_inference_steps)

    def parameter_breakdown(self, cfg: ExperimentConfig) -> dict[str, Any]:
        with torch.device("meta"):
            stage = self.build(POLICY_STAGE, cfg, Normalizer.identity(self.normalizer_dims(cfg)), load_pretrained=False)
        expert = stage.model.expert
        e = cfg.action_expert
        return {
            "sizes": {"unet_down_dims": list(e.unet.down_dims), "image_feature_dim": e.image_feature_dim},
            "action_expert.image_encoder": count_parameters(expert.image_encoder),
            "action_expert.unet": count_parameters(expert.unet),
            "total": count_parameters(expert),
        }
