"""`JointPolicyMethod`: what every centralized image-method baseline shares (DP, Dense Policy,
Global GauDP-lite): no latent, the centralized baselines' image feature width
(`ExperimentConfig.centralized_image_feature_dim`, else the action expert's), and the joint
normalizer (normalizer/joint) of the joint windows."""

from __future__ import annotations

import dataclasses

from clsdp.config import ExperimentConfig
from clsdp.methods.spec import MethodSpec
from clsdp.models.centralized import joint_normalizer_dims


class JointPolicyMethod(MethodSpec):
    """One policy over every agent's observation that outputs the joint action."""

    centralized = True

    def configure(self, preset: ExperimentConfig) -> ExperimentConfig:
        feature = preset.centralized_image_feature_dim or preset.action_expert.image_feature_dim
        expert = preset.action_expert.without_latent(image_feature_dim=feature)
        return dataclasses.replace(preset, action_expert=expert, method=self.name)

    def check_config(self, cfg: ExperimentConfig) -> None:
        super().check_config(cfg)
        if cfg.action_expert.use_latent:
            raise ValueError(f"method {self.name!r} has no latent: build its config with configure()")

    def normalizer_dims(self, cfg: ExperimentConfig) -> dict[str, int]:
        return joint_normalizer_dims(cfg.action_expert)
