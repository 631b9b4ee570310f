"""`clsdp benchmark --readme`: the README's results section comes from the report and the timeline."""

from __future__ import annotations

from pathlib import Path

import pytest

from clsdp.benchmark.commands import benchmark_command
from clsdp.benchmark.config import load_config
from clsdp.benchmark.readme import readme_section, section_markers
from clsdp.benchmark.steps import BenchmarkPaths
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
