"""The FiLM-only diffusion head of the centralized and view-fusing baselines (DP, LargeDP, DP3, GauDP-lite).

A subclass builds its observation encoders, its `unet` (a `ConditionalUnet1D` without
cross-attention) and `global_condition(batch) -> (B, C)`; this base owns what they share: the
normalizer's action-width check, the masked diffusion loss over the normalized action chunk, the
training loop's `forward(batch) -> (loss, metrics)` and the reverse process to an unnormalized
chunk. The CLS-DP action-expert is not one of them: its U-Net also attends to the latent z.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import torch
from torch import nn

from clsdp.config.models import DiffusionConfig
from clsdp.constants import ACTION, ACTION_IS_PAD
from clsdp.models.action_expert import diffusion_loss, make_noise_scheduler, reverse_diffusion
from clsdp.normalizer import Normalizer


class FiLMDiffusionPolicy(nn.Module, ABC):
    """Diffusion over a normalized action chunk (B, H, action_width), conditioned by FiLM only."""

    unet: nn.Module
    """Set by the subclass (after its encoders, so that seeded initialisation keeps its order)."""

    def __init__(self, normalizer: Normalizer, diffusion: DiffusionConfig, horizon: int, action_width: int,
                 train_sampler: str = "ddpm") -> None:
        """`train_sampler`: the scheduler whose forward process trains (DP3 trains with its DDIM one)."""
        super().__init__()
        width = normalizer.dims().get(ACTION)
        if width != action_width:
            raise ValueError(f"the normalizer's action width {width} is not the policy's {action_width}: a joint "
                             "policy (N * d_a) needs the joint normalizer (normalizer/joint), an agent's its own")
        self.normalizer = normalizer
        self.diffusion_config = diffusion
        self.horizon, self.action_width = horizon, action_width
        self.noise_scheduler = make_noise_scheduler(diffusion, train_sampler)

    @abstractmethod
    def global_condition(self, batch: dict) -> torch.Tensor:
        """The model's canonical batch -> FiLM condition (B, C)."""

    def compute_loss(self, batch: dict) -> torch.Tensor:
        """Masked diffusion loss. ACTION (B, H, action_width), ACTION_IS_PAD (B, H)."""
        actions = self.normalizer.normalize(ACTION, batch[ACTION])
        return diffusion_loss(self.unet, self.noise_scheduler, self.diffusion_config, actions,
                              self.global_condition(batch), None, batch[ACTION_IS_PAD])

    def forward(self, batch: dict) -> tuple[torch.Tensor, dict[str, float]]:
        loss = self.compute_loss(batch)
        return loss, {"diffusion": loss.item(), "loss": loss.item()}

    def generate_actions(self, batch: dict, generator: torch.Generator | None = None, noise: torch.Tensor | None = None,
                         sampler: str | None = None, num_inference_steps: int | None = None) -> torch.Tensor:
        """Canonical observation batch -> unnormalized action chunk (B, H, action_width); differentiable in
        the batch (the policies wrap it in `torch.no_grad`)."""
        cond = self.global_condition(batch)
        x = reverse_diffusion(self.unet, self.diffusion_config, cond, None, (cond.shape[0], self.horizon,
                              self.action_width), generator, noise, sampler, num_inference_steps)
        return self.normalizer.unnormalize(ACTION, x)
