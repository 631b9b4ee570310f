"""GauDP-lite: a CPU stand-in for GauDP (Wang et al., NeurIPS 2025), Global and Local variants.

Global reads EVERY agent's head camera (RGB, simulator depth, K and pose) and is centralized; Local
reads only its own agent's camera and joints and is decentralized. GauDP's four stages, as built here:

(a) local context: the ResNet-18-GN trunk (`clsdp.models.encoders`) turns each view into a feature
    map (not pooled); one trunk shared by all views, as GauDP's feed-forward Gaussian model is one
    network over all views;
(b) a Gaussian field: every feature-map cell of every view read becomes one isotropic Gaussian
    whose centre is the cell unprojected with the simulator's depth (GauDP predicts it with a
    pretrained ViT-L NoPoSplat instead); a small conv head gives its opacity, scale, colour and
    feature vector;
(c) dispatch + fusion: the union of the views' Gaussians is splatted into a target agent's camera
    (`clsdp.models.gaussian_splat`, a soft z-buffer instead of GauDP's CUDA rasterizer: Gaussians
    of one surface from several views blend), embedded to the local map's width and scale, and
    concatenated with that agent's local map, then fused by a conv;
(d) action: the fused map is pooled (the image head's spatial softmax or average) and, with qpos,
    forms the FiLM condition of the same `ConditionalUnet1D` and scheduler as `CentralizedDP`.

`GlobalGauDPLite` fuses every agent's view, each with the union of every view's Gaussians, and
denoises the joint action (B, H, N * d_a). `LocalGauDPLite` is one agent's policy on its own view
only: the field holds its own camera's Gaussians, splatted back into its own camera (a 3D
re-rendering of what it sees: occlusion and scale from its depth), fused with its local map, and
with its own qpos -> its own action (B, H, d_a). Nothing of another agent reaches it.

Global's canonical batch (agent axis first, like `JointWindowedDataset`):

    OBS_IMAGE            (B, N, L, 3, s, s) float in [0, 1]
    OBS_DEPTH            (B, N, L, 1, s, s) metres, 0 = no return
    OBS_CAMERA_INTRINSIC (B, N, 3, 3)  K of the s x s image
    OBS_CAMERA_POSE      (B, N, 4, 4)  OpenCV camera-to-world
    OBS_STATE            (B, N, L, d_s)
    ACTION, ACTION_IS_PAD (B, H, N * d_a), (B, H)   (training only)

Local's is an agent's own window (`WindowedAgentDataset` with the geometry keys): the same keys
without the agent axis, ACTION (B, H, d_a). At deployment `GauDPLitePolicy` stacks per-step views
to time-major windows; `all_views_window_to_batch` and `own_window_to_batch` turn them into these.
"""

from __future__ import annotations

import dataclasses
from abc import abstractmethod

import torch
from torch import nn
from torch.nn import functional as F

from clsdp.config.models import ActionExpertConfig, GauDPLiteConfig
from clsdp.constants import (
    AGENT_ID,
    OBS_CAMERA_INTRINSIC,
    OBS_CAMERA_POSE,
    OBS_DEPTH,
    OBS_IMAGE,
    OBS_STATE,
)
from clsdp.models.encoders import ResNet18GN, SpatialSoftmax, random_shift
from clsdp.models.film_diffusion import FiLMDiffusionPolicy
from clsdp.models.gaussian_splat import Gaussians, scale_intrinsics, splat, unproject
from clsdp.models.policy import ChunkedPolicy
from clsdp.models.unet import ConditionalUnet1D
from clsdp.normalizer import Normalizer

GAUDP_OBS_KEYS = (OBS_IMAGE, OBS_DEPTH, OBS_CAMERA_INTRINSIC, OBS_CAMERA_POSE, OBS_STATE)
"""What a GauDP-lite policy reads at each step, of every agent (Global) or of its own (Local); no
instruction: trained per task."""
CAMERA_KEYS = (OBS_CAMERA_INTRINSIC, OBS_CAMERA_POSE)
GAUSSIAN_COLOUR = 3


def all_views_window_to_batch(window: dict) -> dict:
    """Eval window, time-major -> the canonical agent-major batch.

    OBS_IMAGE / OBS_DEPTH (B, L, N, c, s, s) -> (B, N, L, c, s, s); OBS_STATE (B, L, N, d_s) ->
    (B, N, L, d_s); the cameras (B, L, N, k, k) -> their last step (B, N, k, k).
    """
    batch = {k: window[k].transpose(1, 2) for k in (OBS_IMAGE, OBS_DEPTH, OBS_STATE)}
    batch.update({k: window[k][:, -1] for k in CAMERA_KEYS})
    return batch


def own_window_to_batch(window: dict) -> dict:
    """An agent's own eval window -> its training layout: images, depth and qpos stay (B, L, ...); the
    camera (B, L, k, k) -> its last step (B, k, k), as `WindowedAgentDataset` gives it at step t."""
    return {**{k: window[k] for k in (OBS_IMAGE, OBS_DEPTH, OBS_STATE)}, **{k: window[k][:, -1] for k in CAMERA_KEYS}}


def with_agent_axis(batch: dict) -> dict:
    """An agent's own batch -> Global's canonical layout with one view (N = 1)."""
    return {**batch, **{k: batch[k][:, None] for k in GAUDP_OBS_KEYS}}


def _norm_relu(channels: int) -> nn.Sequential:
    return nn.Sequential(nn.GroupNorm(channels // 16, channels), nn.ReLU())


class GaussianViewEncoder(nn.Module):
    """Stages (a) + (b) for a batch of views: RGB + depth + camera -> local map and Gaussians."""

    def __init__(self, expert: ActionExpertConfig, cfg: GauDPLiteConfig) -> None:
        super().__init__()
        self.config = cfg
        self.shift = expert.image_head.random_shift
        self.trunk = ResNet18GN(expert.image_encoder)
        c = expert.image_encoder.out_channels
        self.head = nn.Sequential(nn.Conv2d(c + GAUSSIAN_COLOUR, c, 3, padding=1), _norm_relu(c),
                                  nn.Conv2d(c, 2 + GAUSSIAN_COLOUR + cfg.gaussian_feature_dim, 1))

    def forward(self, images: torch.Tensor, depth: torch.Tensor, intrinsic: torch.Tensor,
                pose: torch.Tensor) -> tuple[torch.Tensor, Gaussians]:
        """images (V, 3, s, s), depth (V, 1, s, s), K (V, 3, 3), pose (V, 4, 4) -> local map (V, C, h, w)
        and the views' Gaussians (V, h * w), one per feature-map cell."""
        if self.training and self.shift:  # the same shift for RGB and depth keeps them pixel-aligned
            shifted = random_shift(torch.cat([images, depth], dim=1), self.shift)
            images, depth = shifted[:, :3], shifted[:, 3:]
        fmap = self.trunk(images)  # (V, C, h, w)
        h, w = fmap.shape[-2:]
        rgb = F.adaptive_avg_pool2d(images, (h, w))  # (V, 3, h, w)
        cell_depth = F.interpolate(depth, size=(h, w), mode="nearest-exact")[:, 0]  # (V, h, w) pixel centres
        k = scale_intrinsics(intrinsic, h / images.shape[-2])  # (V, 3, 3) of the feature map
        raw = self.head(torch.cat([fmap, rgb], dim=1)).flatten(2).transpose(1, 2)  # (V, h*w, 2 + 3 + F_g)
        lo, hi = self.config.scale_range
        z = cell_depth.flatten(1)  # (V, h*w)
        footprint = z / k[:, 0, 0, None]  # metres per feature-map cell at that depth
        gaussians = Gaussians(
            centres=unproject(cell_depth, k, pose),  # (V, h*w, 3)
            scale=footprint * (lo + (hi - lo) * raw[..., 1].sigmoid()),
            opacity=raw[..., 0].sigmoid(),
            values=torch.cat([raw[..., 2:5].sigmoid(), raw[..., 5:]], dim=-1),  # colour + feature
            valid=z > 0,
        )
        return fmap, gaussians


class FusionHead(nn.Module):
    """Stage (c)'s fusion and (d)'s pooling for one target view: local map + splat -> feature (V, F).

    The splat enters through its own 1x1 conv + GroupNorm + ReLU at the local map's width: raw, its
    coverage-weighted channels are about 5 times smaller than the trunk's map at initialization
    (0.15 against 0.7 mean abs on LiftBarrier), and the fusion then starts out reading the agent's
    own view almost alone.
    """

    def __init__(self, expert: ActionExpertConfig, cfg: GauDPLiteConfig, image_feature_dim: int) -> None:
        super().__init__()
        splat_channels = GAUSSIAN_COLOUR + cfg.gaussian_feature_dim + 2  # values, weight, depth
        c, local = cfg.fused_channels, expert.image_encoder.out_channels
        self.embed = nn.Sequential(nn.Conv2d(splat_channels, local, 1), _norm_relu(local))
        self.fuse = nn.Sequential(nn.Conv2d(2 * local, c, 3, padding=1), _norm_relu(c))
        head = expert.image_head
        if head.pool == "spatial_softmax":
            self.pool: nn.Module = SpatialSoftmax(c, head.num_keypoints)
            c = 2 * head.num_keypoints
        else:
            self.pool = nn.AdaptiveAvgPool2d(1)
        self.mlp = nn.Sequential(nn.Linear(c, image_feature_dim), nn.ReLU(), nn.Linear(image_feature_dim, image_feature_dim))

    def forward(self, local: torch.Tensor, splatted: torch.Tensor) -> torch.Tensor:
        """local (V, C, h, w), splatted (V, C_s, h, w) -> (V, F); the fusion reads (V, 2 C, h, w)."""
        return self.mlp(self.pool(self.fuse(torch.cat([local, self.embed(splatted)], dim=1))).flatten(1))


class GauDPLite(FiLMDiffusionPolicy):
    """The shared body of both variants; a subclass says which views are fused (`targets`).

    `num_views` views per sample form the Gaussian field and `num_targets` of them (default: all)
    are fused views, each with its own fusion head: N and N for Global, 1 and 1 for Local.
    `forward(batch) -> (loss, metrics)`; `generate_actions(batch)` -> unnormalized chunk.
    """

    def __init__(self, expert: ActionExpertConfig, cfg: GauDPLiteConfig, normalizer: Normalizer,
                 action_dim: int, num_views: int, num_targets: int | None = None) -> None:
        if expert.use_latent:
            raise ValueError("GauDP-lite has no latent: build it from a config with use_latent=False")
        super().__init__(normalizer, expert.diffusion, expert.dims.horizon, action_dim)
        self.config, self.gaussian_config, self.num_views = expert, cfg, num_views
        self.view_encoder = GaussianViewEncoder(expert, cfg)
        num_targets = num_views if num_targets is None else num_targets
        self.fusion = nn.ModuleList(FusionHead(expert, cfg, expert.image_feature_dim) for _ in range(num_targets))
        cond_dim = num_targets * expert.dims.history * (expert.image_feature_dim + expert.dims.state_dim)
        self.unet = ConditionalUnet1D(expert.unet, action_dim, cond_dim, None)

    def targets(self, batch: dict) -> torch.Tensor:
        """(B, T) indices of the views whose fused maps condition the policy (default: every view)."""
        images = batch[OBS_IMAGE]
        return torch.arange(self.num_views, device=images.device).expand(images.shape[0], -1)  # (B, N)

    def fused_features(self, batch: dict, targets: torch.Tensor) -> torch.Tensor:
        """Stages (a)-(d) up to the pooled features: canonical batch, targets (B, T) -> (B, T, L, F)."""
        images, depth = batch[OBS_IMAGE], batch[OBS_DEPTH]
        b, n, steps = images.shape[:3]  # B, N, L
        if n != self.num_views:
            raise ValueError(f"batch has {n} cameras, the model was built for {self.num_views}")
        per_view = {k: batch[k][:, :, None].expand(-1, -1, steps, -1, -1) for k in CAMERA_KEYS}  # (B, N, L, k, k)
        local, gaussians = self.view_encoder(images.flatten(0, 2), depth.flatten(0, 2),
                                             per_view[OBS_CAMERA_INTRINSIC].flatten(0, 2),
                                             per_view[OBS_CAMERA_POSE].flatten(0, 2))  # (B*N*L, ...)
        h, w = local.shape[-2:]
        t = targets.shape[1]
        rows = torch.arange(b, device=targets.device)[:, None]  # (B, 1)
        k = scale_intrinsics(batch[OBS_CAMERA_INTRINSIC], h / images.shape[-2])[rows, targets]  # (B, T, 3, 3)
        pose = batch[OBS_CAMERA_POSE][rows, targets]  # (B, T, 4, 4)
        union = Gaussians(**{f.name: self._union(getattr(gaussians, f.name), b, n, steps, t)
                             for f in dataclasses.fields(Gaussians)})
        cams = [c[:, :, None].expand(-1, -1, steps, -1, -1).flatten(0, 2) for c in (k, pose)]  # (B*T*L, k, k)
        gcfg = self.gaussian_config
        s = splat(union, cams[0], cams[1], (h, w), gcfg.splat_radius, gcfg.depth_tolerance, gcfg.near)
        splatted = torch.cat([s.values, s.weight, s.depth], dim=1).view(b, t, steps, -1, h, w)  # (B, T, L, C_s, h, w)
        own = local.view(b, n, steps, -1, h, w)[rows, targets]  # (B, T, L, C, h, w)
        return torch.stack([head(own[:, j].flatten(0, 1), splatted[:, j].flatten(0, 1)).view(b, steps, -1)
                            for j, head in enumerate(self.fusion)], dim=1)  # (B, T, L, F)

    @staticmethod
    def _union(x: torch.Tensor, b: int, n: int, steps: int, t: int) -> torch.Tensor:
        """Per-view Gaussian field (B*N*L, G, ...) -> every agent's at each step, once per target (B*T*L, N*G, ...)."""
        x = x.view(b, n, steps, *x.shape[1:]).transpose(1, 2).flatten(2, 3)  # (B, L, N*G, ...)
        return x[:, None].expand(b, t, *x.shape[1:]).flatten(0, 2)

    def global_condition(self, batch: dict) -> torch.Tensor:
        """The variant's batch -> FiLM condition (B, T * L * (F + d_s)): fused features + the targets' qpos."""
        batch = self.canonical(batch)
        targets = self.targets(batch)
        rows = torch.arange(targets.shape[0], device=targets.device)[:, None]
        state = self.normalizer.normalize(OBS_STATE, batch[OBS_STATE])[rows, targets]  # (B, T, L, d_s)
        return torch.cat([self.fused_features(batch, targets), state], dim=-1).flatten(1)

    @abstractmethod
    def canonical(self, batch: dict) -> dict:
        """The variant's batch -> the agent-axis-first layout `fused_features` reads."""

    @abstractmethod
    def deployment_batch(self, window: dict) -> dict:
        """A deployed policy's time-major window -> the variant's batch."""


class GlobalGauDPLite(GauDPLite):
    """Centralized: every agent's fused view and qpos -> the joint action (B, H, N * d_a)."""

    def __init__(self, expert: ActionExpertConfig, cfg: GauDPLiteConfig, normalizer: Normalizer) -> None:
        n = expert.dims.num_agents
        super().__init__(expert, cfg, normalizer, n * expert.dims.action_dim, num_views=n)

    def canonical(self, batch: dict) -> dict:
        return batch

    def deployment_batch(self, window: dict) -> dict:
        return all_views_window_to_batch(window)


class LocalGauDPLite(GauDPLite):
    """Decentralized: one agent's own view, re-rendered from its own Gaussians and fused, and its own
    qpos -> its own action (B, H, d_a). Reads an agent's own window (no agent axis)."""

    def __init__(self, expert: ActionExpertConfig, cfg: GauDPLiteConfig, normalizer: Normalizer) -> None:
        super().__init__(expert, cfg, normalizer, expert.dims.action_dim, num_views=1)

    def canonical(self, batch: dict) -> dict:
        if batch[OBS_IMAGE].ndim != 5:
            raise ValueError(f"Local GauDP-lite reads an agent's own window, images (B, L, 3, s, s); got "
                             f"{tuple(batch[OBS_IMAGE].shape)}, a batch with an agent axis (every camera)")
        return with_agent_axis(batch)

    def deployment_batch(self, window: dict) -> dict:
        return own_window_to_batch(window)


class SharedFieldGauDPLite(GauDPLite):
    """One agent's policy on the field of every agent's camera: its own view fused with the union of
    every view's Gaussians, and its own qpos -> its own action (B, H, d_a); the agent is the batch's
    AGENT_ID (Global's layout). Not decentralized: it reads every camera at run time."""

    def __init__(self, expert: ActionExpertConfig, cfg: GauDPLiteConfig, normalizer: Normalizer) -> None:
        super().__init__(expert, cfg, normalizer, expert.dims.action_dim, num_views=expert.dims.num_agents, num_targets=1)

    def targets(self, batch: dict) -> torch.Tensor:
        return batch[AGENT_ID].long()[:, None]  # (B, 1)

    def canonical(self, batch: dict) -> dict:
        return batch

    def deployment_batch(self, window: dict) -> dict:
        batch = all_views_window_to_batch(window)
        return {**batch, AGENT_ID: window[AGENT_ID][:, -1]}


class GauDPLitePolicy(ChunkedPolicy):
    """Either variant at deployment: per step every agent's view (B, N, ...), Global, or the agent's
    own (B, ...), Local -> action chunk."""

    def __init__(self, model: GauDPLite, sampler: str | None = None, num_inference_steps: int | None = None) -> None:
        super().__init__(model.config.dims)
        self.gaudp = model.eval()
        self.observation_keys = GAUDP_OBS_KEYS + ((AGENT_ID,) if isinstance(model, SharedFieldGauDPLite) else ())
        self.sampler_kw = {"sampler": sampler, "num_inference_steps": num_inference_steps}

    @property
    def model(self) -> GauDPLite:
        return self.gaudp

    def chunk(self, window: dict, generator: torch.Generator | None = None,
              noise: torch.Tensor | None = None) -> torch.Tensor:
        """Window (B, L, N, ...) or (B, L, ...) of `GAUDP_OBS_KEYS` -> chunk (B, H, N * d_a) or (B, H, d_a)."""
        return self.gaudp.generate_actions(self.gaudp.deployment_batch(window), generator=generator, noise=noise,
                                           **self.sampler_kw)

