"""The centralized Diffusion Policy baselines (DP, LargeDP): one policy over every agent.

`CentralizedDP` reads all N head cameras and all N proprio histories and denoises the joint
action chunk (B, H, N * d_a) with the same pieces as the CLS-DP action-expert: the ResNet-18-GN
`ImageFeatureEncoder`, the conditional 1D U-Net (FiLM only: no latent, no cross-attention), the
diffusers scheduler factory and the masked noise-prediction loss. It is built from the same
`ActionExpertConfig` as CLS-DP (`use_latent=False`); LargeDP is the same class with a larger
config (see `clsdp.methods.large_dp`).

Image encoders: one ResNet per camera (not shared), as diffusion_policy's image workspaces
(`share_rgb_model: False`) and lerobot's `use_separate_rgb_encoder_per_camera` option do: the
N head cameras see different scenes, and a per-camera encoder is the faithful choice.

Input layout: the model's canonical batch is the `JointWindowedDataset` one, agent-major:

    OBS_IMAGE      (B, N, L, 3, h, w) float in [0, 1]
    OBS_STATE      (B, N, L, d_s)
    ACTION         (B, H, N * d_a)  agent-major per step: [a^0_k, a^1_k, ...]   (training only)
    ACTION_IS_PAD  (B, H)                                                        (training only)

At deployment `ChunkedPolicy` stacks the per-step joint view (B, N, ...) of
`CentralizedTeam.joint_view` to a time-major window (B, L, N, ...); `joint_window_to_batch` is
the one place that turns it into the canonical layout.
"""

from __future__ import annotations

import torch
from torch import nn

from clsdp.config.models import ActionExpertConfig
from clsdp.constants import ACTION, OBS_IMAGE, OBS_STATE
from clsdp.models.encoders import ImageFeatureEncoder
from clsdp.models.film_diffusion import FiLMDiffusionPolicy
from clsdp.models.unet import ConditionalUnet1D
from clsdp.normalizer import Normalizer

JOINT_OBS_KEYS = (OBS_IMAGE, OBS_STATE)
"""What the centralized policy reads from `CentralizedTeam.joint_view` (no instruction: DP is
trained per task without language)."""


def joint_window_to_batch(window: dict) -> dict:
    """Eval window, time-major (B, L, N, ...) -> the model's agent-major batch (B, N, L, ...).

    OBS_IMAGE (B, L, N, 3, h, w) -> (B, N, L, 3, h, w); OBS_STATE (B, L, N, d_s) -> (B, N, L, d_s).
    """
    return {k: window[k].transpose(1, 2) for k in JOINT_OBS_KEYS}


def joint_normalizer_dims(cfg: ActionExpertConfig) -> dict[str, int]:
    """Widths of the joint normalizer (`normalizer/joint.safetensors`): N * d_a actions, pooled d_s qpos."""
    d = cfg.dims
    return {ACTION: d.num_agents * d.action_dim, OBS_STATE: d.state_dim}


def joint_global_cond_dim(cfg: ActionExpertConfig) -> int:
    """FiLM condition: N cameras x L frames of (image feature + qpos)."""
    return cfg.dims.num_agents * cfg.global_cond_dim


class CentralizedDP(FiLMDiffusionPolicy):
    """eps-prediction diffusion over the normalized joint action chunk (B, H, N * d_a)."""

    def __init__(self, cfg: ActionExpertConfig, normalizer: Normalizer) -> None:
        if cfg.use_latent:
            raise ValueError("the centralized DP has no latent: build it from a config with use_latent=False")
        n = cfg.dims.num_agents
        super().__init__(normalizer, cfg.diffusion, cfg.dims.horizon, joint_normalizer_dims(cfg)[ACTION])
        self.config = cfg
        self.image_encoders = nn.ModuleList(
            ImageFeatureEncoder(cfg.image_encoder, cfg.image_feature_dim, cfg.image_head) for _ in range(n)
        )
        self.unet = ConditionalUnet1D(cfg.unet, self.action_width, joint_global_cond_dim(cfg), None)

    def global_condition(self, batch: dict) -> torch.Tensor:
        """OBS_IMAGE (B, N, L, 3, h, w), OBS_STATE (B, N, L, d_s) -> (B, N * L * (F + d_s))."""
        images = batch[OBS_IMAGE]
        b, n, steps = images.shape[:3]  # B, N, L
        if n != len(self.image_encoders):
            raise ValueError(f"batch has {n} cameras, the model was built for {len(self.image_encoders)} agents")
        feats = torch.stack(
            [enc(images[:, i].flatten(0, 1)).view(b, steps, -1) for i, enc in enumerate(self.image_encoders)], dim=1
        )  # (B, N, L, F)
        state = self.normalizer.normalize(OBS_STATE, batch[OBS_STATE])  # (B, N, L, d_s)
        return torch.cat([feats, state], dim=-1).flatten(1)  # (B, N * L * (F + d_s))
