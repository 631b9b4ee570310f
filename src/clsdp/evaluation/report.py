"""`clsdp report`: the paper's Table II (success per task) and Table III (parameter efficiency).

Reads results files (schema `clsdp.eval/2` or /1, see `clsdp.evaluation.results`), one per (task,
method), and writes `<out>.md`, `<out>.json` (the same numbers) and `<out>.png` (success per task
and method with Wilson 95% error bars), each atomically. Where the files record them (version 2),
the report adds Table II under RoboFactory's original success checks (what the paper's numbers
use) and a progress table: per task and method, how often and how early each of the task's
conditions held, so a 0% still says how far the policies got. Where CLS-DP has results, a paired
section sets it against every other method on each task's shared seeds (exact McNemar test,
Holm-adjusted over the pairs). Results on demo (training) seeds are a diagnostic and are refused.
The markdown and JSON are a deterministic function of the input files, so re-running reproduces a
committed table byte for byte.

    clsdp report --results runs/eval --out docs/results/report
    clsdp report --results runs/eval/a.json runs/eval/b.json --key success_at_end
"""

from __future__ import annotations

import dataclasses
import io
import json
import shlex
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from statistics import fmean

from clsdp.atomic import atomic_write_outputs
from clsdp.envs.registry import TASK_SPECS
from clsdp.evaluation.metrics import (
    ConditionProgress,
    PairedOutcome,
    SuccessKey,
    condition_progress,
    holm_adjusted,
    paired_outcome,
    parameter_efficiency,
    success_rate,
    wilson_interval,
)
from clsdp.evaluation.results import EvalResults, load_results_files
from clsdp.methods import METHODS
from clsdp.provenance import PROGRAM

REPORT_SCHEMA = "clsdp.report/1"
AGENT_GROUPS: dict[int, tuple[str, ...]] = {
    n: tuple(s.name for s in TASK_SPECS.values() if s.num_agents == n)
    for n in dict.fromkeys(s.num_agents for s in TASK_SPECS.values())
}
"""Agent count -> its tasks, in TASK_SPECS order: the column groups of both tables."""
REFERENCE_METHOD = next(name for name, spec in METHODS.items() if spec.reference)
"""The method the paired section sets against every other one: the paper's (`MethodSpec.reference`)."""
SIGNIFICANCE = 0.05
"""The paired section calls a team ahead or behind where its Holm-adjusted p (family-wise error over all
the report's pairs) is below this; the per-pair, uncorrected verdicts are counted beside."""
MISSING = "–"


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


@dataclass(frozen=True)
class MethodRow:
    """Table II: one method over the tasks."""

    method: str
    label: str
    cells: dict[str, Cell]
    """Task name -> cell, for the tasks with results."""

    @property
    def total(self) -> float:
        """Mean success % over the tasks present."""
        return fmean(c.percent for c in self.cells.values())


@dataclass(frozen=True)
class GroupEfficiency:
    """Table III: one method on the tasks of one agent count."""

    tasks: tuple[str, ...]
    """The group's tasks with results."""
    tasks_in_group: int
    success: float
    """Mean success % over `tasks`."""
    parameters: float
    """Mean over `tasks` of the counted parameters (they differ only if the tasks' models do)."""
    efficiency: float
    """success / (parameters in millions)."""


@dataclass(frozen=True)
class EfficiencyRow:
    """Table III: one method, counting deployment (+ training-only, the "+K" row) parameters."""

    method: str
    label: str
    with_training_only: bool
    groups: dict[int, GroupEfficiency]
    """Agent count -> numbers, for the groups with results."""


@dataclass(frozen=True)
class PairedCell:
    """The reference method against one other method on one task, seed by seed."""

    task: str
    label: str
    """The other method's label."""
    reference: Cell
    other: Cell
    outcome: PairedOutcome
    """`only_first`: seeds only the reference method's team solved."""
    p_holm: float
    """`outcome.p_value` adjusted by Holm's method over all the report's pairs."""

    @property
    def verdict(self) -> str:
        """"ahead" / "behind" (the reference method) where p_holm < SIGNIFICANCE, else "no significant
        difference"."""
        return self._verdict(self.p_holm)

    @property
    def verdict_uncorrected(self) -> str:
        """As `verdict`, on the pair's own p."""
        return self._verdict(self.outcome.p_value)

    def _verdict(self, p: float) -> str:
        if p >= SIGNIFICANCE:
            return "no significant difference"
        return "ahead" if self.outcome.only_first > self.outcome.only_second else "behind"


@dataclass(frozen=True)
class Report:
    """Both tables and the results they come from."""

    key: SuccessKey
    results: tuple[tuple[str, EvalResults], ...]
    """(file, results), sorted by file."""
    table_ii: tuple[MethodRow, ...]
    table_iii: tuple[EfficiencyRow, ...]
    table_ii_original: tuple[MethodRow, ...] = ()
    """Table II under RoboFactory's original checks; empty when a file does not record them."""
    progress: tuple[tuple[str, str, tuple[ConditionProgress, ...]], ...] = ()
    """(task, method label, conditions) for the files that record first steps."""
    attention: tuple[AttentionRow, ...] = ()
    """The contextualizer prior's text-vs-image attention (`clsdp analyze attention` files), when given."""
    paired: tuple[PairedCell, ...] = ()
    """REFERENCE_METHOD against each other method, per task where both have results on the same seeds."""


@dataclass(frozen=True)
class AttentionRow:
    """One `clsdp analyze attention` result: mean masses over agents, frames and phrasings."""

    file: str
    task: str
    method_label: str
    text_mass: float
    image_mass: float
    delta: float
    seeds: int
    instructions: int


ATTENTION_SCHEMA = "clsdp.attention/1"


def load_attention(paths: Sequence[Path]) -> tuple[AttentionRow, ...]:
    """Read `clsdp analyze attention` JSON files (sorted by path); ReportError names a bad one."""
    rows = []
    for path in sorted(Path(p) for p in paths):
        try:
            data = json.loads(path.read_text())
            if data.get("schema") != ATTENTION_SCHEMA:
                raise ValueError(f"schema {data.get('schema')!r} is not {ATTENTION_SCHEMA!r}")
            agents = data["agents"]
            rows.append(AttentionRow(str(path), data["task"], data["method_label"],
                                     fmean(a["text_mass"] for a in agents), fmean(a["image_mass"] for a in agents),
                                     float(data["delta"]), int(data["seeds"]), int(data["instructions"])))
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise ReportError(f"{path}: not an attention result ({error})") from None
    return tuple(rows)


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


def _efficiency(row: MethodRow, by_task: dict[str, EvalResults], with_training_only: bool) -> EfficiencyRow:
    groups = {}
    for num_agents, group_tasks in AGENT_GROUPS.items():
        tasks = tuple(t for t in group_tasks if t in row.cells)
        if not tasks:
            continue
        params = [by_task[t].parameters for t in tasks]
        counts = [p.deployment + (p.training_only if with_training_only else 0) for p in params]
        success = [row.cells[t].percent for t in tasks]
        groups[num_agents] = GroupEfficiency(tasks, len(group_tasks), fmean(success), fmean(counts),
                                             parameter_efficiency(success, fmean(counts)))
    return EfficiencyRow(row.method, row.label, with_training_only, groups)


def build_report(loaded: Sequence[tuple[Path, EvalResults]], key: SuccessKey = "success_once") -> Report:
    """Group results by (task, method) and compute both tables; raises ReportError."""
    if not loaded:
        raise ReportError("no results files (schema clsdp.eval/2) found")
    loaded = sorted(loaded, key=lambda item: item[0].as_posix())
    by_method: dict[str, dict[str, tuple[str, EvalResults]]] = {}
    split_file, split_of = loaded[0]
    for path, results in loaded:
        if results.method not in METHODS:
            raise ReportError(f"{path}: method {results.method!r} is not a registered method "
                              f"(one of {', '.join(METHODS)})")
        if METHODS[results.method].diagnostic:
            raise ReportError(f"{path}: method {results.method!r} reads privileged simulator state (a diagnostic); "
                              "it does not belong in the tables")
        if results.seed_split == "demo":
            raise ReportError(f"{path}: evaluated on the demo (training) seeds, a diagnostic that "
                              "does not belong in the tables; evaluate on the evaluation seeds")
        if results.seed_split != split_of.seed_split:
            raise ReportError(f"{path}: evaluated on the {results.seed_split} seeds, {split_file} on the "
                              f"{split_of.seed_split} seeds; a report's tables use one seed split")
        if results.config.get("latent_from", "sample") != "sample":
            raise ReportError(f"{path}: deployed with latent_from={results.config['latent_from']!r}, an analysis "
                              "that does not belong in the tables; the method deploys z as a sample of its prior")
        tasks = by_method.setdefault(results.method, {})
        if results.task in tasks:
            raise ReportError(f"{path}: a second result for ({results.task}, {results.method}); "
                              f"the first is {tasks[results.task][0]}")
        label_file, first = next(iter(tasks.values()), (str(path), results))
        if first.method_label != results.method_label:
            raise ReportError(f"{path}: method_label {results.method_label!r} of method {results.method!r} "
                              f"differs from {first.method_label!r} in {label_file}")
        tasks[results.task] = (str(path), results)
    table_ii, table_iii, original = [], [], []
    has_original = key != "success_original_once" and all(
        e.success_original_once is not None for _, r in loaded for e in r.episodes)
    for method in method_order(by_method):
        entries = by_method[method]
        by_task = {t: r for t, (_, r) in entries.items()}
        label = next(iter(by_task.values())).method_label
        row = _method_row(method, label, entries, key)
        table_ii.append(row)
        if has_original:
            original.append(_method_row(method, label, entries, "success_original_once"))
        table_iii.append(_efficiency(row, by_task, with_training_only=False))
        if any(r.parameters.training_only for r in by_task.values()):
            table_iii.append(_efficiency(row, by_task, with_training_only=True))
    progress = tuple((t, by_method[m][t][1].method_label, tuple(condition_progress(by_method[m][t][1].episodes)))
                     for t in TASK_SPECS for m in method_order(by_method)
                     if t in by_method[m] and any(e.first_steps for e in by_method[m][t][1].episodes))
    return Report(key, tuple((str(p), r) for p, r in loaded), tuple(table_ii), tuple(table_iii), tuple(original),
                  progress, paired=_paired(by_method, table_ii, key))


def _paired(by_method: dict[str, dict[str, tuple[str, EvalResults]]], table_ii: Sequence[MethodRow],
            key: SuccessKey) -> tuple[PairedCell, ...]:
    """REFERENCE_METHOD against every other method (Table II's cells, in its order), task by task, where
    both ran the same seeds."""
    rows = {row.method: row for row in table_ii}
    if REFERENCE_METHOD not in rows:
        return ()
    reference = rows[REFERENCE_METHOD]
    pairs = []
    for task, ref_cell in reference.cells.items():
        ref = by_method[REFERENCE_METHOD][task][1]
        seeds = sorted(e.seed for e in ref.episodes)
        for row in table_ii:
            if row is reference or task not in row.cells:
                continue
            other = by_method[row.method][task][1]
            if sorted(e.seed for e in other.episodes) == seeds:
                pairs.append((task, row.label, ref_cell, row.cells[task],
                              paired_outcome(ref.episodes, other.episodes, key)))
    adjusted = holm_adjusted([outcome.p_value for *_, outcome in pairs])
    return tuple(PairedCell(*pair, p_holm=p) for pair, p in zip(pairs, adjusted, strict=True))


def _method_row(method: str, label: str, entries: dict[str, tuple[str, EvalResults]], key: SuccessKey) -> MethodRow:
    return MethodRow(method, label, {t: success_cell(entries[t][0], entries[t][1], key) for t in TASK_SPECS if t in entries})


def _range(values: Iterable[int]) -> str:
    values = sorted(set(values))
    return f"{values[0]}" if len(values) == 1 else f"{values[0]}–{values[-1]}"


def _row_label(row: EfficiencyRow) -> str:
    return f"{row.label} +K" if row.with_training_only else row.label


def _header(report: Report, command: str) -> list[str]:
    results = [r for _, r in report.results]
    seed_sets = {tuple(sorted(e.seed for e in r.episodes)) for r in results}
    seeds = _range(e.seed for r in results for e in r.episodes)
    encoders = sorted({r.encoder for r in results})
    lines = [
        "# CLS-DP evaluation report",
        "",
        f"Produced by `{command}` from {len(results)} results files (listed under Sources).",
        "",
        f"- Success metric: `{report.key}` (RoboFactory reports `success_once`), "
        "as `success% [Wilson 95% interval]`.",
        f"- Episodes per cell: {_range(len(r.episodes) for r in results)}.",
        f"- Seeds: {seeds}" + ("" if len(seed_sets) == 1 else " (the seed sets differ between cells)") + "."
        + (" Validation seeds (recipe choices), not the evaluation seeds." if results[0].seed_split == "val" else ""),
        f"- Instruction split: {', '.join(sorted({r.instruction_split for r in results}))}.",
        f"- Preset: {', '.join(sorted({r.preset for r in results}))}.",
        f"- Encoders: {', '.join(f'`{e}`' for e in encoders)}.",
    ]
    # Methods without a contextualizer prior (w/o CLS, DP, LargeDP) have no prior encoder to compare.
    not_siglip = [e for e in encoders if "siglip" not in e.lower() and not e.startswith(("none", "no prior"))]
    if not_siglip:
        lines += ["", f"> **Not comparable to the paper:** these results use "
                      f"{', '.join(f'`{e}`' for e in not_siglip)}, not the paper's SigLIP encoders "
                      "(e.g. the cpu preset's offline encoders)."]
    return lines


def _table_ii(rows: Sequence[MethodRow], title: str = "## Table II: success rate per task (%)",
              note: str = "") -> list[str]:
    header = ["method"]
    for num_agents, tasks in AGENT_GROUPS.items():
        header += [f"{num_agents} agents: {tasks[0]}", *tasks[1:]]
    lines = [title, "", *([note, ""] if note else []),
             "| " + " | ".join([*header, "Total"]) + " |", "|" + "---|" * (len(header) + 1)]
    for row in rows:
        cells = [f"{c.percent:.1f} [{c.low:.1f}, {c.high:.1f}]" if (c := row.cells.get(t)) else MISSING
                 for t in TASK_SPECS]
        total = f"{row.total:.1f}"
        if len(row.cells) < len(TASK_SPECS):
            total += f" ({len(row.cells)}/{len(TASK_SPECS)} tasks)"
        lines.append("| " + " | ".join([row.label, *cells, total]) + " |")
    return lines


def _table_iii(report: Report) -> list[str]:
    header = ["method"]
    for num_agents in AGENT_GROUPS:
        header += [f"{num_agents} agents: success %", "params (M)", "% / M params"]
    lines = ["## Table III: parameter efficiency", "",
             "Mean success % over the group's tasks, deployment parameters of the team in millions (every "
             "parameter the team runs, frozen pretrained encoders included; the paper's figures leave them "
             "out, see docs/parameters.md), and their ratio. A \"+K\" row also counts the training-only "
             "parameters (CLS-DP's kinematics encoder and decoder).", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in report.table_iii:
        cells = [_row_label(row)]
        for num_agents in AGENT_GROUPS:
            g = row.groups.get(num_agents)
            if g is None:
                cells += [MISSING] * 3
                continue
            partial = "" if len(g.tasks) == g.tasks_in_group else f" ({len(g.tasks)}/{g.tasks_in_group} tasks)"
            cells += [f"{g.success:.1f}{partial}", f"{g.parameters / 1e6:.2f}", f"{g.efficiency:.3f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _progress(report: Report) -> list[str]:
    lines = ["## Progress: how far the policies got", "",
             "Per task and method, each condition the task reports (its success, RoboFactory's original "
             "check and the sub-conditions): episodes in which it held at some step, the median first step at "
             "which it held, and the episodes in which it held from the first step (met at reset, not by the "
             "policy).", "",
             "| task | method | condition | episodes | median first step | from step 1 |", "|---|---|---|---|---|---|"]
    for task, label, conditions in report.progress:
        for c in conditions:
            lines.append(f"| {task} | {label} | {c.name} | {c.reached}/{c.episodes} | {c.median_first_step:.0f} | "
                         f"{c.from_first_step} |")
    return lines


def _sources(report: Report) -> list[str]:
    lines = ["## Sources", "", "| file | task | method | episodes | split | preset | encoder | commit | checkpoint |",
             "|---|---|---|---|---|---|---|---|---|"]
    for path, r in report.results:
        lines.append(f"| `{path}` | {r.task} | {r.method} | {len(r.episodes)} | {r.instruction_split} | "
                     f"{r.preset} | `{r.encoder}` | `{r.commit}` | `{r.checkpoint}` |")
    return lines


def _paired_section(cells: Sequence[PairedCell]) -> list[str]:
    reference = METHODS[REFERENCE_METHOD].label
    pairs = f"{len(cells)} pair{'' if len(cells) == 1 else 's'}"
    lines = [f"## {reference} against each method, seed by seed", "",
             f"Per task, the evaluation seeds that only {reference}'s team solved and those only the other "
             "method's solved (the report's success metric), the exact McNemar test's two-sided p-value on "
             f"them, and that p adjusted by Holm's method over the {pairs}: ahead or behind where the "
             f"adjusted p < {SIGNIFICANCE} (a family-wise error of at most {SIGNIFICANCE} over all the pairs). "
             "One training per cell: a difference says which trained team did better on these seeds, not that "
             "one method is better than the other across trainings.", "",
             f"| task | method | {reference} % | method % | only {reference} | only method | p | p (Holm) | "
             f"{reference} is |",
             "|---|---|---|---|---|---|---|---|---|"]
    for c in cells:
        lines.append(f"| {c.task} | {c.label} | {c.reference.percent:.1f} | {c.other.percent:.1f} | "
                     f"{c.outcome.only_first} | {c.outcome.only_second} | {c.outcome.p_value:.2g} | "
                     f"{c.p_holm:.2g} | {c.verdict} |")
    lines += ["", f"Over {pairs}, with Holm's correction: {_verdict_counts([c.verdict for c in cells])}. "
                  f"Per pair at p < {SIGNIFICANCE}, uncorrected: "
                  f"{_verdict_counts([c.verdict_uncorrected for c in cells])}."]
    return lines


def _verdict_counts(verdicts: list[str]) -> str:
    return (f"ahead in {verdicts.count('ahead')}, behind in {verdicts.count('behind')}, no significant difference "
            f"in {verdicts.count('no significant difference')}")


def render_markdown(report: Report, command: str) -> str:
    """The report as markdown: header, Table II (ours, RoboFactory's), Table III, the paired section,
    progress, sources."""
    parts = [_header(report, command), _table_ii(report.table_ii)]
    if report.table_ii_original:
        parts.append(_table_ii(report.table_ii_original, "## Table II, RoboFactory's original success checks (%)",
                               "The paper's numbers use these checks; ours above are stricter (docs/tasks.md)."))
    parts.append(_table_iii(report))
    if report.paired:
        parts.append(_paired_section(report.paired))
    if report.progress:
        parts.append(_progress(report))
    if report.attention:
        parts.append(_attention(report.attention))
    parts.append(_sources(report))
    return "\n\n".join("\n".join(p) for p in parts) + "\n"


def _attention(rows: Sequence[AttentionRow]) -> list[str]:
    lines = ["## Text vs image attention of the contextualizer prior",
             "",
             "Mass of the prior's fused query on the instruction's tokens and on the image's tokens (they sum to 1), "
             "averaged over agents, fusion layers, evaluation-seed frames and held-out phrasings; Δ = text - image "
             "(`clsdp analyze attention`).",
             "",
             "| task | method | text | image | Δ | frames x phrasings | file |",
             "|---|---|---|---|---|---|---|"]
    lines += [f"| {r.task} | {r.method_label} | {r.text_mass:.3f} | {r.image_mass:.3f} | {r.delta:+.3f} | "
              f"{r.seeds} x {r.instructions} | `{r.file}` |" for r in rows]
    return lines


def _r(x: float) -> float:
    return round(x, 4)


def _rows_dict(rows: Sequence[MethodRow]) -> list[dict]:
    return [{"method": row.method, "label": row.label, "total_percent": _r(row.total),
             "cells": {t: {"successes": c.successes, "episodes": c.episodes, "percent": _r(c.percent),
                           "wilson95_low": _r(c.low), "wilson95_high": _r(c.high), "file": c.source}
                       for t, c in row.cells.items()}}
            for row in rows]


def report_dict(report: Report, command: str) -> dict:
    """The numbers of every table as JSON-ready data (optional sections only when present)."""
    data = {
        "schema": REPORT_SCHEMA,
        "command": command,
        "key": report.key,
        "sources": [{"file": p, "task": r.task, "method": r.method, "episodes": len(r.episodes),
                     "instruction_split": r.instruction_split, "preset": r.preset, "encoder": r.encoder,
                     "commit": r.commit, "checkpoint": r.checkpoint} for p, r in report.results],
        "table_ii": _rows_dict(report.table_ii),
        "table_iii": [{"method": row.method, "label": _row_label(row), "with_training_only": row.with_training_only,
                       "groups": {str(n): {"tasks": list(g.tasks), "success_percent": _r(g.success),
                                           "parameters": _r(g.parameters), "percent_per_million": _r(g.efficiency)}
                                  for n, g in row.groups.items()}}
                      for row in report.table_iii],
    }
    if report.table_ii_original:
        data["table_ii_original"] = _rows_dict(report.table_ii_original)
    if report.attention:
        data["attention"] = [{"file": r.file, "task": r.task, "method_label": r.method_label,
                              "text_mass": _r(r.text_mass), "image_mass": _r(r.image_mass), "delta": _r(r.delta),
                              "seeds": r.seeds, "instructions": r.instructions} for r in report.attention]
    if report.paired:
        data["paired"] = [{"task": c.task, "reference": REFERENCE_METHOD, "method_label": c.label,
                           "reference_percent": _r(c.reference.percent), "method_percent": _r(c.other.percent),
                           "only_reference": c.outcome.only_first, "only_method": c.outcome.only_second,
                           "both": c.outcome.both, "p_value": c.outcome.p_value, "p_holm": c.p_holm,
                           "verdict": c.verdict, "verdict_uncorrected": c.verdict_uncorrected}
                          for c in report.paired]
    if report.progress:
        data["progress"] = [{"task": t, "method_label": label,
                             "conditions": [{"name": c.name, "reached": c.reached, "episodes": c.episodes,
                                             "median_first_step": c.median_first_step,
                                             "from_first_step": c.from_first_step} for c in conditions]}
                            for t, label, conditions in report.progress]
    return data


def render_plot(report: Report) -> bytes:
    """PNG: grouped bars of success % per task and method, with Wilson 95% error bars."""
    from matplotlib.figure import Figure  # no pyplot: no global backend state

    tasks = [t for t in TASK_SPECS if any(t in row.cells for row in report.table_ii)]
    fig = Figure(figsize=(max(6.0, 1.6 * len(tasks) + 2), 4.0), layout="constrained")
    ax = fig.add_subplot()
    width = 0.8 / len(report.table_ii)
    for i, row in enumerate(report.table_ii):
        xs = [j + (i - (len(report.table_ii) - 1) / 2) * width for j, t in enumerate(tasks) if t in row.cells]
        cells = [row.cells[t] for t in tasks if t in row.cells]
        errors = [[c.percent - c.low for c in cells], [c.high - c.percent for c in cells]]
        ax.bar(xs, [c.percent for c in cells], width, yerr=errors, capsize=3, label=row.label)
    ax.set_xticks(range(len(tasks)), [f"{t}\n({TASK_SPECS[t].num_agents} agents)" for t in tasks], fontsize=8)
    ax.set_ylim(0, 105)
    ax.set_ylabel(f"{report.key} (%)")
    encoders = ", ".join(sorted({r.encoder for _, r in report.results}))
    ax.set_title(f"Success with Wilson 95% intervals; encoders: {encoders}", fontsize=8)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120, metadata={"Software": None})
    return buffer.getvalue()


def report_command_line(results: Sequence[Path], out: Path, key: SuccessKey = "success_once",
                        attention: Sequence[Path] = ()) -> str:
    """The `clsdp report` command line a report records, every option spelled out, so the same report
    made by hand or by the benchmark quotes the same command."""
    return shlex.join([PROGRAM, "report", "--results", *map(str, results), "--out", str(out), "--key", key,
                       *(["--attention", *map(str, attention)] if attention else [])])


def make_report(paths: Sequence[Path], out: Path, key: SuccessKey = "success_once",
                command: str = "clsdp report", attention: Sequence[Path] = ()) -> Report:
    """Load, build and write `<out>.md`, `<out>.json`, `<out>.png`; writes nothing on bad input.

    `attention`: `clsdp analyze attention` files to add as a section (none: the section is left out)."""
    report = dataclasses.replace(build_report(load_results_files(paths), key), attention=load_attention(attention))
    atomic_write_outputs(out, {".md": render_markdown(report, command),
                               ".json": json.dumps(report_dict(report, command), indent=2) + "\n",
                               ".png": render_plot(report)})
    return report


@dataclass
class ReportArgs:
    """Table II (success per task) and Table III (parameter efficiency) from results files."""

    results: tuple[Path, ...]
    """Results files, or folders searched recursively for them."""
    out: Path = Path("docs/results/report")
    """Writes <out>.md, <out>.json and <out>.png."""
    key: SuccessKey = "success_once"
    """Episode flag that counts as success."""
    attention: tuple[Path, ...] = ()
    """`clsdp analyze attention` JSON files to include (text-vs-image attention of the prior)."""
