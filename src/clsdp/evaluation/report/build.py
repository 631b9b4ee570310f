"""Builds a `Report` (the model in `model.py`) from loaded results files and attention files.

Groups the results by (task, method) into cells, one file per training (training seed) of the cell,
refuses what does not belong in the tables (unregistered or diagnostic methods, demo seeds, mixed seed
splits, latent analyses, perturbed runs, two files of one training, trainings on other seeds, conflicting
labels, and, unless `allow_incomplete`, cells that lack a record of `results.PROVENANCE`) with a
`ReportError`, and computes Table II (also under RoboFactory's original checks), Table III, the progress
table and the paired section, each over a cell's trainings pooled. Reads `clsdp analyze attention` JSON
files; writes nothing.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from statistics import fmean

from clsdp.envs.registry import TASK_SPECS
from clsdp.evaluation.metrics import (
    SuccessKey,
    condition_progress,
    handovers,
    holm_adjusted,
    parameter_efficiency,
    pooled_paired_outcome,
)
from clsdp.evaluation.report.cells import ReportError, method_order, pooled_cell, training_seed
from clsdp.evaluation.report.model import (
    AGENT_GROUPS,
    REFERENCE_METHOD,
    AttentionRow,
    EfficiencyRow,
    GroupEfficiency,
    MethodRow,
    PairedCell,
    Report,
)
from clsdp.evaluation.results import Episode, EvalResults
from clsdp.methods import METHODS

Trainings = list[tuple[str, EvalResults]]
"""One cell's results files, one per training, by training seed."""

ATTENTION_SCHEMA = "clsdp.attention/2"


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
                                     float(data["delta"]), float(data["delta_per_token"]), int(data["seeds"]),
                                     int(data["instructions"])))
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise ReportError(f"{path}: not an attention result ({error})") from None
    return tuple(rows)


def _episodes(trainings: Trainings) -> list[Episode]:
    """Every training's episodes, one after the other."""
    return [e for _, r in trainings for e in r.episodes]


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


def build_report(loaded: Sequence[tuple[Path, EvalResults]], key: SuccessKey = "success_once",
                 allow_incomplete: bool = False) -> Report:
    """Group results by (task, method) and compute both tables; raises ReportError.

    `allow_incomplete`: take cells that lack part of their provenance and list them in the report
    (files made before the rule), instead of refusing them."""
    if not loaded:
        raise ReportError("no results files (schema clsdp.eval/2) found")
    loaded = sorted(loaded, key=lambda item: item[0].as_posix())
    incomplete = tuple((str(p), missing) for p, r in loaded if (missing := r.missing_provenance()))
    if incomplete and not allow_incomplete:
        listed = "; ".join(f"{p}: no {', '.join(missing)}" for p, missing in incomplete[:3])
        more = f"; and {len(incomplete) - 3} more" if len(incomplete) > 3 else ""
        raise ReportError(f"{len(incomplete)} results file(s) do not record what a table cell needs ({listed}{more}); "
                          "evaluate them again with `clsdp eval`, or --allow-incomplete to list them in the report")
    by_method: dict[str, dict[str, Trainings]] = {}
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
        if results.config.get("perturb") is not None:
            raise ReportError(f"{path}: evaluated with --perturb {results.config['perturb']!r}, a robustness "
                              "analysis that does not belong in the tables")
        tasks = by_method.setdefault(results.method, {})
        trainings = tasks.setdefault(results.task, [])
        _check_training(path, results, trainings)
        label_file, first = next((t[0] for t in tasks.values() if t), (str(path), results))
        if first.method_label != results.method_label:
            raise ReportError(f"{path}: method_label {results.method_label!r} of method {results.method!r} "
                              f"differs from {first.method_label!r} in {label_file}")
        trainings.append((str(path), results))
    for trainings in (t for tasks in by_method.values() for t in tasks.values()):
        trainings.sort(key=lambda item: training_seed(item[1]) or 0)  # several trainings all record their seed
    table_ii, table_iii, original = [], [], []
    has_original = key != "success_original_once" and all(
        e.success_original_once is not None for _, r in loaded for e in r.episodes)
    for method in method_order(by_method):
        entries = by_method[method]
        by_task = {t: trainings[0][1] for t, trainings in entries.items()}
        label = next(iter(by_task.values())).method_label
        row = _method_row(method, label, entries, key)
        table_ii.append(row)
        if has_original:
            original.append(_method_row(method, label, entries, "success_original_once"))
        table_iii.append(_efficiency(row, by_task, with_training_only=False))
        if any(r.parameters.training_only for r in by_task.values()):
            table_iii.append(_efficiency(row, by_task, with_training_only=True))
    progress = tuple((t, by_method[m][t][0][1].method_label, tuple(condition_progress(_episodes(by_method[m][t]))))
                     for t in TASK_SPECS for m in method_order(by_method)
                     if t in by_method[m] and any(e.first_steps for e in _episodes(by_method[m][t])))
    turns = tuple((t, by_method[m][t][0][1].method_label, found) for t in TASK_SPECS for m in method_order(by_method)
                  if t in by_method[m]
                  and (found := tuple(handovers(_episodes(by_method[m][t]), TASK_SPECS[t].handover))))
    return Report(key, tuple((str(p), r) for p, r in loaded), tuple(table_ii), tuple(table_iii), tuple(original),
                  progress, turns, paired=_paired(by_method, table_ii, key), incomplete=incomplete)


def _check_training(path: Path, results: EvalResults, trainings: Trainings) -> None:
    """Refuse a second file of one training of a cell, or a training on other evaluation seeds."""
    if not trainings:
        return
    seed = training_seed(results)
    same = [p for p, r in trainings if training_seed(r) == seed]
    if same or seed is None:
        which = f"training seed {seed}" if seed is not None else "no recorded training seed"
        raise ReportError(f"{path}: a second result for ({results.task}, {results.method}) with {which}; "
                          f"the first is {(same or [trainings[0][0]])[0]}")
    first_path, first = trainings[0]
    if training_seed(first) is None:
        raise ReportError(f"{first_path}: records no training seed, and {path} is another training of "
                          f"({results.task}, {results.method}); a cell of several trainings needs every seed")
    if sorted(e.seed for e in results.episodes) != sorted(e.seed for e in first.episodes):
        raise ReportError(f"{path}: evaluated on other seeds than {first_path}, another training of "
                          f"({results.task}, {results.method}); a cell's trainings share its evaluation seeds")


def _paired(by_method: dict[str, dict[str, Trainings]], table_ii: Sequence[MethodRow],
            key: SuccessKey) -> tuple[PairedCell, ...]:
    """REFERENCE_METHOD against every other method (Table II's cells, in its order), task by task, where
    both ran the same seeds: each training paired with the other method's of the same training seed, the
    seeds only one solved summed over those pairs."""
    rows = {row.method: row for row in table_ii}
    if REFERENCE_METHOD not in rows:
        return ()
    reference = rows[REFERENCE_METHOD]
    pairs = []
    for task, ref_cell in reference.cells.items():
        ref = by_method[REFERENCE_METHOD][task]
        seeds = sorted(e.seed for e in ref[0][1].episodes)
        for row in table_ii:
            if row is reference or task not in row.cells:
                continue
            others = by_method[row.method][task]
            if len(ref) == 1 and len(others) == 1:  # one training each: paired whatever their seeds
                matched = [(ref[0][1].episodes, others[0][1].episodes)]
            else:
                other = {training_seed(r): r for _, r in others}
                matched = [(r.episodes, other[training_seed(r)].episodes) for _, r in ref if training_seed(r) in other]
            if matched and sorted(e.seed for e in matched[0][1]) == seeds:
                pairs.append((task, row.label, ref_cell, row.cells[task], pooled_paired_outcome(matched, key),
                              len(matched)))
    adjusted = holm_adjusted([pair[4].p_value for pair in pairs])
    return tuple(PairedCell(*pair[:5], p_holm=p, trainings=pair[5]) for pair, p in zip(pairs, adjusted, strict=True))


def _method_row(method: str, label: str, entries: dict[str, Trainings], key: SuccessKey) -> MethodRow:
    return MethodRow(method, label, {t: pooled_cell(entries[t], key) for t in TASK_SPECS if t in entries})
