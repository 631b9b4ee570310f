"""`clsdp report`: the paper's Table II (success per task) and Table III (parameter efficiency).

Reads results files (schema `clsdp.eval/2` or /1, see `clsdp.evaluation.results`), one per (task,
method) and training (training seed: a cell of several trainings pools them), and writes `<out>.md`, `<out>.json` (the same numbers) and `<out>.png` (success per task
and method with Wilson 95% error bars), each atomically. Where the files record them (version 2),
the report adds Table II under RoboFactory's original success checks (what the paper's numbers
use) and a progress table: per task and method, how often and how early each of the task's
conditions held, so a 0% still says how far the policies got. Where CLS-DP has results, a paired
section sets it against every other method on each task's shared seeds (exact McNemar test,
Holm-adjusted over the pairs). Results on demo (training) seeds are a diagnostic and are refused.
The markdown and JSON are a deterministic function of the input files, so re-running reproduces a
committed table byte for byte.

One module per job, in data-flow order: `cells` (one method on one task), `model` (the report's
dataclasses), `build` (results files -> `Report`), the renderers `markdown`, `json_data` and `plot`,
and `make` (load, build, write; the command's arguments).

    clsdp report --results runs/eval --out docs/results/report
    clsdp report --results runs/eval/a.json runs/eval/b.json --key success_at_end
"""

from clsdp.evaluation.report.build import ATTENTION_SCHEMA, build_report, load_attention
from clsdp.evaluation.report.cells import Cell, ReportError, method_order, success_cell
from clsdp.evaluation.report.json_data import REPORT_SCHEMA, report_dict
from clsdp.evaluation.report.make import ReportArgs, make_report, report_command_line
from clsdp.evaluation.report.markdown import render_markdown
from clsdp.evaluation.report.model import (
    AGENT_GROUPS,
    REFERENCE_METHOD,
    SIGNIFICANCE,
    AttentionRow,
    EfficiencyRow,
    GroupEfficiency,
    MethodRow,
    PairedCell,
    Report,
)
from clsdp.evaluation.report.plot import render_plot

__all__ = [
    "AGENT_GROUPS",
    "ATTENTION_SCHEMA",
    "REFERENCE_METHOD",
    "REPORT_SCHEMA",
    "SIGNIFICANCE",
    "AttentionRow",
    "Cell",
    "EfficiencyRow",
    "GroupEfficiency",
    "MethodRow",
    "PairedCell",
    "Report",
    "ReportArgs",
    "ReportError",
    "build_report",
    "load_attention",
    "make_report",
    "method_order",
    "render_markdown",
    "render_plot",
    "report_command_line",
    "report_dict",
    "success_cell",
]
