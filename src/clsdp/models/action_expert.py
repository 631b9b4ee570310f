"""Stage 2: the per-agent action-expert, a latent-conditioned diffusion policy.

`ActionExpert` denoises the own action chunk (B, H, d_a) with a conditional 1D U-Net: FiLM on the
diffusion step + own image features + own proprio over the L-step history, and cross-attention
to z in the down and mid stages. DDPM (K training steps) from diffusers; DDIM with fewer steps is
an inference option. `CLSDPAgent` pairs it with the frozen stage-1 prior, from which z is sampled
with stop-gradient, so it needs only the agent's local observation window and the instruction.
"""

from __future__ import annotations

from typing import Literal

import torch
from diffusers import DDIMScheduler, DDPMScheduler
from diffusers.utils.torch_utils import randn_tensor
from torch import nn
from torch.nn import functional as F

from clsdp.config.models import ActionExpertConfig, DiffusionConfig
from clsdp.constants import (
    ACTION,
    ACTION_IS_PAD,
    INSTRUCTION,
    OBS_IMAGE,
    OBS_STATE,
    PRIOR_LOG_STD,
    PRIOR_MEAN,
    PRIV_OBJECT_POSE,
)
from clsdp.models.contextualizer import ContextualizerPrior, sample_gaussian
from clsdp.models.encoders import ImageFeatureEncoder
from clsdp.models.unet import ConditionalUnet1D
from clsdp.normalizer import Normalizer

LatentFrom = Literal["sample", "mean", "zero"]
"""Where a deployed CLS-DP agent's z comes from: a prior sample (the method), the prior's mean, or
z = 0 (analyses of how much the policy relies on z)."""


def make_noise_scheduler(cfg: DiffusionConfig, sampler: str | None = None) -> DDPMScheduler | DDIMScheduler:
    """A diffusers DDPM or DDIM scheduler keyed by config strings."""
    kind = sampler or cfg.sampler
    cls = {"ddpm": DDPMScheduler, "ddim": DDIMScheduler}[kind]
    return cls(
        num_train_timesteps=cfg.num_train_timesteps,
        beta_schedule=cfg.beta_schedule,
        prediction_type=cfg.prediction_type,
        clip_sample=cfg.clip_sample,
        clip_sample_range=cfg.clip_sample_range,
    )


def masked_mse(pred: torch.Tensor, target: torch.Tensor, is_pad: torch.Tensor) -> torch.Tensor:
    """Mean squared error over the non-padded steps: pred, target (B, T, D), is_pad (B, T) -> scalar."""
    valid = (~is_pad.bool()).unsqueeze(-1).to(pred.dtype)  # (B, T, 1)
    return (F.mse_loss(pred, target, reduction="none") * valid).sum() / (valid.sum() * pred.shape[-1]).clamp_min(1.0)


def diffusion_loss(
    unet: nn.Module, scheduler: DDPMScheduler | DDIMScheduler, cfg: DiffusionConfig, actions: torch.Tensor,
    cond: torch.Tensor, context: torch.Tensor | None, is_pad: torch.Tensor,
) -> torch.Tensor:
    """Noise a normalized chunk (B, T, D) at random steps k and regress eps (or x0): masked MSE scalar.

    Shared by the decentralized action-expert and `FiLMDiffusionPolicy` (DP, DP3, GauDP-lite; DP3 trains
    with its DDIM scheduler: `add_noise` is the same forward process for DDPM and DDIM).
    """
    noise = torch.randn_like(actions)
    k = torch.randint(0, scheduler.config.num_train_timesteps, (actions.shape[0],), device=actions.device)
    pred = unet(scheduler.add_noise(actions, noise, k), k, cond, context)
    target = noise if cfg.prediction_type == "epsilon" else actions
    return masked_mse(pred, target, is_pad)


def reverse_diffusion(
    unet: nn.Module, cfg: DiffusionConfig, cond: torch.Tensor, context: torch.Tensor | None, shape: tuple[int, ...],
    generator: torch.Generator | None = None, noise: torch.Tensor | None = None, sampler: str | None = None,
    num_inference_steps: int | None = None,
) -> torch.Tensor:
    """DDPM (all K steps) or DDIM reverse process from noise `shape` (B, T, D) -> normalized chunk (B, T, D)."""
    kind = sampler or cfg.sampler
    scheduler = make_noise_scheduler(cfg, kind)
    default_steps = cfg.num_train_timesteps if kind == "ddpm" else cfg.num_inference_steps
    scheduler.set_timesteps(num_inference_steps or default_steps)
    b = shape[0]
    x = noise if noise is not None else randn_tensor(shape, generator=generator, device=cond.device, dtype=cond.dtype)
    for k in scheduler.timesteps:
        eps = unet(x, torch.full((b,), int(k), device=x.device, dtype=torch.long), cond, context)
        x = scheduler.step(eps, k, x, generator=generator).prev_sample
    return x


class ActionExpert(nn.Module):
    """eps-prediction diffusion over the normalized action chunk, conditioned on obs and z."""

    def __init__(self, cfg: ActionExpertConfig, normalizer: Normalizer) -> None:
        super().__init__()
        self.config = cfg
        self.normalizer = normalizer
        self.image_encoder = (ImageFeatureEncoder(cfg.image_encoder, cfg.image_feature_dim, cfg.image_head)
                              if cfg.observation == "image" else None)
        ctx_dim = cfg.unet.down_dims[0] if cfg.use_latent else None
        self.latent_to_tokens = nn.Linear(cfg.latent_dim, cfg.unet.latent_tokens * ctx_dim) if ctx_dim else None
        self.unet = ConditionalUnet1D(cfg.unet, cfg.dims.action_dim, cfg.global_cond_dim, ctx_dim)
        self.noise_scheduler = make_noise_scheduler(cfg.diffusion, "ddpm")

    def global_condition(self, batch: dict) -> torch.Tensor:
        """OBS_IMAGE (B, L, 3, h, w) [or PRIV_OBJECT_POSE (B, L, K * 7)], OBS_STATE (B, L, d_s) -> (B, L * (F + d_s))."""
        if self.image_encoder is None:
            feats = self.normalizer.normalize(PRIV_OBJECT_POSE, batch[PRIV_OBJECT_POSE])  # (B, L, K * 7)
        else:
            images = batch[OBS_IMAGE]
            b, steps = images.shape[:2]  # B, L
            feats = self.image_encoder(images.flatten(0, 1)).view(b, steps, -1)  # (B, L, F)
        state = self.normalizer.normalize(OBS_STATE, batch[OBS_STATE])  # (B, L, d_s)
        return torch.cat([feats, state], dim=-1).flatten(1)  # (B, L * (F + d_s))

    def latent_context(self, z: torch.Tensor | None) -> torch.Tensor | None:
        """z (B, Z) -> cross-attention tokens (B, M, C0), or None for "w/o CLS"."""
        if self.latent_to_tokens is None:
            return None
        return self.latent_to_tokens(z).view(z.shape[0], self.config.unet.latent_tokens, -1)

    def compute_loss(self, batch: dict, z: torch.Tensor | None) -> torch.Tensor:
        """Masked MSE between predicted and true noise. ACTION (B, H, d_a), ACTION_IS_PAD (B, H)."""
        actions = self.normalizer.normalize(ACTION, batch[ACTION])  # (B, H, d_a)
        cond = self.global_condition(batch)
        return diffusion_loss(self.unet, self.noise_scheduler, self.config.diffusion, actions, cond,
                              self.latent_context(z), batch[ACTION_IS_PAD])

    def generate_actions(
        self,
        batch: dict,
        z: torch.Tensor | None,
        generator: torch.Generator | None = None,
        noise: torch.Tensor | None = None,
        sampler: str | None = None,
        num_inference_steps: int | None = None,
    ) -> torch.Tensor:
        """Reverse diffusion from noise (B, H, d_a) to an unnormalized action chunk (B, H, d_a)."""
        cond, ctx = self.global_condition(batch), self.latent_context(z)
        shape = (cond.shape[0], self.config.dims.horizon, self.config.dims.action_dim)
        x = reverse_diffusion(self.unet, self.config.diffusion, cond, ctx, shape, generator, noise, sampler,
                              num_inference_steps)
        return self.normalizer.unnormalize(ACTION, x)


class CLSDPAgent(nn.Module):
    """Frozen stage-1 prior + trainable action-expert; `forward(batch) -> (loss, metrics)`."""

    def __init__(self, expert: ActionExpert, prior: ContextualizerPrior | None) -> None:
        super().__init__()
        if (prior is None) == expert.config.use_latent:
            raise ValueError("a prior is needed exactly when ActionExpertConfig.use_latent is True")
        self.expert = expert
        self.prior = prior
        self.latent_from: LatentFrom = "sample"
        if prior is not None:
            prior.requires_grad_(False)

    def train(self, mode: bool = True) -> CLSDPAgent:
        """The frozen prior stays in eval mode (no dropout) while the expert trains."""
        super().train(mode)
        if self.prior is not None:
            self.prior.eval()
        return self

    def sample_latent(self, batch: dict, generator: torch.Generator | None = None) -> torch.Tensor | None:
        """z ~ p(z | own current image, instruction): (B, Z), or None; its mean or zeros as `latent_from` says.

        The prior is frozen (no gradient reaches its weights, the stop-gradient of stage 2), but z
        stays differentiable in the input image, which input attribution needs. A batch that
        carries the prior's (PRIOR_MEAN, PRIOR_LOG_STD) for its frames (training's cache: the prior
        is frozen and deterministic) is sampled from them without running it.
        """
        if self.prior is None:
            return None
        if self.latent_from == "zero":  # the prior is not run: its output would be thrown away
            image = batch[OBS_IMAGE]
            return image.new_zeros(image.shape[0], self.expert.config.latent_dim)
        if PRIOR_MEAN in batch:
            mu, log_std = batch[PRIOR_MEAN], batch[PRIOR_LOG_STD]
        else:
            mu, log_std = self.prior(batch[OBS_IMAGE][:, -1], batch[INSTRUCTION])
        return mu if self.latent_from == "mean" else sample_gaussian(mu, log_std, generator)

    def forward(self, batch: dict) -> tuple[torch.Tensor, dict[str, float]]:
        loss = self.expert.compute_loss(batch, self.sample_latent(batch))
        return loss, {"diffusion": loss.item(), "loss": loss.item()}

    def generate_actions(
        self, batch: dict, generator: torch.Generator | None = None, noise: torch.Tensor | None = None, **sampler_kw
    ) -> torch.Tensor:
        """Local observation window -> unnormalized action chunk (B, H, d_a); differentiable in the
        window (callers that only act wrap it in `torch.no_grad`, as the policies do)."""
        z = self.sample_latent(batch, generator)
        return self.expert.generate_actions(batch, z, generator, noise, **sampler_kw)
