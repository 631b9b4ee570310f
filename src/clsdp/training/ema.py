"""Exponential moving average of a model's trainable weights, owned by the training loop.

Only parameters with `requires_grad` are averaged; buffers (normalizer statistics) are never
averaged: `ema_weights` swaps the averaged parameters into the live model, whose buffers are used
as they are, and restores the training weights on exit.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch
from torch import nn

from clsdp.config.training import EMAConfig


class EMA:
    """Shadow copies of the trainable parameters of one model."""

    def __init__(self, model: nn.Module, cfg: EMAConfig) -> None:
        self.cfg = cfg
        self.shadow = {n: p.detach().clone() for n, p in model.named_parameters() if p.requires_grad}

    @torch.no_grad()
    def update(self, model: nn.Module, step: int) -> None:
        """shadow <- decay * shadow + (1 - decay) * param, decay from `EMAConfig.decay(step)`; one
        multi-tensor lerp over all parameters (torch's foreach kernel, as torch.optim uses)."""
        params = dict(model.named_parameters())
        torch._foreach_lerp_(list(self.shadow.values()), [params[n].detach() for n in self.shadow],
                             1.0 - self.cfg.decay(step))

    def state_dict(self) -> dict[str, torch.Tensor]:
        return dict(self.shadow)

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        if state.keys() != self.shadow.keys():
            raise ValueError("EMA state does not match the model's trainable parameters")
        for name, t in state.items():
            self.shadow[name].copy_(t)


@contextmanager
def ema_weights(model: nn.Module, ema: EMA) -> Iterator[nn.Module]:
    """Temporarily load the EMA weights into `model` (for eval or saving); restore them afterwards."""
    params = dict(model.named_parameters())
    backup = {n: params[n].detach().clone() for n in ema.shadow}
    with torch.no_grad():
        for n, t in ema.shadow.items():
            params[n].copy_(t)
    try:
        yield model
    finally:
        with torch.no_grad():
            for n, t in backup.items():
                params[n].copy_(t)
