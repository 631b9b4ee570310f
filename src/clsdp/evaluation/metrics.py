"""Pure metrics of evaluation episodes: success rate, Wilson score interval, paired McNemar test,
condition progress, hand-overs, parameter efficiency.

Reads nothing and writes nothing; `clsdp.evaluation.report` builds the tables from these.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from statistics import fmean, median
from typing import Literal

from scipy.stats import binomtest, norm

from clsdp.evaluation.results import Episode

SuccessKey = Literal["success_once", "success_at_end", "success_original_once"]
SUCCESS_KEYS: tuple[str, ...] = ("success_once", "success_at_end", "success_original_once")
"""`success_original_once` is RoboFactory's original check (the paper's numbers use it)."""


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval (without continuity correction) of a binomial proportion.

    Returns (low, high) as fractions in [0, 1]; Newcombe (1998), method 3.
    """
    if n <= 0:
        raise ValueError(f"wilson_interval needs n > 0 trials, got n={n}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must lie in [0, n={n}], got {successes}")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    z = float(norm.ppf(0.5 + confidence / 2))
    p = successes / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z / denominator * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # At p = 0 (p = 1) the low (high) bound is exactly 0 (1); floating point lands just beside it.
    low = 0.0 if successes == 0 else centre - half
    high = 1.0 if successes == n else centre + half
    return low, high


def success_rate(episodes: Sequence[Episode], key: SuccessKey = "success_once") -> float:
    """Fraction of episodes whose `key` flag is true."""
    if key not in SUCCESS_KEYS:
        raise ValueError(f"key must be one of {SUCCESS_KEYS}, got {key!r}")
    if not episodes:
        raise ValueError("success_rate of no episodes")
    flags = [getattr(e, key) for e in episodes]
    if any(f is None for f in flags):
        raise ValueError(f"{key} was not recorded for these episodes (a version-1 results file)")
    return sum(flags) / len(episodes)


@dataclass(frozen=True)
class PairedOutcome:
    """Two evaluations on the same seeds: the seeds only one of them solved, and the exact McNemar test."""

    only_first: int
    only_second: int
    both: int
    p_value: float
    """Exact two-sided McNemar test: a binomial test of `only_first` among the discordant seeds."""


def paired_outcome(first: Sequence[Episode], second: Sequence[Episode],
                   key: SuccessKey = "success_once") -> PairedOutcome:
    """Seed by seed over `first`'s episodes; raises ValueError when `second` lacks one of their seeds."""
    solved_second = {e.seed: getattr(e, key) for e in second}
    missing = sorted({e.seed for e in first} - solved_second.keys())
    if missing:
        raise ValueError(f"paired_outcome: seeds {missing[:5]} are not in the second evaluation")
    outcomes = [(getattr(e, key), solved_second[e.seed]) for e in first]
    only_first, only_second = outcomes.count((True, False)), outcomes.count((False, True))
    p_value = binomtest(only_first, only_first + only_second).pvalue if only_first + only_second else 1.0
    return PairedOutcome(only_first, only_second, outcomes.count((True, True)), float(p_value))


def pooled_paired_outcome(pairs: Sequence[tuple[Sequence[Episode], Sequence[Episode]]],
                          key: SuccessKey = "success_once") -> PairedOutcome:
    """Several trainings paired seed by seed (each with the other side's of the same training seed): the
    discordant and concordant seeds summed over the pairs, and the exact McNemar test on the sums (it treats
    the trainings' episodes as independent pairs)."""
    outcomes = [paired_outcome(first, second, key) for first, second in pairs]
    if len(outcomes) == 1:
        return outcomes[0]
    only_first, only_second = sum(o.only_first for o in outcomes), sum(o.only_second for o in outcomes)
    p_value = binomtest(only_first, only_first + only_second).pvalue if only_first + only_second else 1.0
    return PairedOutcome(only_first, only_second, sum(o.both for o in outcomes), float(p_value))


def holm_adjusted(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the input's order: those below alpha are the hypotheses the
    procedure rejects with a family-wise error rate of at most alpha over all of them."""
    order = sorted(range(len(p_values)), key=lambda i: p_values[i])
    adjusted = [1.0] * len(p_values)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(p_values) - rank) * p_values[i]))
        adjusted[i] = running
    return adjusted


@dataclass(frozen=True)
class ConditionProgress:
    """How often, and how early, one task condition held over a set of episodes."""

    name: str
    reached: int
    """Episodes in which the condition held at some step."""
    episodes: int
    median_first_step: float
    """Median over those episodes of the first step it held."""
    from_first_step: int = 0
    """Episodes in which it held from the first step: met by the initial state, not by the policy."""


def condition_progress(episodes: Sequence[Episode]) -> list[ConditionProgress]:
    """Per condition that held in some episode (recorded in its `first_steps`), ordered by how early it is
    typically first met."""
    names = sorted({name for e in episodes for name in e.first_steps})
    rows = []
    for name in names:
        steps = [e.first_steps[name] for e in episodes if name in e.first_steps]
        rows.append(ConditionProgress(name, len(steps), len(episodes), float(median(steps)), steps.count(1)))
    return sorted(rows, key=lambda r: (-r.reached, r.median_first_step, r.name))


@dataclass(frozen=True)
class HandOver:
    """One hand-over of a turn-taking task (`below` placed, then the next arm brings `above` over the
    goal), over a file's episodes, from their first steps."""

    below: str
    above: str
    episodes: int
    placed: int
    """Episodes in which `below` was placed."""
    early: int
    """Episodes in which `above` came over the goal before `below` was placed (or where it never was):
    the waiting arm moved in too soon."""
    after: int
    """Episodes in which `above` came over the goal after `below` was placed."""
    never: int
    """Episodes in which `below` was placed and `above` never came over the goal: the waiting arm stayed."""
    median_delay: float | None
    """Median steps from `below` placed to `above` over the goal, over the `after` episodes."""


def handovers(episodes: Sequence[Episode], order: Sequence[str]) -> list[HandOver]:
    """The hand-overs between consecutive objects of `order` (a task's `TaskSpec.handover`); none when the
    episodes do not record `<object>_placed` (evaluated before the condition existed)."""
    if not any(f"{name}_placed" in e.first_steps or f"{name}_lifted" in e.first_steps
               for e in episodes for name in order):
        return []
    rows = []
    for below, above in zip(order, order[1:], strict=False):
        placed_at = [e.first_steps.get(f"{below}_placed") for e in episodes]
        over_at = [e.first_steps.get(f"{above}_over_goal") for e in episodes]
        early = sum(o is not None and (p is None or o < p) for p, o in zip(placed_at, over_at, strict=True))
        delays = [o - p for p, o in zip(placed_at, over_at, strict=True) if p is not None and o is not None and o >= p]
        never = sum(p is not None and o is None for p, o in zip(placed_at, over_at, strict=True))
        rows.append(HandOver(below, above, len(episodes), sum(p is not None for p in placed_at), early, len(delays),
                             never, float(median(delays)) if delays else None))
    return rows


ALL_PLACED = "all placed, never all at once"
"""An episode whose objects were each placed at some step while the success check never held."""


def stopping_points(episodes: Sequence[Episode], order: Sequence[str]) -> list[tuple[str, int]]:
    """Where each episode of a turn-taking task (objects placed in `order`) stopped, in the task's order:
    the first object not grasped, not lifted, not over the goal, not placed; each next object never over
    the goal, over it before the one below was placed (too early), not placed; every object placed but the
    success check never held (`ALL_PLACED`); else success. Every
    category with its episode count (zeros included); none for files without the placed condition."""
    if not any(f"{name}_placed" in e.first_steps or f"{name}_lifted" in e.first_steps
               for e in episodes for name in order):
        return []
    first = order[0]
    labels = [f"{first} not {phase}" for phase in ("grasped", "lifted", "over the goal", "placed")]
    for above in order[1:]:
        labels += [f"{above} never over the goal", f"{above} over the goal too early", f"{above} not placed"]
    counts = dict.fromkeys([*labels, ALL_PLACED, "success"], 0)
    for episode in episodes:
        counts[_stopped_at(episode, order)] += 1
    return list(counts.items())


def _stopped_at(episode: Episode, order: Sequence[str]) -> str:
    steps, first = episode.first_steps, order[0]
    if episode.success_once:
        return "success"
    for phase, key in (("grasped", "grasped"), ("lifted", "lifted"), ("over the goal", "over_goal"), ("placed", "placed")):
        if f"{first}_{key}" not in steps:
            return f"{first} not {phase}"
    for below, above in zip(order, order[1:], strict=False):
        over = steps.get(f"{above}_over_goal")
        if over is None:
            return f"{above} never over the goal"
        if over < steps[f"{below}_placed"]:
            return f"{above} over the goal too early"
        if f"{above}_placed" not in steps:
            return f"{above} not placed"
    return ALL_PLACED


def parameter_efficiency(success_percents: Sequence[float], parameters: float) -> float:
    """Table III: mean success % over a group's tasks per million parameters."""
    if not success_percents:
        raise ValueError("parameter_efficiency of no tasks")
    if parameters <= 0:
        raise ValueError(f"parameters must be > 0, got {parameters}")
    return fmean(success_percents) / (parameters / 1e6)
