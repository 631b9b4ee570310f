"""Stage 1: the per-agent contextualizer, a conditional VAE over all agents' near-future joints.

For agent i (paper, Sec. "Collaborative Latent Space"):

* prior p(z | o_t, l): own image tokens and instruction tokens, fused by joint self-attention
  over [learned query; text tokens; image tokens] ("fuses the embeddings with Transformer
  layers"), so that attention spans both modalities; the query's output gives (mu_p, log sigma_p),
  and its attention over text vs image tokens is readable via `return_attention`;
* multi-agent kinematics encoder: a Transformer over every agent's future joints s[t+1 : t+H]
  gives a residual (mu_E, log sigma_E); posterior q = N(mu_p + mu_E, sigma_E);
* decoder: a Transformer from (own s_t, z) *only* to every agent's s[t+1 : t+H];
* loss = beta * KL(q || p) + reconstruction error, both as per-sample *sums* averaged over the
  batch: the squared error summed over every valid element of the N x H x d_s future (normalized
  joint space, padding masked), the KL summed over the latent dimensions. One reduction for both
  terms keeps beta the paper's relative weight; averaging the reconstruction over elements while
  summing the KL would multiply beta by N * H * d_s (144 for two agents) and invite posterior
  collapse.

Reads batch keys OBS_IMAGE, OBS_STATE, INSTRUCTION, PRIV_FUTURE_STATES, PRIV_FUTURE_IS_PAD.
Stage 2 keeps only `ContextualizerPrior`, frozen.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from diffusers.utils.torch_utils import randn_tensor
from torch import nn

from clsdp.config.models import ContextualizerConfig
from clsdp.constants import INSTRUCTION, OBS_IMAGE, OBS_STATE, PRIV_FUTURE_IS_PAD, PRIV_FUTURE_STATES
from clsdp.models.encoders import build_prior_encoders, random_shift
from clsdp.normalizer import Normalizer

ACTIVE_KL_NATS = 0.01
"""A latent dimension whose mean KL(q || p) exceeds this many nats counts as active."""


def gaussian_kl_per_dim(mu_q: torch.Tensor, logsig_q: torch.Tensor, mu_p: torch.Tensor, logsig_p: torch.Tensor
                        ) -> torch.Tensor:
    """KL(N(mu_q, sig_q^2) || N(mu_p, sig_p^2)) per dimension of diagonal Gaussians: (..., Z) -> (..., Z).

    Closed form: log(sig_p / sig_q) + (sig_q^2 + (mu_q - mu_p)^2) / (2 sig_p^2) - 1/2.
    """
    var_ratio = torch.exp(2.0 * (logsig_q - logsig_p))
    mean_term = (mu_q - mu_p) ** 2 * torch.exp(-2.0 * logsig_p)
    return logsig_p - logsig_q + 0.5 * (var_ratio + mean_term) - 0.5


def gaussian_kl(mu_q: torch.Tensor, logsig_q: torch.Tensor, mu_p: torch.Tensor, logsig_p: torch.Tensor) -> torch.Tensor:
    """`gaussian_kl_per_dim` summed over the last axis: (..., Z) -> (...)."""
    return gaussian_kl_per_dim(mu_q, logsig_q, mu_p, logsig_p).sum(dim=-1)


def reconstruction_error(recon: torch.Tensor, target: torch.Tensor, is_pad: torch.Tensor) -> torch.Tensor:
    """Squared error summed per sample over the valid steps: recon, target (B, N, H, d_s), is_pad (B, H) -> (B,)."""
    valid = (~is_pad.bool())[:, None, :, None].to(recon.dtype)  # (B, 1, H, 1)
    return ((recon - target) ** 2 * valid).sum(dim=(1, 2, 3))


def sample_gaussian(mu: torch.Tensor, log_std: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
    """mu + sigma * eps for diagonal Gaussians (B, Z); a CPU generator also works for GPU tensors."""
    eps = randn_tensor(mu.shape, generator=generator, device=mu.device, dtype=mu.dtype)
    return mu + torch.exp(log_std) * eps


def kl_beta_at(step: int, total_steps: int, cfg: ContextualizerConfig) -> float:
    """Linear warm-up of beta: 0 at step 0, `kl_beta` from `kl_warmup_fraction * total_steps` on."""
    warmup = cfg.kl_warmup_fraction * total_steps
    if warmup <= 0:
        return cfg.kl_beta
    return cfg.kl_beta * min(1.0, step / warmup)


class FusionLayer(nn.Module):
    """Pre-norm Transformer layer: self-attention over the joint token sequence, then an MLP."""

    def __init__(self, d: int, heads: int, dropout: float) -> None:
        super().__init__()
        self.norm_attn, self.norm_ff = nn.LayerNorm(d), nn.LayerNorm(d)
        self.attn = nn.MultiheadAttention(d, heads, dropout=dropout, batch_first=True)
        self.ff = nn.Sequential(nn.Linear(d, 4 * d), nn.GELU(), nn.Dropout(dropout), nn.Linear(4 * d, d))

    def forward(self, x: torch.Tensor, pad: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """x (B, S, d), pad (B, S) True = padding, mask (S, S) True = not attended -> x (B, S, d), attn (B, heads, S, S)."""
        h = self.norm_attn(x)
        attended, attn = self.attn(h, h, h, key_padding_mask=pad, attn_mask=mask, need_weights=True,
                                   average_attn_weights=False)
        x = x + attended
        return x + self.ff(self.norm_ff(x)), attn


class JointFusion(nn.Module):
    """Fuses text and image tokens by joint self-attention over [query; text; image].

    Every token attends over both modalities; a learned query token (which attends to the text and
    image tokens, not to itself) is the fused summary. Its attention over the tokens is what the
    text-vs-image analysis reads: per layer, its weights on the text tokens and on the image tokens
    sum to 1. A learned type embedding tells the two modalities apart.
    """

    def __init__(self, d: int, heads: int, layers: int, dropout: float) -> None:
        super().__init__()
        self.query = nn.Parameter(torch.randn(1, 1, d) * 0.02)
        self.modality = nn.Parameter(torch.randn(2, d) * 0.02)  # text, image
        self.layers = nn.ModuleList(FusionLayer(d, heads, dropout) for _ in range(layers))

    def forward(self, text: torch.Tensor, text_valid: torch.Tensor, image: torch.Tensor
                ) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """text (B, T, d), text_valid (B, T), image (B, P, d) -> summary (B, d), query attention per layer
        (B, heads, T + P): each head's weights on [text tokens; image tokens], padded text tokens 0."""
        b, t, p = text.shape[0], text.shape[1], image.shape[1]
        x = torch.cat([self.query.expand(b, -1, -1), text + self.modality[0], image + self.modality[1]], dim=1)
        pad = torch.cat([text_valid.new_zeros(b, 1), ~text_valid, text_valid.new_zeros(b, p)], dim=1)  # (B, S)
        mask = torch.zeros(1 + t + p, 1 + t + p, dtype=torch.bool, device=x.device)
        mask[0, 0] = True  # the query summarizes the tokens: it does not attend to itself
        maps = []
        for layer in self.layers:
            x, attn = layer(x, pad, mask)
            maps.append(attn[:, :, 0, 1:])  # (B, heads, T + P)
        return x[:, 0], maps


class ContextualizerPrior(nn.Module):
    """p(z | o_t, l): image (B, 3, h, w) in [0, 1] + instructions list[str] -> mu_p, log sigma_p (B, Z)."""

    def __init__(self, cfg: ContextualizerConfig, load_pretrained: bool = True) -> None:
        super().__init__()
        self.image_encoder, self.text_encoder = build_prior_encoders(cfg.prior_encoders, load_pretrained)
        d = cfg.d_model
        self.image_proj = nn.Linear(self.image_encoder.out_dim, d)
        self.text_proj = nn.Linear(self.text_encoder.out_dim, d)
        self.fusion = JointFusion(d, cfg.n_heads, cfg.fusion_layers, cfg.dropout)
        self.head = nn.Sequential(nn.LayerNorm(d), nn.Linear(d, 2 * cfg.latent_dim))
        self.image_shift = cfg.prior_random_shift

    def forward(
        self, image: torch.Tensor, instructions: list[str], return_attention: bool = False
    ) -> tuple[torch.Tensor, ...]:
        """-> (mu_p, logsig_p), each (B, Z); plus, if asked, `PriorAttention` (the fused query's weights).
        While training, the image is randomly shifted by up to `prior_random_shift` pixels."""
        if self.training and self.image_shift:
            image = random_shift(image, self.image_shift)
        img = self.image_proj(self.image_encoder(image))  # (B, P, d)
        tokens, valid = self.text_encoder(instructions)  # (B, T, D_text), (B, T)
        summary, maps = self.fusion(self.text_proj(tokens), valid, img)  # (B, d)
        mu, logsig = self.head(summary).chunk(2, dim=-1)  # (B, Z) each
        if not return_attention:
            return mu, logsig
        return mu, logsig, PriorAttention(tuple(maps), valid)


@dataclass(frozen=True)
class PriorAttention:
    """The fused query's attention in every fusion layer over [text tokens; image tokens]."""

    maps: tuple[torch.Tensor, ...]
    """Per layer (B, heads, T + P); each head's row sums to 1."""
    text_valid: torch.Tensor
    """(B, T) True where a text token is real (padded slots get weight 0)."""

    @property
    def num_text(self) -> int:
        """T: text token slots."""
        return self.text_valid.shape[1]

    def head_masses(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(text mass, image mass), each (L, B, heads): each head's weight on each modality; they sum to 1."""
        stacked = torch.stack(self.maps)  # (L, B, heads, T + P)
        return stacked[..., : self.num_text].sum(-1), stacked[..., self.num_text :].sum(-1)

    def masses(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(text mass, image mass), each (L, B): the heads' mean weight on each modality per layer."""
        text, image = self.head_masses()
        return text.mean(-1), image.mean(-1)


class KinematicsEncoder(nn.Module):
    """All agents' futures (B, N, H, d_s) normalized + pad mask (B, H) -> mu_E, log sigma_E (B, Z)."""

    def __init__(self, cfg: ContextualizerConfig) -> None:
        super().__init__()
        d, dims = cfg.d_model, cfg.dims
        self.in_proj = nn.Linear(dims.state_dim, d)
        self.agent_emb = nn.Parameter(torch.randn(dims.num_agents, 1, d) * 0.02)
        self.time_emb = nn.Parameter(torch.randn(1, dims.horizon, d) * 0.02)
        self.cls = nn.Parameter(torch.randn(1, 1, d) * 0.02)
        layer = nn.TransformerEncoderLayer(d, cfg.n_heads, 4 * d, cfg.dropout, batch_first=True, norm_first=True)
        self.encoder = nn.TransformerEncoder(layer, cfg.encoder_layers, enable_nested_tensor=False)
        self.head = nn.Sequential(nn.LayerNorm(d), nn.Linear(d, 2 * cfg.latent_dim))

    def forward(self, future: torch.Tensor, is_pad: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b, n, h, _ = future.shape
        x = self.in_proj(future) + self.agent_emb + self.time_emb  # (B, N, H, d)
        x = torch.cat([self.cls.expand(b, -1, -1), x.flatten(1, 2)], dim=1)  # (B, 1 + N*H, d)
        pad = torch.cat([is_pad.new_zeros(b, 1), is_pad.unsqueeze(1).expand(b, n, h).flatten(1)], dim=1)
        out = self.encoder(x, src_key_padding_mask=pad)[:, 0]  # (B, d)
        mu, logsig = self.head(out).chunk(2, dim=-1)
        return mu, logsig


class KinematicsDecoder(nn.Module):
    """(own s_t (B, d_s) normalized, z (B, Z)) -> all agents' s[t+1 : t+H] (B, N, H, d_s) normalized."""

    def __init__(self, cfg: ContextualizerConfig) -> None:
        super().__init__()
        d, dims = cfg.d_model, cfg.dims
        self.state_proj = nn.Linear(dims.state_dim, d)
        self.latent_proj = nn.Linear(cfg.latent_dim, d)
        self.memory_type = nn.Parameter(torch.randn(1, 2, d) * 0.02)
        self.queries = nn.Parameter(torch.randn(1, dims.num_agents * dims.horizon, d) * 0.02)
        layer = nn.TransformerDecoderLayer(d, cfg.n_heads, 4 * d, cfg.dropout, batch_first=True, norm_first=True)
        self.decoder = nn.TransformerDecoder(layer, cfg.decoder_layers)
        self.out = nn.Sequential(nn.LayerNorm(d), nn.Linear(d, dims.state_dim))
        self.num_agents, self.horizon = dims.num_agents, dims.horizon

    def forward(self, own_state: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        b = z.shape[0]
        memory = torch.stack([self.state_proj(own_state), self.latent_proj(z)], dim=1) + self.memory_type  # (B, 2, d)
        out = self.decoder(self.queries.expand(b, -1, -1), memory)  # (B, N*H, d)
        return self.out(out).view(b, self.num_agents, self.horizon, -1)  # (B, N, H, d_s)


class Contextualizer(nn.Module):
    """The stage-1 CVAE of one agent; `forward(batch, kl_beta) -> (loss, metrics)`."""

    def __init__(self, cfg: ContextualizerConfig, normalizer: Normalizer, load_pretrained: bool = True) -> None:
        super().__init__()
        self.config = cfg
        self.normalizer = normalizer
        self.prior = ContextualizerPrior(cfg, load_pretrained)
        self.kinematics_encoder = KinematicsEncoder(cfg)
        self.decoder = KinematicsDecoder(cfg)

    def _own_state(self, batch: dict) -> torch.Tensor:
        """Own current qpos s_t, normalized: (B, d_s) from OBS_STATE (B, L, d_s)."""
        return self.normalizer.normalize(OBS_STATE, batch[OBS_STATE][:, -1])

    def decode(self, batch: dict, z: torch.Tensor) -> torch.Tensor:
        """Reconstruct every agent's normalized future (B, N, H, d_s) from own s_t and z (B, Z) only."""
        return self.decoder(self._own_state(batch), z)

    def forward(self, batch: dict, kl_beta: float) -> tuple[torch.Tensor, dict[str, float]]:
        """Batch: OBS_IMAGE (B, L, 3, h, w), OBS_STATE (B, L, d_s), INSTRUCTION list[str],
        PRIV_FUTURE_STATES (B, N, H, d_s), PRIV_FUTURE_IS_PAD (B, H)."""
        future = self.normalizer.normalize(PRIV_FUTURE_STATES, batch[PRIV_FUTURE_STATES])  # (B, N, H, d_s)
        is_pad = batch[PRIV_FUTURE_IS_PAD].bool()  # (B, H)
        mu_p, logsig_p = self.prior(batch[OBS_IMAGE][:, -1], batch[INSTRUCTION])  # (B, Z) each
        mu_e, logsig_q = self.kinematics_encoder(future, is_pad)
        mu_q = mu_p + mu_e
        z = mu_q + torch.exp(logsig_q) * torch.randn_like(mu_q)  # reparameterized posterior sample
        recon = self.decode(batch, z)  # (B, N, H, d_s)
        recon_loss = reconstruction_error(recon, future, is_pad).mean()
        kl_per_dim = gaussian_kl_per_dim(mu_q, logsig_q, mu_p, logsig_p)  # (B, Z)
        kld = kl_per_dim.sum(-1).mean()
        loss = recon_loss + kl_beta * kld
        metrics = {"recon": recon_loss.item(), "kld": kld.item(), "beta": kl_beta, "loss": loss.item()}
        if not self.training:
            metrics.update(self.latent_usage(batch, future, is_pad, kl_per_dim, mu_p))
        return loss, metrics

    @torch.no_grad()
    def latent_usage(self, batch: dict, future: torch.Tensor, is_pad: torch.Tensor, kl_per_dim: torch.Tensor,
                     mu_p: torch.Tensor) -> dict[str, float]:
        """What z carries (evaluation only): active latent dimensions, and the reconstruction when z
        is zeroed or set to the prior mean (what deployment sees) instead of a posterior sample.

        A dimension is active when its batch-mean KL exceeds `ACTIVE_KL_NATS`; if `recon_z_zero`
        is no worse than `recon`, the decoder ignores z (posterior collapse).
        """
        mean_kl = kl_per_dim.mean(0)  # (Z,)
        return {
            "active_dims": float((mean_kl > ACTIVE_KL_NATS).sum()),
            "kld_max_dim": float(mean_kl.max()),
            "recon_z_zero": reconstruction_error(self.decode(batch, torch.zeros_like(mu_p)), future, is_pad).mean().item(),
            "recon_prior_mean": reconstruction_error(self.decode(batch, mu_p), future, is_pad).mean().item(),
        }
