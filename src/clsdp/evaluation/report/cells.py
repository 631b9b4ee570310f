"""One method on one task as a success cell: successes out of episodes, with the Wilson 95% interval.

The unit every `clsdp report` table is made of (`clsdp report seeds` and `clsdp report compare` use it
too), and the error all three raise on results files that cannot be combined. A cell of several
trainings (training seeds) pools their episodes and keeps each training's count. Reads and writes nothing.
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
class Training:
    """One training's share of a cell."""

    source: str
    seed: int | None
    """Its training seed (`training_seed`), None where the file does not record it."""
    successes: int
    episodes: int

    @property
    def percent(self) -> float:
        return 100 * self.successes / self.episodes


@dataclass(frozen=True)
class Cell:
    """Table II: one method on one task (one training; `PooledCell` for several)."""

    source: str
    """The first training's results file."""
    successes: int
    episodes: int
    percent: float
    low: float
    """Wilson 95% bounds, in percent."""
    high: float

    @property
    def trainings(self) -> tuple[Training, ...]:
        """Each training's count, by training seed; empty for a cell of one training."""
        return ()


@dataclass(frozen=True)
class PooledCell(Cell):
    """A cell of several trainings: `successes` and `episodes` summed over them."""

    shares: tuple[Training, ...] = ()

    @property
    def trainings(self) -> tuple[Training, ...]:
        return self.shares


def training_seed(results: EvalResults) -> int | None:
    """The seed that trained the deployed stage (`trained_config.stage2.seed`), None where unrecorded."""
    seed = (results.trained_config or {}).get("stage2", {}).get("seed")
    return seed if isinstance(seed, int) and not isinstance(seed, bool) else None


def method_order(methods: Iterable[str]) -> list[str]:
    """Registered methods first, in registration order, then the others alphabetically."""
    rank = {m: i for i, m in enumerate(METHODS)}
    return sorted(set(methods), key=lambda m: (rank.get(m, len(rank)), m))


def success_cell(source: str, results: EvalResults, key: SuccessKey = "success_once") -> Cell:
    """One results file's successes under `key`, with its Wilson 95% interval."""
    return pooled_cell([(source, results)], key)


def pooled_cell(trainings: list[tuple[str, EvalResults]], key: SuccessKey = "success_once") -> Cell:
    """Several trainings' results files as one cell: successes and episodes summed (so the rate is the mean
    of theirs when they ran the same seeds), the Wilson 95% interval of the sums, and each training's count."""
    shares = tuple(Training(source, training_seed(r), round(success_rate(r.episodes, key) * len(r.episodes)),
                            len(r.episodes)) for source, r in trainings)
    successes, n = sum(t.successes for t in shares), sum(t.episodes for t in shares)
    low, high = wilson_interval(successes, n)
    if len(shares) == 1:
        return Cell(shares[0].source, successes, n, 100 * successes / n, 100 * low, 100 * high)
    return PooledCell(shares[0].source, successes, n, 100 * successes / n, 100 * low, 100 * high, shares)
