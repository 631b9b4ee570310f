"""LargeDP: DP scaled up by `LARGE_DP_SCALE` = 2 on the U-Net channels and the image feature.

cpu: U-Net down_dims (64, 128) -> (128, 256), image feature 64 -> 128; paper: (256, 512, 1024)
-> (512, 1024, 2048) (diffusion_policy's own image U-Net width), image feature 768 -> 1536.
`clsdp info` prints the counts.
"""

from __future__ import annotations

import dataclasses

from clsdp.config import ExperimentConfig
from clsdp.methods.dp import DP

LARGE_DP_SCALE = 2
"""LargeDP multiplies DP's U-Net channels and image feature width by this."""


class LargeDP(DP):
    name = "large_dp"
    label = "LargeDP"

    def configure(self, preset: ExperimentConfig) -> ExperimentConfig:
        cfg = super().configure(preset)
        expert = cfg.action_expert
        unet = dataclasses.replace(expert.unet, down_dims=tuple(LARGE_DP_SCALE * c for c in expert.unet.down_dims))
        expert = dataclasses.replace(expert, unet=unet, image_feature_dim=LARGE_DP_SCALE * expert.image_feature_dim)
        return dataclasses.replace(cfg, action_expert=expert, method=self.name)
