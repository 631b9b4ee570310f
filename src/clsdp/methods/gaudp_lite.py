"""GauDP-lite (after GauDP, Wang et al., NeurIPS 2025), Global and Local: pixel-aligned Gaussians
from head cameras and the simulator's depth, splatted back into an agent's view and fused with its
local features, under the DP U-Net (`clsdp.models.gaudp_lite`, docs/methods/gaudp_lite.md).

Global is centralized: one policy over every agent's camera (RGB, depth, K, pose), each view fused
with every view's Gaussians, and qpos -> the joint action (joint windows, normalizer/joint,
<run>/joint/). Local is decentralized: one policy per agent on its own camera's Gaussians, fused
with its own view, and its own qpos -> its own action (its own windows with the geometry keys,
deployed by a `DecentralizedTeam`, like "w/o CLS"). Shared-field is one policy per agent on its
own view fused with every camera's Gaussians and its own qpos -> its own action, trained on the joint
view with that agent's action and deployed by an `AllViewsTeam` (not decentralized: what Local was
before it read its own camera only). Sizes: `ExperimentConfig.gaudp_lite`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import torch
from torch import nn

from clsdp.config import ExperimentConfig
from clsdp.constants import AGENT_ID
from clsdp.methods.joint_policy import JointPolicyMethod
from clsdp.methods.spec import NO_PRIOR, DataView, DeploySettings, StageModel
from clsdp.models.gaudp_lite import (
    GAUDP_OBS_KEYS,
    GauDPLite,
    GauDPLitePolicy,
    GlobalGauDPLite,
    LocalGauDPLite,
    SharedFieldGauDPLite,
)
from clsdp.models.parameters import count_parameters
from clsdp.normalizer import Normalizer


class GlobalGauDPLiteMethod(JointPolicyMethod):
    name = "gaudp_lite_global"
    label = "Global GauDP-lite (sim depth)"
    observation_keys = GAUDP_OBS_KEYS
    model_sections = ("action_expert", "gaudp_lite")
    model_class: ClassVar[type[GauDPLite]] = GlobalGauDPLite

    def build(self, stage: str, cfg: ExperimentConfig, normalizer: Normalizer, previous: nn.Module | None = None,
              load_pretrained: bool = True) -> StageModel:
        self.check_stage(stage)
        return StageModel(self.model_class(cfg.action_expert, cfg.gaudp_lite, normalizer))

    def make_policy(self, model: nn.Module, settings: DeploySettings) -> GauDPLitePolicy:
        return GauDPLitePolicy(model, settings.sampler, settings.num_inference_steps)

    def encoder_description(self, cfg: ExperimentConfig) -> str:
        return (f"{NO_PRIOR}; every agent's image {cfg.action_expert.image_encoder.name}(trained) + "
                "Gaussians from simulator depth")

    def parameter_breakdown(self, cfg: ExperimentConfig) -> dict[str, Any]:
        with torch.device("meta"):
            model = self.build(self.policy_stage, cfg, Normalizer.identity(self.normalizer_dims(cfg))).model
        g = cfg.gaudp_lite
        return {
            "sizes": {"unet_down_dims": list(cfg.action_expert.unet.down_dims),
                      "image_feature_dim": cfg.action_expert.image_feature_dim,
                      "gaussian_feature_dim": g.gaussian_feature_dim, "fused_channels": g.fused_channels},
            "view_encoder (trunk + Gaussian head, shared by all views)": count_parameters(model.view_encoder),
            "fusion (one per fused view)": count_parameters(model.fusion),
            "unet": count_parameters(model.unet),
            "total": count_parameters(model),
        }


class LocalGauDPLiteMethod(GlobalGauDPLiteMethod):
    name = "gaudp_lite_local"
    label = "Local GauDP-lite (sim depth)"
    centralized = False
    observation_keys = GAUDP_OBS_KEYS  # of its own camera: a DecentralizedTeam hands it nothing else
    model_class = LocalGauDPLite

    def configure(self, preset: ExperimentConfig) -> ExperimentConfig:
        """No latent; the per-agent action expert's image feature, as "w/o CLS"."""
        expert = preset.action_expert.without_latent()
        return dataclasses.replace(preset, action_expert=expert, method=self.name)

    def normalizer_dims(self, cfg: ExperimentConfig) -> dict[str, int]:
        return cfg.dims.normalizer_dims()

    def encoder_description(self, cfg: ExperimentConfig) -> str:
        return (f"{NO_PRIOR}; own image {cfg.action_expert.image_encoder.name}(trained) + "
                "its own Gaussians from simulator depth")


class SharedFieldGauDPLiteMethod(LocalGauDPLiteMethod):
    name = "gaudp_lite_shared"
    label = "Shared-field GauDP-lite (sim depth)"
    ablation = True  # not a row of the paper's table: Local with every camera's Gaussians
    data_view = DataView.ALL_VIEWS
    observation_keys = (*GAUDP_OBS_KEYS, AGENT_ID)
    model_class = SharedFieldGauDPLite

    @property
    def dataset_keys(self) -> tuple[str, ...]:
        return GAUDP_OBS_KEYS  # AGENT_ID comes with every own-action sample

    def encoder_description(self, cfg: ExperimentConfig) -> str:
        return GlobalGauDPLiteMethod.encoder_description(self, cfg)
