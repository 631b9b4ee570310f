"""Stop a stage once its validation scalar has stopped improving (`TrainConfig.stop_patience`).

The rule: after every evaluation (each `eval_every` steps) the monitored scalar (lower is better,
`TrainConfig.stop_metric`, by default the open-loop error on validation episodes) either improves
on the best so far by more than `stop_min_improvement` (relative), or counts as stale; after
`stop_patience` stale evaluations in a row the run saves a checkpoint at that step and ends. The
checkpoint's config.json records the rule and where it fired (`STOP_RECORD`), which makes the run
finished for `--resume` and the benchmark, and travels into every results file evaluated from it.
The learning-rate schedule stays the full run's.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from clsdp.config.training import TrainConfig

STOP_RECORD = "early_stop"
"""The key of a checkpoint's config.json that says the run stopped there, and by which rule."""


@dataclass
class Plateau:
    """The stopping rule's state over one run's evaluations."""

    metric: str
    patience: int
    min_improvement: float
    best: float = math.inf
    best_step: int = 0
    stale: int = 0

    @classmethod
    def of(cls, cfg: TrainConfig) -> Plateau | None:
        """The rule of `cfg` (None when it trains all its steps)."""
        return cls(cfg.stop_metric, cfg.stop_patience, cfg.stop_min_improvement) if cfg.stop_patience else None

    def observe(self, step: int, scalars: dict[str, float]) -> bool:
        """Take one evaluation's scalars; whether the run stops here."""
        if self.metric not in scalars:
            raise ValueError(f"TrainConfig.stop_metric {self.metric!r} is not measured by this stage's evaluation "
                             f"(it logs {sorted(scalars)})")
        value = float(scalars[self.metric])
        if value < self.best * (1.0 - self.min_improvement):
            self.best, self.best_step, self.stale = value, step, 0
        else:
            self.stale += 1
        return self.stale >= self.patience

    def replay(self, metrics_file: Path) -> None:
        """Observe the evaluations a resumed run logged before (its metrics.jsonl rows with the metric)."""
        if not metrics_file.is_file():
            return
        for line in metrics_file.read_text().splitlines():
            row = json.loads(line)
            if self.metric in row:
                self.observe(row["step"], row)

    def record(self, step: int) -> dict[str, Any]:
        """What the stopping checkpoint's config.json keeps under `STOP_RECORD`."""
        return {"stopped_at_step": step, "metric": self.metric, "patience": self.patience,
                "min_improvement": self.min_improvement, "best": self.best, "best_step": self.best_step}
