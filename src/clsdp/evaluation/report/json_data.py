"""Renders a `Report` as JSON-ready data (schema `clsdp.report/1`): the numbers of every table.

The same numbers as the markdown, rounded to 4 places, with the optional sections (and a cell's or a
pair's trainings, where it has several) only when the report has them; a deterministic function of the report and its command line, so a committed
`<out>.json` is reproduced byte for byte. Reads and writes nothing (`make.py` writes the file).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict

from clsdp.evaluation.report.cells import Cell
from clsdp.evaluation.report.model import REFERENCE_METHOD, MethodRow, Report

REPORT_SCHEMA = "clsdp.report/1"


def _r(x: float) -> float:
    return round(x, 4)


def _cell_dict(c: Cell) -> dict:
    """A cell's numbers; a cell of several trainings adds each training's (`trainings`)."""
    data = {"successes": c.successes, "episodes": c.episodes, "percent": _r(c.percent),
            "wilson95_low": _r(c.low), "wilson95_high": _r(c.high), "file": c.source}
    if c.trainings:
        data["trainings"] = [{"training_seed": t.seed, "successes": t.successes, "episodes": t.episodes,
                              "percent": _r(t.percent), "file": t.source} for t in c.trainings]
    return data


def _rows_dict(rows: Sequence[MethodRow]) -> list[dict]:
    return [{"method": row.method, "label": row.label, "total_percent": _r(row.total),
             "cells": {t: _cell_dict(c) for t, c in row.cells.items()}}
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
        "table_iii": [{"method": row.method, "label": row.table_label, "with_training_only": row.with_training_only,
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
                              "delta_per_token": _r(r.delta_per_token), "seeds": r.seeds, "instructions": r.instructions} for r in report.attention]
    if report.paired:
        data["paired"] = [{"task": c.task, "reference": REFERENCE_METHOD, "method_label": c.label,
                           "reference_percent": _r(c.reference.percent), "method_percent": _r(c.other.percent),
                           "only_reference": c.outcome.only_first, "only_method": c.outcome.only_second,
                           "both": c.outcome.both, "p_value": c.outcome.p_value, "p_holm": c.p_holm,
                           "verdict": c.verdict, "verdict_uncorrected": c.verdict_uncorrected,
                           **({"trainings": c.trainings} if c.trainings > 1 else {})}
                          for c in report.paired]
    if report.progress:
        data["progress"] = [{"task": t, "method_label": label,
                             "conditions": [{"name": c.name, "reached": c.reached, "episodes": c.episodes,
                                             "median_first_step": c.median_first_step,
                                             "from_first_step": c.from_first_step} for c in conditions]}
                            for t, label, conditions in report.progress]
    if report.incomplete:
        data["incomplete_provenance"] = [{"file": f, "missing": list(missing)} for f, missing in report.incomplete]
    if report.handovers:
        data["handovers"] = [{"task": t, "method_label": label, "handovers": [asdict(h) for h in found]}
                             for t, label, found in report.handovers]
    return data
