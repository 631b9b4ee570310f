"""Conditional 1D U-Net over an action chunk, after diffusion_policy's ConditionalUnet1D.

Conditioning: FiLM (per-channel scale and bias) in every residual block from the diffusion-step
embedding concatenated with the global observation condition; plus cross-attention from the
temporal feature map to the latent tokens of z, in the down-sampling and bottleneck (mid) stages
only — the up-sampling stages see z only through the skip connections (CLS-DP design).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from clsdp.config.models import UNetConfig


def sinusoidal_embedding(t: torch.Tensor, dim: int) -> torch.Tensor:
    """Diffusion steps (B,) -> (B, dim) sin/cos features at geometric frequencies."""
    half = dim // 2
    freqs = torch.exp(-math.log(10000.0) * torch.arange(half, device=t.device, dtype=torch.float32) / (half - 1))
    args = t.float()[:, None] * freqs[None]  # (B, half)
    return torch.cat([args.sin(), args.cos()], dim=-1)


class Conv1dBlock(nn.Sequential):
    """Conv1d -> GroupNorm -> Mish on (B, C, T)."""

    def __init__(self, c_in: int, c_out: int, kernel: int, groups: int) -> None:
        super().__init__(nn.Conv1d(c_in, c_out, kernel, padding=kernel // 2), nn.GroupNorm(groups, c_out), nn.Mish())


class FiLMResBlock(nn.Module):
    """Residual block whose first conv output is modulated by FiLM(cond): (B, C_in, T) -> (B, C_out, T)."""

    def __init__(self, c_in: int, c_out: int, cond_dim: int, kernel: int, groups: int) -> None:
        super().__init__()
        self.block1 = Conv1dBlock(c_in, c_out, kernel, groups)
        self.block2 = Conv1dBlock(c_out, c_out, kernel, groups)
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * c_out))
        self.residual = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else nn.Identity()

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        # (1 + scale): the block starts near the identity modulation instead of near zero, which
        # made the small cpu-preset U-Net learn noticeably faster.
        scale, bias = self.film(cond).unsqueeze(-1).chunk(2, dim=1)  # (B, C_out, 1) each
        h = self.block1(x) * (1.0 + scale) + bias
        return self.block2(h) + self.residual(x)


class LatentCrossAttention(nn.Module):
    """x (B, C, T) attends to context tokens (B, M, D_ctx); pre-norm residual."""

    def __init__(self, channels: int, ctx_dim: int, heads: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(channels)
        self.attn = nn.MultiheadAttention(channels, heads, kdim=ctx_dim, vdim=ctx_dim, batch_first=True)

    def forward(self, x: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        h = self.norm(x.transpose(1, 2))  # (B, T, C)
        out, _ = self.attn(h, context, context, need_weights=False)
        return x + out.transpose(1, 2)


class ConditionalUnet1D(nn.Module):
    """Noise predictor eps(a^k, k, cond, z): sample (B, T, D) -> (B, T, D).

    `ctx_dim=None` builds no cross-attention blocks (the "w/o CLS" ablation).
    """

    def __init__(self, cfg: UNetConfig, input_dim: int, global_cond_dim: int, ctx_dim: int | None) -> None:
        super().__init__()
        e = cfg.step_embed_dim
        self.step_embed_dim = e
        self.step_mlp = nn.Sequential(nn.Linear(e, 4 * e), nn.Mish(), nn.Linear(4 * e, e))
        cond_dim = e + global_cond_dim
        k, g = cfg.kernel_size, cfg.n_groups

        def res(c_in: int, c_out: int) -> FiLMResBlock:
            return FiLMResBlock(c_in, c_out, cond_dim, k, g)

        def attn(c: int) -> nn.Module:
            return LatentCrossAttention(c, ctx_dim, cfg.attn_heads) if ctx_dim is not None else nn.Identity()

        dims = (input_dim, *cfg.down_dims)
        self.down = nn.ModuleList()
        for i, (c_in, c_out) in enumerate(zip(dims[:-1], dims[1:], strict=True)):
            last = i == len(cfg.down_dims) - 1
            self.down.append(nn.ModuleDict({
                "res1": res(c_in, c_out), "res2": res(c_out, c_out), "attn": attn(c_out),
                "resample": nn.Identity() if last else nn.Conv1d(c_out, c_out, 3, 2, 1),
            }))
        c_mid = cfg.down_dims[-1]
        self.mid = nn.ModuleDict({"res1": res(c_mid, c_mid), "attn": attn(c_mid), "res2": res(c_mid, c_mid)})
        self.up = nn.ModuleList()
        ups = list(zip(cfg.down_dims[:-1], cfg.down_dims[1:], strict=True))[::-1]
        for c_skip_out, c_in in ups:
            self.up.append(nn.ModuleDict({
                "res1": res(2 * c_in, c_skip_out), "res2": res(c_skip_out, c_skip_out),
                "resample": nn.ConvTranspose1d(c_skip_out, c_skip_out, 4, 2, 1),
            }))
        self.final = nn.Sequential(Conv1dBlock(cfg.down_dims[0], cfg.down_dims[0], k, g), nn.Conv1d(cfg.down_dims[0], input_dim, 1))

    def forward(
        self, sample: torch.Tensor, timestep: torch.Tensor, global_cond: torch.Tensor, context: torch.Tensor | None
    ) -> torch.Tensor:
        """sample (B, T, D), timestep (B,), global_cond (B, G), context (B, M, D_ctx) or None."""
        cond = torch.cat([self.step_mlp(sinusoidal_embedding(timestep, self.step_embed_dim)), global_cond], -1)
        x = sample.transpose(1, 2)  # (B, D, T)
        skips = []
        for level in self.down:
            x = level["res2"](level["res1"](x, cond), cond)
            x = self._attend(level["attn"], x, context)
            skips.append(x)
            x = level["resample"](x)
        x = self._attend(self.mid["attn"], self.mid["res1"](x, cond), context)
        x = self.mid["res2"](x, cond)
        for level in self.up:
            x = torch.cat([x, skips.pop()], dim=1)  # (B, 2C, T')
            x = level["resample"](level["res2"](level["res1"](x, cond), cond))
        return self.final(x).transpose(1, 2)  # (B, T, D)

    @staticmethod
    def _attend(block: nn.Module, x: torch.Tensor, context: torch.Tensor | None) -> torch.Tensor:
        return block(x, context) if isinstance(block, LatentCrossAttention) else x
