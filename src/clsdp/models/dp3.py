"""3D Diffusion Policy (DP3; Ze et al., RSS 2024) as a centralized baseline: one policy over every agent.

`DP3` reads the global point cloud (the union of the agent head cameras' clouds) and every
agent's qpos, and denoises the joint action chunk (B, H, N * d_a). Per frame, DP3's PointNet
encoder maps the cloud (xyz, or xyz + rgb) to a 64-d feature and a state MLP maps the N agents'
normalized qpos to a 64-d feature; the L frames' features, concatenated, are the FiLM condition
of the same `ConditionalUnet1D` as DP (no cross-attention). As DP3, the network predicts the
clean chunk (x0, `prediction_type="sample"`) under diffusers' DDIM scheduler for both the
training loss and the 10-step sampling (`DP3Config.diffusion`).

Points: world-frame metres cropped to the workspace box by the dataset build and the team view
(`clsdp.geometry`), rgb in [0, 1]; the model does not rescale them (DP3's datasets min-max
normalize them instead; see docs/methods/dp3.md).

Input layout: the canonical batch is the `JointWindowedDataset` one:

    OBS_GLOBAL_POINT_CLOUD  (B, L, P, 6)    xyz metres + rgb (no agent axis)
    OBS_STATE               (B, N, L, d_s)
    ACTION                  (B, H, N * d_a)  agent-major per step   (training only)
    ACTION_IS_PAD           (B, H)                                  (training only)

At deployment `ChunkedPolicy` stacks the per-step joint view to a time-major window;
`dp3_window_to_batch` turns it into the canonical layout.
"""

from __future__ import annotations

import torch
from torch import nn

from clsdp.config.dims import TaskDims
from clsdp.config.models import DP3Config
from clsdp.constants import OBS_GLOBAL_POINT_CLOUD, OBS_STATE
from clsdp.models.film_diffusion import FiLMDiffusionPolicy
from clsdp.models.point_encoder import PointNetEncoder
from clsdp.models.policy import ChunkedPolicy
from clsdp.models.unet import ConditionalUnet1D
from clsdp.normalizer import Normalizer

DP3_OBS_KEYS = (OBS_GLOBAL_POINT_CLOUD, OBS_STATE)
"""What the DP3 policy reads from the centralized joint view (no image, no instruction)."""


def dp3_window_to_batch(window: dict) -> dict:
    """Eval window, time-major -> the model's batch.

    OBS_GLOBAL_POINT_CLOUD (B, L, P, 6) unchanged (no agent axis); OBS_STATE (B, L, N, d_s) -> (B, N, L, d_s).
    """
    return {OBS_GLOBAL_POINT_CLOUD: window[OBS_GLOBAL_POINT_CLOUD], OBS_STATE: window[OBS_STATE].transpose(1, 2)}


def state_mlp(in_dim: int, widths: tuple[int, ...]) -> nn.Sequential:
    """DP3's state MLP: Linear + ReLU per hidden width, then a Linear to `widths[-1]` (no output activation)."""
    layers: list[nn.Module] = []
    for c_in, c_out in zip((in_dim, *widths[:-1]), widths, strict=True):
        layers += [nn.Linear(c_in, c_out), nn.ReLU()]
    return nn.Sequential(*layers[:-1])


class DP3(FiLMDiffusionPolicy):
    """x0-prediction diffusion over the normalized joint action chunk (B, H, N * d_a)."""

    def __init__(self, cfg: DP3Config, dims: TaskDims, normalizer: Normalizer) -> None:
        levels = len(cfg.unet.down_dims) - 1
        if dims.horizon % 2**levels:
            raise ValueError(f"horizon={dims.horizon} must be divisible by 2**{levels} (U-Net down-samplings)")
        super().__init__(normalizer, cfg.diffusion, dims.horizon, dims.num_agents * dims.action_dim,
                         train_sampler="ddim")
        self.config = cfg
        self.dims = dims
        self.point_encoder = PointNetEncoder(cfg.point_channels, cfg.point_feature_dim, cfg.point_hidden)
        self.state_mlp = state_mlp(dims.num_agents * dims.state_dim, cfg.state_mlp)
        self.unet = ConditionalUnet1D(cfg.unet, self.action_width, dims.history * cfg.frame_feature_dim, None)

    def global_condition(self, batch: dict) -> torch.Tensor:
        """OBS_GLOBAL_POINT_CLOUD (B, L, P, 6), OBS_STATE (B, N, L, d_s) -> (B, L * (F_pts + F_state))."""
        points = batch[OBS_GLOBAL_POINT_CLOUD][..., : self.config.point_channels]  # (B, L, P, C)
        b, steps = points.shape[:2]  # B, L
        state = batch[OBS_STATE]
        if state.shape[1] != self.dims.num_agents:
            raise ValueError(f"batch has {state.shape[1]} agents' qpos, the model was built for {self.dims.num_agents}")
        state = self.normalizer.normalize(OBS_STATE, state).transpose(1, 2).flatten(2)  # (B, L, N * d_s)
        point_feats = self.point_encoder(points.flatten(0, 1)).view(b, steps, -1)  # (B, L, F_pts)
        return torch.cat([point_feats, self.state_mlp(state)], dim=-1).flatten(1)  # (B, L * (F_pts + F_state))


class DP3Policy(ChunkedPolicy):
    """Per step OBS_GLOBAL_POINT_CLOUD (B, P, 6), OBS_STATE (B, N, d_s) -> joint action (B, N * d_a)."""

    observation_keys = DP3_OBS_KEYS

    def __init__(self, dp3: DP3, sampler: str | None = None, num_inference_steps: int | None = None) -> None:
        super().__init__(dp3.dims)
        self.dp3 = dp3.eval()
        self.sampler_kw = {"sampler": sampler, "num_inference_steps": num_inference_steps}

    @property
    def model(self) -> DP3:
        return self.dp3

    def chunk(self, window: dict, generator: torch.Generator | None = None,
              noise: torch.Tensor | None = None) -> torch.Tensor:
        """Window OBS_GLOBAL_POINT_CLOUD (B, L, P, 6), OBS_STATE (B, L, N, d_s) -> chunk (B, H, N * d_a)."""
        return self.dp3.generate_actions(dp3_window_to_batch(window), generator=generator, noise=noise,
                                         **self.sampler_kw)
