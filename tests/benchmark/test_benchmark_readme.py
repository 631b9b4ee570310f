"""`clsdp benchmark --readme`: the README's results section comes from the report and the timeline; the
benchmark page's empty-folder estimate is the plan's."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from clsdp.benchmark.commands import benchmark_command
from clsdp.benchmark.config import load_config
from clsdp.benchmark.cost import STEP_COSTS
from clsdp.benchmark.plan import make_plan
from clsdp.benchmark.readme import readme_section, section_markers
from clsdp.benchmark.steps import BenchmarkPaths
from clsdp.benchmark.summary import task_hours
from clsdp.benchmark.timeline import Timeline
from clsdp.envs.registry import task_spec

REPORT = """# CLS-DP evaluation report

## Table II: success rate per task (%)

| method | LiftBarrier |
|---|---|
| CLS-DP (ours) | 96.0 |

## Table III: parameter efficiency

| method | params |
|---|---|

## CLS-DP (ours) against each method, seed by seed

| task | method | p |
|---|---|---|

## Progress: how far the policies got

not quoted

## Sources
"""


def _benchmark(tmp_path: Path) -> tuple[Path, BenchmarkPaths]:
    config = load_config("smoke")
    paths = BenchmarkPaths.of(config, tmp_path)
    paths.report.parent.mkdir(parents=True, exist_ok=True)
    paths.report.with_suffix(".md").write_text(REPORT)
    timeline = Timeline(paths.timeline)
    timeline.append("done", f"{config.tasks[0].task}/demos", 1800.0)
    timeline.append("done", f"{config.tasks[0].task}/clsdp/eval", 1800.0)
    timeline.append("done", "report", 5.0)
    start, end = section_markers(config)
    readme = tmp_path / "README.md"
    readme.write_text(f"# title\n\n{start}\nold text\n{end}\n\n## after\n")
    return readme, paths


def test_readme_section_quotes_the_tables_and_the_hours_and_is_idempotent(tmp_path: Path) -> None:
    readme, paths = _benchmark(tmp_path)
    argv = ["--config", "smoke", "--root", str(tmp_path), "--readme", str(readme)]
    benchmark_command(argv)
    text = readme.read_text()
    assert "old text" not in text and text.startswith("# title\n") and text.endswith("## after\n")
    assert "### Table II: success rate per task (%)" in text and "| CLS-DP (ours) | 96.0 |" in text
    assert "### Table III: parameter efficiency" in text and "not quoted" not in text
    assert "### CLS-DP (ours) against each method, seed by seed" in text
    task = load_config("smoke").tasks[0].task
    assert f"| {task} | 1.00 |" in text  # demos + eval; the report step is not a task's
    assert f"| 12 (the task's is {task_spec(task).max_episode_steps}) |" in text  # the smoke recipe's horizon
    benchmark_command(argv)
    assert readme.read_text() == text


def test_readme_without_the_markers_is_refused_and_left_alone(tmp_path: Path) -> None:
    readme, _ = _benchmark(tmp_path)
    readme.write_text("# no markers\n")
    with pytest.raises(SystemExit, match=r"README.md: needs the two marker lines"):
        benchmark_command(["--config", "smoke", "--root", str(tmp_path), "--readme", str(readme)])
    assert readme.read_text() == "# no markers\n"


def test_the_committed_readme_section_is_the_committed_reports(monkeypatch: pytest.MonkeyPatch) -> None:
    repo = Path(__file__).resolve().parents[2]
    monkeypatch.chdir(repo)  # the section names the files relative to the repository root, as the command does
    config = load_config("cpu")
    section = readme_section(config, BenchmarkPaths.of(config))
    assert section in (repo / "README.md").read_text(), "run `clsdp benchmark --config cpu --readme README.md`"


EMPTY_PLAN = re.compile(r"all (\w+) methods: (\d+) steps, at most ([\d.]+) h on this 2-core CPU \(([^;]+); step costs\s+"
                        r"measured on (\d{4}-\d\d-\d\d)[;)]")


def test_the_benchmark_page_quotes_what_the_plan_estimates_on_an_empty_folder(tmp_path: Path) -> None:
    """docs/usage/benchmark.md's `--plan --root <empty folder>` hours are the cost model's, from the committed step costs."""
    page = Path(__file__).resolve().parents[2] / "docs" / "usage" / "benchmark.md"
    found = EMPTY_PLAN.search(" ".join(page.read_text().split()))
    assert found, f"{page}: the sentence on the empty-folder plan is gone"
    config = load_config("cpu")
    paths = BenchmarkPaths.of(config, tmp_path)
    plan = make_plan(config, paths)
    per_task = {task: t.estimated / 3600 for task, t in task_hours(plan, {}).items() if task != "report"}
    quoted = {task: float(hours) for task, hours in (part.rsplit(" ", 1) for part in found[4].split(", "))}
    number_words = {"ten": 10, "eleven": 11, "twelve": 12}
    assert number_words.get(found[1]) == len(config.method_specs())
    assert int(found[2]) == len(plan.steps)
    assert float(found[3]) == round(sum(per_task.values()), 1)
    assert quoted == {task: round(hours, 1) for task, hours in per_task.items()}
    assert found[5] == json.loads(STEP_COSTS.read_text())["date"]  # the command's provenance (`clsdp bench step-costs --out`)
