"""The expert report names the command that makes it, options included, and that command parses back to
the same config."""

from __future__ import annotations

import shlex
from pathlib import Path

import tyro

from clsdp.experts.report import ReportConfig, TaskSummary, markdown_table


def test_the_report_names_the_command_that_makes_it() -> None:
    config = ReportConfig(tasks=("TwoRobotsStackCube",), seeds=5, workers=1, out=Path("docs/learning/x/expert_report"))
    line = config.command_line()
    assert line == ("clsdp demos report --tasks TwoRobotsStackCube --seeds 5 --seed-start 0 --workers 1 "
                    "--out docs/learning/x/expert_report")
    assert tyro.cli(ReportConfig, args=shlex.split(line)[3:]) == config
    assert ReportConfig().command_line() == "clsdp demos report --seeds 100 --seed-start 0"
    summary = TaskSummary("TwoRobotsStackCube", 5, 5, 1.0, 309.0, 18.0)
    assert f"Produced by `{line}`" in markdown_table([summary], config)
