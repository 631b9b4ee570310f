"""The README's benchmark results section, generated from a benchmark's committed report and timeline.

`clsdp benchmark --config cpu --readme README.md` replaces the text between the two marker lines
(`section_markers`) with the report's Table II (ours and RoboFactory's checks), Table III, the
paired comparison of CLS-DP with each method, and the hours each task's steps took according to
the timeline. Nothing in the section is typed by hand.
"""

from __future__ import annotations

from pathlib import Path

from clsdp.atomic import atomic_write
from clsdp.benchmark.config import BenchmarkConfig, TaskRecipe
from clsdp.benchmark.steps import REPORT_STEP, BenchmarkPaths
from clsdp.benchmark.timeline import Timeline
from clsdp.envs.registry import task_spec
from clsdp.evaluation.report import REFERENCE_METHOD
from clsdp.methods import METHODS

REPORT_SECTIONS = ("## Table II", "## Table III", f"## {METHODS[REFERENCE_METHOD].label} against")
"""Headings (prefixes) of the report sections the README quotes."""


class ReadmeError(Exception):
    """The README or the report cannot be used; the message names the file."""


def section_markers(config: BenchmarkConfig) -> tuple[str, str]:
    """The start and end lines that delimit the generated section of benchmark `config.name`."""
    command = f"clsdp benchmark --config {config.name} --readme"
    return f"<!-- {command}: generated from here -->", f"<!-- {command}: generated up to here -->"


def task_hours(paths: BenchmarkPaths) -> dict[str, float]:
    """Task -> hours its steps' ended attempts took (the timeline's step ids are <task>/...)."""
    hours: dict[str, float] = {}
    for step, seconds in Timeline(paths.timeline).measured().items():
        if step != REPORT_STEP:
            task = step.split("/", 1)[0]
            hours[task] = hours.get(task, 0.0) + seconds / 3600
    return hours


def _report_sections(report_md: Path) -> list[str]:
    """The report's REPORT_SECTIONS, headings one level down (they sit under a README heading)."""
    if not report_md.is_file():
        raise ReadmeError(f"{report_md}: no benchmark report yet; run the benchmark first")
    lines, keep = [], False
    for line in report_md.read_text().splitlines():
        if line.startswith("## "):
            keep = line.startswith(REPORT_SECTIONS)
        if keep:
            lines.append("#" + line if line.startswith("## ") else line)
    while lines and not lines[-1]:
        lines.pop()
    return lines


def readme_section(config: BenchmarkConfig, paths: BenchmarkPaths) -> str:
    """The generated section: the report's tables and the hours per task, between the markers."""
    start, end = section_markers(config)
    report_md = paths.report.with_suffix(".md")
    hours = task_hours(paths)
    lines = [start, "", f"From [{report_md}]({report_md}) and [{paths.timeline}]({paths.timeline}).", ""]
    lines += _report_sections(report_md)
    lines += ["", "### Hours per task on this machine", "",
              "| task | hours (measured) | recipe | episode horizon (steps) |", "|---|---|---|---|"]
    for recipe in config.tasks:
        spent = f"{hours[recipe.task]:.2f}" if recipe.task in hours else "not run"
        tuned = "tuned" if recipe.tuned else "untuned first guess"
        lines.append(f"| {recipe.task} | {spent} | {tuned} | {_horizon_cell(recipe)} |")
    return "\n".join([*lines, "", end])


def _horizon_cell(recipe: TaskRecipe) -> str:
    """The evaluation's episode length, and the task's own where the recipe shortens it."""
    own = task_spec(recipe.task).max_episode_steps
    if recipe.episode_horizon() == own:
        return f"{own} (the task's)"
    return f"{recipe.episode_horizon()} (the task's is {own})"


def update_readme(readme: Path, config: BenchmarkConfig, paths: BenchmarkPaths) -> None:
    """Replace the section between `section_markers(config)` in `readme` (atomically)."""
    start, end = section_markers(config)
    if not readme.is_file():
        raise ReadmeError(f"{readme}: no such file")
    text = readme.read_text()
    if text.count(start) != 1 or text.count(end) != 1 or text.index(start) > text.index(end):
        raise ReadmeError(f"{readme}: needs the two marker lines, once each and in order:\n{start}\n{end}")
    head, rest = text.split(start)
    tail = rest.split(end, 1)[1]
    atomic_write(readme, head + readme_section(config, paths) + tail)
