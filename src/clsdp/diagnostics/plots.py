"""Figures of the learning diagnostics: predicted vs recorded joint targets, learning curves."""

from __future__ import annotations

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
