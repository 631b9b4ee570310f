"""One method on one task as a success cell: successes out of episodes, with the Wilson 95% interval.

The unit every `clsdp report` table is made of (`clsdp report seeds` and `clsdp report compare` use it
too), and the error all three raise on results files that cannot be combined. Reads and writes nothing.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from clsdp.evaluation.metrics import SuccessKey, success_rate, wilson_interval
from clsdp.evaluation.results import EvalResults
from clsdp.methods import METHODS


class ReportError(ValueError):
    """Results files that cannot be combined into one report (duplicates, conflicting labels)."""


@dataclass(frozen=True)
class Cell:
    """Table II: one method on one task."""

    source: str
    successes: int
    episodes: int
    percent: float
    low: float
    """Wilson 95% bounds, in percent."""
    high: float


def method_order(methods: Iterable[str]) -> list[str]:
    """Registered methods first, in registration order, then the others alphabetically."""
    rank = {m: i for i, m in enumerate(METHODS)}
    return sorted(set(methods), key=lambda m: (rank.get(m, len(rank)), m))


def success_cell(source: str, results: EvalResults, key: SuccessKey = "success_once") -> Cell:
    """One results file's successes under `key`, with its Wilson 95% interval."""
    n = len(results.episodes)
    successes = round(success_rate(results.episodes, key) * n)
    low, high = wilson_interval(successes, n)
    return Cell(source, successes, n, 100 * successes / n, 100 * low, 100 * high)
