"""Fitting a model to one fixed batch, for the models' "the loss falls over a few steps" tests."""

from __future__ import annotations

import torch


def fit_batch(model: torch.nn.Module, batch: dict, steps: int, lr: float = 3e-3) -> None:
    """`steps` Adam steps on `batch` (`model(batch) -> (loss, metrics)`), drawing noise from torch's global RNG."""
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    for _ in range(steps):
        loss, _ = model(batch)
        loss.backward()
        opt.step()
        opt.zero_grad()


def mean_loss(model: torch.nn.Module, batch: dict, draws: int = 4) -> float:
    """Mean loss on `batch` over `draws` fixed noise draws (seeds 0, 1, ...), so before/after compare like with like."""
    losses = []
    for seed in range(draws):
        torch.manual_seed(seed)
        with torch.no_grad():
            losses.append(model(batch)[0].item())
    return sum(losses) / len(losses)
