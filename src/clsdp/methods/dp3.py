"""3D Diffusion Policy (DP3; Ze et al., RSS 2024), centralized as in the CLS-DP paper's table: one
`DP3` over the global point cloud (every agent camera's cloud, merged) and every agent's qpos that
denoises the joint action (H, N * d_a); one stage, trained on the joint windows (normalizer/joint),
deployed under <run>/joint/. Two methods: "DP3 (XYZ)" reads the points' xyz, "DP3 (XYZ+RGB)"
their xyz + rgb with DP3's wider colour encoder. Sizes: `ExperimentConfig.dp3` (docs/methods/dp3.md).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import torch
from torch import nn

from clsdp.config import ExperimentConfig
from clsdp.config.models import DP3Config
from clsdp.methods.spec import NO_PRIOR, DeploySettings, MethodSpec, StageModel
from clsdp.models.centralized import joint_normalizer_dims
from clsdp.models.dp3 import DP3, DP3_OBS_KEYS, DP3Policy
from clsdp.models.parameters import count_parameters
from clsdp.normalizer import Normalizer

DP3_XYZRGB_POINT_HIDDEN = (64, 128, 256, 512)
"""Per-point MLP widths of DP3's XYZ+RGB encoder (its XYZ encoder's are `DP3Config.point_hidden`)."""


class DP3XYZ(MethodSpec):
    name = "dp3_xyz"
    label = "DP3 (XYZ)"
    centralized = True
    observation_keys = DP3_OBS_KEYS
    model_sections = ("action_expert", "dp3")
    point_rgb: ClassVar[bool] = False
    """Whether the point encoder reads the points' colour."""

    def configure(self, preset: ExperimentConfig) -> ExperimentConfig:
        expert = preset.action_expert.without_latent()
        return dataclasses.replace(preset, action_expert=expert, dp3=self.point_config(preset), method=self.name)

    def point_config(self, preset: ExperimentConfig) -> DP3Config:
        """The preset's DP3 sizes with this method's point input."""
        return dataclasses.replace(preset.dp3, point_rgb=False)

    def check_config(self, cfg: ExperimentConfig) -> None:
        super().check_config(cfg)
        if cfg.action_expert.use_latent or cfg.dp3.point_rgb != self.point_rgb:
            raise ValueError(f"method {self.name!r}: build its config with configure() (no latent, "
                             f"point_rgb={self.point_rgb})")

    def normalizer_dims(self, cfg: ExperimentConfig) -> dict[str, int]:
        return joint_normalizer_dims(cfg.action_expert)

    def build(self, stage: str, cfg: ExperimentConfig, normalizer: Normalizer, previous: nn.Module | None = None,
              load_pretrained: bool = True) -> StageModel:
        self.check_stage(stage)
        return StageModel(DP3(cfg.dp3, cfg.dims, normalizer))

    def make_policy(self, model: nn.Module, settings: DeploySettings) -> DP3Policy:
        return DP3Policy(model, settings.sampler, settings.num_inference_steps)

    def encoder_description(self, cfg: ExperimentConfig) -> str:
        return f"{NO_PRIOR}; point cloud pointnet-{'xyzrgb' if cfg.dp3.point_rgb else 'xyz'}(trained)"

    def parameter_breakdown(self, cfg: ExperimentConfig) -> dict[str, Any]:
        with torch.device("meta"):
            dp3 = DP3(cfg.dp3, cfg.dims, Normalizer.identity(self.normalizer_dims(cfg)))
        return {
            "sizes": {"unet_down_dims": list(cfg.dp3.unet.down_dims), "point_channels": cfg.dp3.point_channels,
                      "point_hidden": list(cfg.dp3.point_hidden), "point_feature_dim": cfg.dp3.point_feature_dim},
            "point_encoder": count_parameters(dp3.point_encoder),
            "state_mlp": count_parameters(dp3.state_mlp),
            "unet": count_parameters(dp3.unet),
            "total": count_parameters(dp3),
        }


class DP3XYZRGB(DP3XYZ):
    name = "dp3_xyzrgb"
    label = "DP3 (XYZ+RGB)"
    point_rgb = True

    def point_config(self, preset: ExperimentConfig) -> DP3Config:
        return dataclasses.replace(preset.dp3, point_rgb=True, point_hidden=DP3_XYZRGB_POINT_HIDDEN)
