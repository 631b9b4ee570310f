"""What the training loop measures every `TrainConfig.eval_every` steps, on the EMA weights.

* every stage: the stage's loss terms on held-out (validation-split) demo episodes, averaged over
  a fixed set of batches with fixed noise (`val/<term>`);
* policy stages: the open-loop action error (radians, executed slice, deployment sampler) on a
  few training and validation episodes (`open_loop/train/...`, `open_loop/val/...`, see
  `clsdp.diagnostics.open_loop`).

Measurements run under `torch.random.fork_rng`, so they never change the training's random
stream (an interrupted and resumed run still follows the uninterrupted one).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn
from torch.utils.data import DataLoader, Dataset

from clsdp.config.dims import TaskDims
from clsdp.diagnostics.open_loop import open_loop_error

Evaluator = Callable[[nn.Module, int, int], dict[str, float]]
"""(model with EMA weights, step, total steps) -> scalars to log."""


@dataclass
class ValidationData:
    """Held-out windows for the loss, and the datasets whose episodes the open-loop error reads."""

    val: Dataset | None
    train: Dataset | None = None
    episodes_per_split: int = 2
    """Open-loop episodes of each split (the first ones)."""
    loss_batches: int = 8
    batch_size: int = 32


@torch.no_grad()
def validation_loss(model: nn.Module, dataset: Dataset, loss_kwargs: dict[str, Any], batches: int,
                    batch_size: int, seed: int = 0) -> dict[str, float]:
    """Mean of the model's forward metrics over the first `batches` batches of a fixed shuffle."""
    was_training = model.training
    model.eval()
    device = next(model.parameters()).device
    g = torch.Generator().manual_seed(seed)
    loader = DataLoader(dataset, batch_size=batch_size, shuffle=True, generator=g)
    sums: dict[str, float] = {}
    n = 0
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        for i, batch in enumerate(loader):
            if i >= batches:
                break
            batch = {k: v.to(device) if torch.is_tensor(v) else v for k, v in batch.items()}
            _, metrics = model(batch, **loss_kwargs)
            for k, v in metrics.items():
                sums[k] = sums.get(k, 0.0) + float(v)
            n += 1
    model.train(was_training)
    return {f"val/{k}": v / n for k, v in sums.items() if k not in ("beta",)} if n else {}


def make_evaluator(data: ValidationData, loss_kwargs: Callable[[int, int], dict[str, Any]],
                   dims: TaskDims | None) -> Evaluator:
    """An `Evaluator` for the loop; `dims` None skips the open-loop error (non-policy stages)."""

    def evaluate(model: nn.Module, step: int, total: int) -> dict[str, float]:
        scalars: dict[str, float] = {}
        if data.val is not None:
            scalars.update(validation_loss(model, data.val, loss_kwargs(step, total), data.loss_batches, data.batch_size))
        if dims is None:
            return scalars
        with torch.random.fork_rng(devices=[]):
            for name, ds in (("train", data.train), ("val", data.val)):
                if ds is None:
                    continue
                episodes = ds.episodes[: data.episodes_per_split]
                scalars.update(open_loop_error(model, ds, dims, episodes).summary(f"open_loop/{name}"))
        return scalars

    return evaluate
