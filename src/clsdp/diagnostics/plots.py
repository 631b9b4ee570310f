"""Figures of the learning diagnostics: predicted vs recorded joint targets, learning curves."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from clsdp.atomic import atomic_output
from clsdp.constants import ACTION_DIM, ARM_DOF


def plot_episode(episode: dict[str, np.ndarray], path: Path, title: str) -> None:
    """One subplot per arm joint (of every agent in the action): recorded vs open-loop predicted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps, pred, rec = episode["steps"], episode["predicted"], episode["recorded"]
    agents = pred.shape[-1] // ACTION_DIM
    fig, axes = plt.subplots(agents, ARM_DOF, figsize=(2.2 * ARM_DOF, 2.0 * agents), squeeze=False, sharex=True)
    for a in range(agents):
        for j in range(ARM_DOF):
            ax, d = axes[a][j], a * ACTION_DIM + j
            ax.plot(steps, rec[:, d], color="black", lw=1.2, label="recorded")
            ax.plot(steps, pred[:, d], color="tab:red", lw=0.9, ls="--", label="predicted")
            ax.set_title(f"agent {a} joint {j}" if agents > 1 else f"joint {j}", fontsize=8)
            ax.tick_params(labelsize=6)
    axes[0][0].legend(fontsize=6)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    with atomic_output(Path(path)) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


CURVE_KEYS = ("open_loop/train/arm_median", "open_loop/val/arm_median")
"""The learning-curve series: the open-loop error on training and validation episodes."""


def read_curves(metrics_file: Path) -> dict[str, list[tuple[int, float]]]:
    """`metrics.jsonl` -> {key: [(step, value), ...]} for the CURVE_KEYS and `val/loss`."""
    curves: dict[str, list[tuple[int, float]]] = {}
    for line in Path(metrics_file).read_text().splitlines():
        row = json.loads(line)
        for key in (*CURVE_KEYS, "val/loss"):
            if key in row:
                curves.setdefault(key, []).append((int(row["step"]), float(row[key])))
    return curves


def plot_curves(runs: dict[str, dict[str, list[tuple[int, float]]]], path: Path, title: str) -> None:
    """Open-loop error against training steps, one line per (run, split), log scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.0))
    for i, (name, curves) in enumerate(runs.items()):
        for key, style in zip(CURVE_KEYS, ("--", "-"), strict=True):
            if key in curves:
                steps, values = zip(*curves[key], strict=True)
                split = key.split("/")[1]
                ax.plot(steps, values, style, color=f"C{i}", marker="o", ms=3, label=f"{name} ({split})")
    ax.set_yscale("log")
    ax.set_xlabel("training step")
    ax.set_ylabel("open-loop error, median max-joint (rad)")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    with atomic_output(Path(path)) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
