"""2D and 3D Dense Policy (Su et al., ICCV 2025): one centralized policy over every agent that
expands the joint action chunk (H, N * d_a) coarse-to-fine with a shared non-causal transformer
(`clsdp.models.dense_policy`). One stage, trained on the joint windows (normalizer/joint),
deployed under <run>/joint/. The 2D variant reads every head camera with DP's image encoder, the
3D one the global point cloud with DP3's PointNet; both read every agent's qpos. The head's sizes
are `ExperimentConfig.dense_policy`; see docs/methods/dense_policy.md.

Not a diffusion model: inference is ceil(log2 H) deterministic encoder passes, so a deployment
sampler or step count (`DeploySettings`) is refused rather than ignored.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Any, ClassVar

import torch
from torch import nn

from clsdp.config import ExperimentConfig
from clsdp.methods.joint_policy import JointPolicyMethod
from clsdp.methods.spec import NO_PRIOR, DeploySettings, StageModel
from clsdp.models.dense_policy import (
    DENSE_2D_OBS_KEYS,
    DENSE_3D_OBS_KEYS,
    DenseChunkedPolicy,
    DensePolicy2D,
    DensePolicy3D,
    DensePolicyModel,
    expansion_levels,
)
from clsdp.models.parameters import count_parameters
from clsdp.normalizer import Normalizer


class DensePolicyMethod(JointPolicyMethod):
    """What both variants share; a variant names its model class and observation keys."""

    model_sections = ("action_expert", "dense_policy")
    samples_by_diffusion = False
    model_class: ClassVar[type[DensePolicyModel]]

    def check_config(self, cfg: ExperimentConfig) -> None:
        super().check_config(cfg)
        expansion_levels(cfg.dims.horizon)  # raises for a horizon below 2 (nothing to expand)

    def build(self, stage: str, cfg: ExperimentConfig, normalizer: Normalizer, previous: nn.Module | None = None,
              load_pretrained: bool = True) -> StageModel:
        self.check_stage(stage)
        return StageModel(self.model_class(cfg.action_expert, cfg.dense_policy, normalizer))

    def make_policy(self, model: nn.Module, settings: DeploySettings) -> DenseChunkedPolicy:
        if settings.sampler is not None or settings.num_inference_steps is not None:
            raise ValueError(f"{self.label} is not a diffusion model (deterministic coarse-to-fine expansion): "
                             "it has no sampler or number of inference steps; drop --sampler / --num-inference-steps")
        return DenseChunkedPolicy(model)

    def parameter_breakdown(self, cfg: ExperimentConfig) -> dict[str, Any]:
        with torch.device("meta"):
            model = self.model_class(cfg.action_expert, cfg.dense_policy, Normalizer.identity(self.normalizer_dims(cfg)))
        d = cfg.dense_policy
        sizes = {"d_model": d.d_model, "num_layers": d.num_layers, "levels": model.expansion.levels,
                 **self.observation_sizes(cfg)}
        return {"sizes": sizes, **self.observation_breakdown(model),
                "qpos projection": count_parameters(model.state_projection),
                "expansion transformer": count_parameters(model.expansion),
                "action head": count_parameters(model.action_head), "total": count_parameters(model)}

    @abstractmethod
    def observation_sizes(self, cfg: ExperimentConfig) -> dict[str, Any]:
        """The observation encoder's entries of `parameter_breakdown`'s sizes."""

    @abstractmethod
    def observation_breakdown(self, model: nn.Module) -> dict[str, Any]:
        """The observation encoder's rows of `parameter_breakdown`."""


class Dense2D(DensePolicyMethod):
    name = "dense_2d"
    label = "2D Dense Policy"
    observation_keys = DENSE_2D_OBS_KEYS
    model_class = DensePolicy2D

    def observation_sizes(self, cfg: ExperimentConfig) -> dict[str, Any]:
        return {"image_feature_dim": cfg.action_expert.image_feature_dim}

    def observation_breakdown(self, model: nn.Module) -> dict[str, Any]:
        return {"image_encoders (one per camera)": count_parameters(model.image_encoders),
                "image projection": count_parameters(model.image_projection)}


class Dense3D(DensePolicyMethod):
    name = "dense_3d"
    label = "3D Dense Policy (DP3 point encoder)"
    observation_keys = DENSE_3D_OBS_KEYS
    model_class = DensePolicy3D

    def observation_sizes(self, cfg: ExperimentConfig) -> dict[str, Any]:
        return {"point_feature_dim": cfg.dense_policy.point_feature_dim, "point_channels": cfg.dense_policy.point_channels}

    def observation_breakdown(self, model: nn.Module) -> dict[str, Any]:
        return {"point_encoder": count_parameters(model.point_encoder),
                "cloud projection": count_parameters(model.cloud_projection)}

    def encoder_description(self, cfg: ExperimentConfig) -> str:
        channels = "xyz+rgb" if cfg.dense_policy.point_rgb else "xyz"
        return f"{NO_PRIOR}; global point cloud ({channels}) PointNet(trained)"
