"""`clsdp train`: a thin tyro layer over `clsdp.training.train.run_training` (see that module)."""

from __future__ import annotations

import json

import tyro

from clsdp.training.train import TrainJob, run_training


def train_command(argv: list[str]) -> None:
    """Train a method's stage per agent (CLS-DP: contextualizer, then action-expert) or its joint policy."""
    job = tyro.cli(TrainJob, args=argv, prog="clsdp train")
    try:
        summaries = run_training(job)
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(f"clsdp train: error: {error}") from None
    except KeyboardInterrupt:
        raise SystemExit("clsdp train: interrupted; its checkpoints are kept: run it again with --resume "
                         "to continue from the latest") from None
    for summary in summaries:
        print(json.dumps(summary))
