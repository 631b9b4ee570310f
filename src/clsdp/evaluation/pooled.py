"""`clsdp report compare --arms G`: several trainings of G arms (recipes, levers, deployments), pooled.

The files are given training by training, G arms each (arm 1 of training 1, arm 2 of training 1, ...,
arm 1 of training 2, ...), all on the same seeds. Per arm: its successes summed over the trainings and each
training's count. Per pair of arms: the seeds only one of the two solved, summed over the trainings (the
same training seed on both sides, so each training is paired with itself seed by seed), the exact McNemar
test on the sums, and in how many trainings each arm solved more. The pooled test treats the trainings'
episodes as independent pairs; a lever is claimed only where it also wins in every training.
Reads and writes nothing (`comparison.py` renders it).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

from scipy.stats import binomtest

from clsdp.evaluation.report import ReportError


@dataclass(frozen=True)
class PooledArm:
    """One arm over the trainings."""

    arm: int
    """1-based, in the order of the first training's files."""
    name: str
    successes: tuple[int, ...]
    """Per training, in the order given."""
    episodes: int
    """Per training."""


@dataclass(frozen=True)
class PooledPair:
    first: int
    second: int
    only_first: int
    only_second: int
    p_value: float
    """Exact two-sided McNemar test on the summed discordant seeds."""
    first_wins: int
    """Trainings in which the first arm solved more seeds (`second_wins` the other way, the rest ties)."""
    second_wins: int


def pool(names: Sequence[str], successes: Sequence[int], episodes: int, discordant: dict[tuple[int, int], tuple[int, int]],
         arms: int) -> tuple[tuple[PooledArm, ...], tuple[PooledPair, ...]]:
    """`names`, `successes`: per file (training-major); `discordant[(i, j)]`: (only i, only j) seeds of files
    i < j (1-based). Raises ReportError unless the files split into whole trainings of `arms` files."""
    if arms < 2 or len(names) % arms or len(names) == arms:
        raise ReportError(f"--arms {arms}: {len(names)} files are not two or more trainings of {arms} arms each")
    trainings = len(names) // arms
    file_of = [[t * arms + a + 1 for t in range(trainings)] for a in range(arms)]
    pooled_arms = tuple(PooledArm(a + 1, names[a], tuple(successes[f - 1] for f in file_of[a]), episodes)
                        for a in range(arms))
    pairs = []
    for a, b in itertools.combinations(range(arms), 2):
        counts = [discordant[(i, j)] for i, j in zip(file_of[a], file_of[b], strict=True)]
        only_first, only_second = sum(c[0] for c in counts), sum(c[1] for c in counts)
        p = binomtest(only_first, only_first + only_second).pvalue if only_first + only_second else 1.0
        wins = [successes[i - 1] - successes[j - 1] for i, j in zip(file_of[a], file_of[b], strict=True)]
        pairs.append(PooledPair(a + 1, b + 1, only_first, only_second, float(p),
                                sum(w > 0 for w in wins), sum(w < 0 for w in wins)))
    return pooled_arms, tuple(pairs)


def pooled_lines(arms: Sequence[PooledArm], pairs: Sequence[PooledPair]) -> list[str]:
    """The markdown section."""
    trainings = len(arms[0].successes)
    lines = ["## Arms pooled over trainings", "",
             f"The files are {trainings} trainings of {len(arms)} arms each (training by training); an arm is named "
             "after its first training's file. Success summed over the trainings, and each training's.", "",
             "| arm | run (first training) | success, pooled | per training |", "|---|---|---|---|"]
    for arm in arms:
        total = trainings * arm.episodes
        lines.append(f"| {arm.arm} | {arm.name} | {sum(arm.successes)}/{total} ({100 * sum(arm.successes) / total:.1f} %) | "
                     + ", ".join(f"{s}/{arm.episodes}" for s in arm.successes) + " |")
    lines += ["", "Per pair of arms, the seeds only one solved summed over the trainings (each training paired with "
              "itself), the exact McNemar test on the sums (it counts the trainings' episodes as independent "
              "pairs), and in how many trainings each arm solved more.", "",
              "| first | second | only first | only second | p | trainings first > second | second > first |",
              "|---|---|---|---|---|---|---|"]
    lines += [f"| {p.first} | {p.second} | {p.only_first} | {p.only_second} | {p.p_value:.2g} | {p.first_wins} | "
              f"{p.second_wins} |" for p in pairs]
    return lines
