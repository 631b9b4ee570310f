"""`clsdp report compare`: results files of one task side by side, analyses included.

Where `clsdp report` builds the benchmark's tables and refuses anything that is not a deployed
method on the evaluation seeds, this report takes any results files of one task that share their
episodes' seeds, e.g. a benchmark cell beside the same checkpoint deployed with `--latent-from
zero`, and writes `<out>.md` and `<out>.json` (atomically, a deterministic function of the input
files): each file's success (our strict check and RoboFactory's original) with its Wilson 95%
interval, how often each task condition held (over all episodes and over the failed ones, with how
many held from the first step, i.e. at reset), and for every pair of files the episodes (same seed)
that one solved and the other did not, with the exact McNemar test on them. With `--common-seeds`
the files are compared on the seeds they all have (e.g. a 50-episode variant beside a 100-episode
cell), and the report says how many episodes of each file that keeps.

    clsdp report compare --results docs/results/benchmark_cpu_unshifted_z/CameraAlignment_clsdp.json \\
        docs/results/benchmark_cpu_analysis/CameraAlignment_clsdp_latent_zero.json \\
        --out docs/results/benchmark_cpu_analysis/CameraAlignment_latent_comparison
"""

from __future__ import annotations

import dataclasses
import itertools
import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from clsdp.atomic import atomic_write_outputs
from clsdp.envs.registry import task_spec
from clsdp.evaluation.metrics import (
    ConditionProgress,
    HandOver,
    condition_progress,
    handovers,
    paired_outcome,
    stopping_points,
)
from clsdp.evaluation.pooled import PooledArm, PooledPair, pool, pooled_lines
from clsdp.evaluation.report import Cell, ReportError, success_cell
from clsdp.evaluation.report.markdown import HANDOVER_COLUMNS, HANDOVER_EXPLAINED, handover_cells
from clsdp.evaluation.results import EvalResults, load_results_files

SCHEMA = "clsdp.comparison/1"
DEPLOYMENT_DEFAULTS: dict[str, object] = {"latent_from": "sample", "seed_split": "eval", "sampler": None,
                                          "num_inference_steps": None, "n_action_steps": None, "perturb": None}
"""Evaluation settings a row's name shows when a file's config sets them otherwise."""
MISSING = "–"


@dataclass(frozen=True)
class Row:
    """One results file."""

    name: str
    """The method label, plus every deployment setting that differs from DEPLOYMENT_DEFAULTS."""
    checkpoint: str
    success: Cell
    original: Cell | None
    """RoboFactory's original check (None where the file does not record it)."""
    conditions: tuple[ConditionProgress, ...]
    failed_conditions: tuple[ConditionProgress, ...]
    """The same over the episodes the strict check failed."""
    failures: int
    episodes_in_file: int
    """The file's episodes; more than `success.episodes` when only the common seeds are compared."""
    handovers: tuple[HandOver, ...] = ()
    """A turn-taking task's hand-overs (`metrics.handovers`); empty for other tasks and older files."""
    stops: tuple[tuple[str, int], ...] = ()
    """A turn-taking task's episodes by where they stopped (`metrics.stopping_points`); empty otherwise."""


@dataclass(frozen=True)
class Pair:
    """Two rows on the same seeds: the episodes only one of them solved (strict check)."""

    first: int
    second: int
    """Row numbers (1-based, in the order the files were given)."""
    only_first: int
    only_second: int
    both: int
    p_value: float
    """Exact two-sided McNemar test: a binomial test of `only_first` among the discordant seeds."""


@dataclass(frozen=True)
class Comparison:
    """The rows of one task's files, in the order given, and every pair of them."""

    task: str
    rows: tuple[Row, ...]
    pairs: tuple[Pair, ...]
    pooled_arms: tuple[PooledArm, ...] = ()
    """With `arms`: the files as trainings of that many arms, pooled (`clsdp.evaluation.pooled`)."""
    pooled_pairs: tuple[PooledPair, ...] = ()


def row_name(results: EvalResults) -> str:
    """E.g. "CLS-DP (ours), latent_from=zero"; the plain method label for a deployed benchmark cell."""
    settings = {**results.config, "seed_split": results.seed_split}
    changed = [f"{key}={settings[key]}" for key, default in DEPLOYMENT_DEFAULTS.items()
               if settings.get(key, default) != default]
    return ", ".join([results.method_label, *changed])


def _row(path: Path, name: str, results: EvalResults, episodes_in_file: int) -> Row:
    has_original = all(e.success_original_once is not None for e in results.episodes)
    original = success_cell(str(path), results, "success_original_once") if has_original else None
    failed = [e for e in results.episodes if not e.success_once]
    return Row(name, results.checkpoint, success_cell(str(path), results), original,
               tuple(condition_progress(results.episodes)), tuple(condition_progress(failed)), len(failed),
               episodes_in_file, tuple(handovers(results.episodes, order := task_spec(results.task).handover)),
               tuple(stopping_points(results.episodes, order)))


def _distinct_names(loaded: Sequence[tuple[Path, EvalResults]]) -> list[str]:
    """Each file's `row_name`; names that repeat get their file's folder in brackets (its file name
    where the folders are alike too), e.g. "CLS-DP (ours) [benchmark_cpu_unshifted_z]"."""
    names = [row_name(results) for _, results in loaded]
    distinct = []
    for name, (path, _) in zip(names, loaded, strict=True):
        alike = [p for n, (p, _) in zip(names, loaded, strict=True) if n == name]
        folders = {p.parent.name for p in alike}
        tag = path.parent.name if len(folders) == len(alike) else path.stem
        distinct.append(f"{name} [{tag}]" if len(alike) > 1 else name)
    return distinct


def _pair(first: int, a: EvalResults, second: int, b: EvalResults) -> Pair:
    outcome = paired_outcome(a.episodes, b.episodes)
    return Pair(first, second, outcome.only_first, outcome.only_second, outcome.both, outcome.p_value)


def build_comparison(loaded: Sequence[tuple[Path, EvalResults]], common_seeds: bool = False,
                     arms: int | None = None) -> Comparison:
    """Rows in file order; raises ReportError unless every file has the first one's task and seeds
    (`common_seeds`: unless they share some seeds, which are then the only ones compared). `arms`: also pool
    the files as trainings of that many arms each (`clsdp.evaluation.pooled`)."""
    if len(loaded) < 2:
        raise ReportError(f"a comparison needs two or more results files, found {len(loaded)}")
    first_path, first = loaded[0]
    seeds = {e.seed for e in first.episodes}
    for k, (path, results) in enumerate(loaded[1:], 1):
        if path.resolve() in {p.resolve() for p, _ in loaded[:k]}:
            raise ReportError(f"{path}: given twice")
        if results.task != first.task:
            raise ReportError(f"{path}: task {results.task!r}, but {first_path} is {first.task!r}")
        theirs = {e.seed for e in results.episodes}
        if common_seeds and not seeds & theirs:
            raise ReportError(f"{path}: no seed in common with the files before it")
        if not common_seeds and theirs != seeds:
            raise ReportError(f"{path}: evaluated on other seeds than {first_path}; compare them with "
                              "--common-seeds, on the seeds they share")
        seeds &= theirs
    kept = [dataclasses.replace(r, episodes=tuple(e for e in r.episodes if e.seed in seeds)) for _, r in loaded]
    rows = tuple(_row(p, name, k, len(r.episodes))
                 for (p, r), k, name in zip(loaded, kept, _distinct_names(loaded), strict=True))
    numbered = list(enumerate(kept, 1))
    pairs = tuple(_pair(i, a, j, b) for (i, a), (j, b) in itertools.combinations(numbered, 2))
    if arms is None:
        return Comparison(first.task, rows, pairs)
    pooled_arms, pooled_pairs = pool([row.name for row in rows], [row.success.successes for row in rows],
                                     rows[0].success.episodes,
                                     {(p.first, p.second): (p.only_first, p.only_second) for p in pairs}, arms)
    return Comparison(first.task, rows, pairs, pooled_arms, pooled_pairs)


def _cell(c: Cell | None) -> str:
    return MISSING if c is None else f"{c.successes}/{c.episodes} [{c.low:.1f}, {c.high:.1f}]"


def _seeds_line(comparison: Comparison) -> str:
    compared = comparison.rows[0].success.episodes
    trimmed = [f"#{k} has {row.episodes_in_file}" for k, row in enumerate(comparison.rows, 1)
               if row.episodes_in_file != compared]
    if not trimmed:
        return f"Every file is evaluated on the same {compared} seeds."
    return f"Compared on the {compared} seeds every file has ({', '.join(trimmed)} episodes)."


def _condition_cell(c: ConditionProgress | None) -> str:
    if c is None:
        return "-"
    at_reset = f"; {c.from_first_step} from step 1" if c.from_first_step else ""
    return f"{c.reached}/{c.episodes} ({c.median_first_step:.0f}{at_reset})"


def _conditions_table(comparison: Comparison, conditions: Callable[[Row], tuple[ConditionProgress, ...]],
                      with_failures: bool) -> list[str]:
    """One row per condition, one column per file; `with_failures`: a first row with each file's episode count
    (the failed ones, where no condition may have held)."""
    names = sorted({c.name for row in comparison.rows for c in conditions(row)})
    lines = ["| condition | " + " | ".join(f"#{k}" for k in range(1, len(comparison.rows) + 1)) + " |",
             "|---|" + "---|" * len(comparison.rows)]
    if with_failures:
        lines.append("| failed episodes | " + " | ".join(str(row.failures) for row in comparison.rows) + " |")
    for name in names:
        cells = [_condition_cell(next((c for c in conditions(row) if c.name == name), None)) for row in comparison.rows]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def render_markdown(comparison: Comparison, command: str) -> str:
    lines = [f"# {comparison.task}: results side by side", "", f"`{command}`", "",
             _seeds_line(comparison) + " Success: episodes (95% Wilson interval, in %) under "
             "our strict check and RoboFactory's original one.", "",
             "| # | run | checkpoint | success | RoboFactory's check | source |", "|---|---|---|---|---|---|"]
    for k, row in enumerate(comparison.rows, 1):
        lines.append(f"| {k} | {row.name} | `{row.checkpoint}` | {_cell(row.success)} | {_cell(row.original)} | "
                     f"`{row.success.source}` |")
    lines += ["", "## Conditions", "",
              "Episodes in which each of the task's conditions held at some step (median first step; how many "
              "held from the first step, i.e. at reset, where any did). A condition absent from a file is \"-\": "
              "it never held there, or the evaluation that wrote the file did not record it yet (its commit "
              "tells).", "", *_conditions_table(comparison, lambda row: row.conditions, with_failures=False)]
    lines += ["", "## Conditions in the failed episodes", "",
              "The same over each file's episodes that the strict check failed: how far the failures got.", "",
              *_conditions_table(comparison, lambda row: row.failed_conditions, with_failures=True)]
    if any(row.handovers for row in comparison.rows):
        lines += ["", "## Hand-overs", "", f"Per file and {HANDOVER_EXPLAINED} Files without the placed condition "
                  "are left out.", "", f"| # | {HANDOVER_COLUMNS} |", "|---|---|---|---|---|---|"]
        lines += [f"| {k} | {handover_cells(h, MISSING)} |" for k, row in enumerate(comparison.rows, 1)
                  for h in row.handovers]
    if any(row.stops for row in comparison.rows):
        lines += ["", "## Where the episodes stopped", "",
                  "Per file, each episode once, at the first phase of the task's order it did not reach: the first "
                  "cube grasped, lifted, over the goal, placed; each next cube over the goal after the one below "
                  "was placed (too early: before it), placed; then success. Files without the placed condition "
                  f"are {MISSING}.", "",
                  "| where | " + " | ".join(f"#{k}" for k in range(1, len(comparison.rows) + 1)) + " |",
                  "|---|" + "---|" * len(comparison.rows)]
        labels = next(row.stops for row in comparison.rows if row.stops)
        for i, (label, _) in enumerate(labels):
            cells = [str(row.stops[i][1]) if row.stops else MISSING for row in comparison.rows]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "## Pairs", "", "Per pair of runs, the seeds that one solved and the other did not (strict check), "
              "and the exact McNemar test's two-sided p-value on them.", "",
              "| first | second | only first | only second | both | p |", "|---|---|---|---|---|---|"]
    for p in comparison.pairs:
        lines.append(f"| #{p.first} | #{p.second} | {p.only_first} | {p.only_second} | {p.both} | {p.p_value:.2g} |")
    if comparison.pooled_arms:
        lines += ["", *pooled_lines(comparison.pooled_arms, comparison.pooled_pairs)]
    return "\n".join(lines) + "\n"


def comparison_dict(comparison: Comparison, command: str) -> dict:
    data = {"schema": SCHEMA, "command": command, "task": comparison.task,
            "rows": [_row_dict(row) for row in comparison.rows], "pairs": [asdict(p) for p in comparison.pairs]}
    if comparison.pooled_arms:
        data["pooled"] = {"arms": [asdict(a) for a in comparison.pooled_arms],
                          "pairs": [asdict(p) for p in comparison.pooled_pairs]}
    return data


def _row_dict(row: Row) -> dict:
    """A row's JSON; `handovers` and `stops` only where the task has them (files of other tasks read as before)."""
    data = asdict(row)
    if not row.handovers:
        del data["handovers"]
    if not row.stops:
        del data["stops"]
    else:
        data["stops"] = dict(row.stops)
    return data


def make_comparison(paths: Sequence[Path], out: Path, command: str, common_seeds: bool = False,
                    arms: int | None = None) -> Comparison:
    """Load the files in the order given, compare, write `<out>.md` and `<out>.json`; nothing on bad input."""
    loaded = [item for path in paths for item in load_results_files([path])]
    comparison = build_comparison(loaded, common_seeds, arms)
    atomic_write_outputs(out, {".md": render_markdown(comparison, command),
                               ".json": json.dumps(comparison_dict(comparison, command), indent=2) + "\n"})
    return comparison


@dataclass
class ComparisonArgs:
    """Results files of one task side by side (analyses included): success, conditions, paired seeds."""

    results: tuple[Path, ...]
    """Two or more results files (or folders searched recursively), rows in this order."""
    out: Path
    """Writes <out>.md and <out>.json."""
    common_seeds: bool = False
    """Compare on the seeds every file has (default: the files must have the same seeds)."""
    arms: int | None = None
    """The files are trainings of this many arms each, given training by training: add the arms pooled over
    the trainings (summed discordant seeds, McNemar on the sums, wins per training)."""
