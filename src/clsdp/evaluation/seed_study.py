"""`clsdp report seeds`: how much a cell's success moves between trainings with other seeds.

One results file is one training of one method on one task, evaluated on the evaluation seeds.
This report takes several trainings per (task, method), e.g. the benchmark's cells and those of
`clsdp benchmark --training-seed N`, and writes `<out>.md` and `<out>.json` (atomically, a
deterministic function of the input files): every run's success with its Wilson 95% interval,
the mean, standard deviation and range over the runs, and, for every pair of methods on a task,
the difference of the means and the share of run pairs in which the first method's run beats the
second's (ties count half). A run is named by its training seed (the benchmark records it in the
results file) or else by its checkpoint. All runs of a task must share the evaluation seeds.

    clsdp report seeds --results docs/results/benchmark_cpu/LiftBarrier_clsdp.json \\
        docs/results/benchmark_cpu_seed1 --out docs/results/training_seeds/LiftBarrier
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from statistics import fmean, stdev

from clsdp.atomic import atomic_write_outputs
from clsdp.envs.registry import TASK_SPECS
from clsdp.evaluation.metrics import success_rate
from clsdp.evaluation.report import Cell, ReportError, method_order, success_cell
from clsdp.evaluation.results import EvalResults, load_results_files

SCHEMA = "clsdp.seed_study/1"


@dataclass(frozen=True)
class Run:
    """One training, evaluated."""

    name: str
    """"seed <N>" (the benchmark's training seed) or the checkpoint path."""
    cell: Cell
    """Its success (our strict check) with the Wilson 95% interval and its source file."""
    original_percent: float | None
    """RoboFactory's original success check (None where the file does not record it)."""


@dataclass(frozen=True)
class Group:
    """Every training of one method on one task."""

    task: str
    method: str
    label: str
    runs: tuple[Run, ...]

    @property
    def rates(self) -> list[float]:
        return [r.cell.percent for r in self.runs]

    @property
    def mean(self) -> float:
        return fmean(self.rates)

    @property
    def original_mean(self) -> float | None:
        """Mean of RoboFactory's original check (None unless every run records it)."""
        values = [r.original_percent for r in self.runs]
        return None if None in values else fmean(values)

    @property
    def sd(self) -> float | None:
        """Sample standard deviation over the runs (None for one run)."""
        return stdev(self.rates) if len(self.runs) > 1 else None


@dataclass(frozen=True)
class Pair:
    """Two methods on one task, over their runs."""

    task: str
    first: str
    second: str
    mean_difference: float
    """first's mean minus second's, in points."""
    first_wins: float
    """Share of (first run, second run) pairs in which the first has the higher success (ties: half)."""
    run_pairs: int


def training_seed(results: EvalResults) -> int | None:
    """The benchmark's training seed, where the results file records it."""
    benchmark = results.config.get("benchmark")
    seed = benchmark.get("seed") if isinstance(benchmark, dict) else None
    return seed if isinstance(seed, int) and not isinstance(seed, bool) else None


def run_name(results: EvalResults) -> str:
    """"seed <N>" where the file records the benchmark's training seed, else the checkpoint path."""
    seed = training_seed(results)
    return results.checkpoint if seed is None else f"seed {seed}"


def _run_order(item: tuple[Path, EvalResults]) -> tuple[bool, int, str]:
    """Seeded runs by seed (2 before 10), then the others by checkpoint."""
    seed = training_seed(item[1])
    return seed is None, seed or 0, run_name(item[1])


def _run(source: str, results: EvalResults) -> Run:
    has_original = all(e.success_original_once is not None for e in results.episodes)
    original = 100 * success_rate(results.episodes, "success_original_once") if has_original else None
    return Run(run_name(results), success_cell(source, results), original)


def build_groups(loaded: Sequence[tuple[Path, EvalResults]]) -> tuple[Group, ...]:
    """Group the runs by (task, method); raises ReportError on a repeated run or differing evaluation seeds."""
    if not loaded:
        raise ReportError("no results files (schema clsdp.eval/2) found")
    by_cell: dict[tuple[str, str], list[tuple[Path, EvalResults]]] = {}
    seeds_of_task: dict[str, tuple[Path, tuple[int, ...]]] = {}
    for path, results in sorted(loaded, key=lambda item: item[0].as_posix()):
        if results.seed_split == "demo":
            raise ReportError(f"{path}: evaluated on the demo (training) seeds; use held-out seeds")
        seeds = tuple(sorted(e.seed for e in results.episodes))
        first_path, first_seeds = seeds_of_task.setdefault(results.task, (path, seeds))
        if seeds != first_seeds:
            raise ReportError(f"{path}: evaluated on other seeds than {first_path}; runs of a task must share them")
        runs = by_cell.setdefault((results.task, results.method), [])
        for other_path, other in runs:
            if run_name(other) == run_name(results):
                raise ReportError(f"{path}: the same run ({run_name(results)}) as {other_path}")
        runs.append((path, results))
    groups = []
    for task in TASK_SPECS:
        for method in method_order(m for t, m in by_cell if t == task):
            runs = sorted(by_cell[(task, method)], key=_run_order)
            groups.append(Group(task, method, runs[0][1].method_label, tuple(_run(str(p), r) for p, r in runs)))
    return tuple(groups)


def pairs(groups: Sequence[Group]) -> tuple[Pair, ...]:
    """Every ordered pair of methods on a task, in the groups' order (first before second)."""
    found = []
    for a, b in itertools.combinations(groups, 2):
        if a.task != b.task:
            continue
        wins = sum(1.0 if x > y else 0.5 if x == y else 0.0 for x in a.rates for y in b.rates)
        total = len(a.runs) * len(b.runs)
        found.append(Pair(a.task, a.method, b.method, a.mean - b.mean, wins / total, total))
    return tuple(found)


def _f(x: float | None, digits: int = 1) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def render_markdown(groups: Sequence[Group], command: str) -> str:
    labels = {(g.task, g.method): g.label for g in groups}
    lines = ["# Training seeds: success over several trainings per cell", "", f"`{command}`", "",
             "Each run is one training of the method, evaluated on the same evaluation seeds; success is our "
             "strict check (RoboFactory's original beside it). Wilson 95% intervals are per run; the spread "
             "over runs is the training variation that one run per cell cannot show.", "",
             "## Runs", "", "| task | method | run | success (%) | 95% interval | RoboFactory (%) | source |",
             "|---|---|---|---|---|---|---|"]
    for g in groups:
        for r in g.runs:
            c = r.cell
            lines.append(f"| {g.task} | {g.label} | {r.name} | {c.successes}/{c.episodes} = {c.percent:.0f} | "
                         f"[{c.low:.1f}, {c.high:.1f}] | {_f(r.original_percent, 0)} | {c.source} |")
    lines += ["", "## Over the runs", "",
              "| task | method | runs | mean (%) | sd (points) | range (%) | RoboFactory mean (%) |",
              "|---|---|---|---|---|---|---|"]
    for g in groups:
        lines.append(f"| {g.task} | {g.label} | {len(g.runs)} | {g.mean:.1f} | {_f(g.sd)} | "
                     f"{min(g.rates):.0f}-{max(g.rates):.0f} | {_f(g.original_mean)} |")
    found = pairs(groups)
    if found:
        lines += ["", "## Pairs of methods", "",
                  "| task | first | second | mean difference (points) | first's run beats second's | run pairs |",
                  "|---|---|---|---|---|---|"]
        for p in found:
            lines.append(f"| {p.task} | {labels[(p.task, p.first)]} | {labels[(p.task, p.second)]} | "
                         f"{p.mean_difference:+.1f} | {100 * p.first_wins:.0f}% | {p.run_pairs} |")
    return "\n".join(lines) + "\n"


def study_dict(groups: Sequence[Group], command: str) -> dict:
    return {"schema": SCHEMA, "command": command,
            "groups": [{**{k: v for k, v in asdict(g).items() if k != "runs"}, "mean": g.mean, "sd": g.sd,
                        "original_mean": g.original_mean,
                        "runs": [{"name": r.name, **asdict(r.cell), "original_percent": r.original_percent}
                                 for r in g.runs]} for g in groups],
            "pairs": [asdict(p) for p in pairs(groups)]}


def make_seed_study(paths: Sequence[Path], out: Path, command: str) -> tuple[Group, ...]:
    """Load, group and write `<out>.md` and `<out>.json`; writes nothing on bad input."""
    groups = build_groups(load_results_files(paths))
    atomic_write_outputs(out, {".md": render_markdown(groups, command),
                               ".json": json.dumps(study_dict(groups, command), indent=2) + "\n"})
    return groups


@dataclass
class SeedStudyArgs:
    """Success over several trainings per (task, method): every run, mean, sd, range, pairs of methods."""

    results: tuple[Path, ...]
    """Results files, or folders searched recursively for them (one file per training)."""
    out: Path = Path("docs/results/seed_study")
    """Writes <out>.md and <out>.json."""
