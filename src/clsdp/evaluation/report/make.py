"""`clsdp report`'s library side: load results files, build the report, write `<out>.md`, `<out>.json`
and `<out>.png` atomically (nothing on bad input); plus the command line a report records and the
tyro arguments of the command (`clsdp.evaluation.commands.report_command` is the thin CLI layer).

    clsdp report --results runs/eval --out docs/results/report
"""

from __future__ import annotations

import dataclasses
import json
import shlex
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from clsdp.atomic import atomic_write_outputs
from clsdp.evaluation.metrics import SuccessKey
from clsdp.evaluation.report.build import build_report, load_attention
from clsdp.evaluation.report.json_data import report_dict
from clsdp.evaluation.report.markdown import render_markdown
from clsdp.evaluation.report.model import Report
from clsdp.evaluation.report.plot import render_plot
from clsdp.evaluation.results import load_results_files
from clsdp.provenance import PROGRAM


def report_command_line(results: Sequence[Path], out: Path, key: SuccessKey = "success_once",
                        attention: Sequence[Path] = (), allow_incomplete: bool = False) -> str:
    """The `clsdp report` command line a report records, every option spelled out, so the same report
    made by hand or by the benchmark quotes the same command."""
    return shlex.join([PROGRAM, "report", "--results", *map(str, results), "--out", str(out), "--key", key,
                       *(["--attention", *map(str, attention)] if attention else []),
                       *(["--allow-incomplete"] if allow_incomplete else [])])


def make_report(paths: Sequence[Path], out: Path, key: SuccessKey = "success_once",
                command: str = "clsdp report", attention: Sequence[Path] = (),
                allow_incomplete: bool = False) -> Report:
    """Load, build and write `<out>.md`, `<out>.json`, `<out>.png`; writes nothing on bad input.

    `attention`: `clsdp analyze attention` files to add as a section (none: the section is left out).
    `allow_incomplete`: see `build_report`."""
    report = dataclasses.replace(build_report(load_results_files(paths), key, allow_incomplete),
                                 attention=load_attention(attention))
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
    allow_incomplete: bool = False
    """Take results files that lack part of a cell's provenance (made before docs/results/README.md's rule),
    listed in the report, instead of refusing them."""
