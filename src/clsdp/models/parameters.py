"""Parameter counts of modules (the one place that sums `numel`)."""

from __future__ import annotations

from torch import nn


def count_parameters(*modules: nn.Module | None) -> dict[str, int]:
    """{"trainable": n, "frozen": n} over `modules` (None entries are skipped)."""
    params = [p for m in modules if m is not None for p in m.parameters()]
    trainable = sum(p.numel() for p in params if p.requires_grad)
    return {"trainable": trainable, "frozen": sum(p.numel() for p in params) - trainable}


def total_parameters(*modules: nn.Module | None) -> int:
    """All parameters of `modules`, trainable and frozen."""
    counts = count_parameters(*modules)
    return counts["trainable"] + counts["frozen"]
