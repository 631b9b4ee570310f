"""The smoke benchmark end to end on LiftBarrier: it runs, a second run recomputes nothing, and a run killed
in one cell (its results file and one agent's last checkpoint gone) redoes only that cell, resuming the training.

The default test runs the default method (two stages, one run per agent side by side) on the test run's
shared demos; the slow one records its demos and runs the whole smoke config, which adds a centralized
method's joint run, so the redo also shows that another cell is left alone (about 3.5 minutes).
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from clsdp.benchmark.commands import benchmark_command
from clsdp.benchmark.config import load_config
from clsdp.benchmark.plan import DONE, make_plan
from clsdp.benchmark.steps import BenchmarkPaths
from clsdp.benchmark.timeline import Timeline
from clsdp.methods import DEFAULT_METHOD, get_method
from clsdp.runs.layout import checkpoint_path, stage_run_dir

TASK = "LiftBarrier"


def _files(root: Path) -> dict[Path, int]:
    return {p: p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file() and p.name != "benchmark.lock"}


def _cell_steps(method: str) -> list[str]:
    spec = get_method(method)
    return [f"{TASK}/{method}/{stage}" for stage in spec.stages] + [f"{TASK}/{method}/eval", "report"]


def _run_skip_and_redo(root: Path, methods: list[str], demos: Path | None = None) -> None:
    """`demos`: a folder of the task's demos recorded as the smoke config asks (2 seeds, 32 px), put in
    place before the first run, which then finds its demos step complete (None: the run records them)."""
    argv = ["--config", "smoke", "--root", str(root), "--methods", *methods]
    config = load_config("smoke").select(methods=tuple(methods))
    paths = BenchmarkPaths.of(config, root)
    timeline = Timeline(paths.timeline)
    if demos is not None:
        shutil.copytree(demos, paths.demo_dir(TASK))

    benchmark_command(argv)
    data_steps = [f"{TASK}/dataset"] if demos is not None else [f"{TASK}/demos", f"{TASK}/dataset"]
    assert timeline.starts() == data_steps + sum((_cell_steps(m) for m in methods), [])
    run_line = next(e.what for e in timeline.events() if e.event == "run")
    assert re.search(r"\(commit \w+; .+, \d+ CPUs, reference \d+\.\d{3}s\)$", run_line), run_line
    for method in methods:
        results = json.loads(paths.results_file(TASK, method).read_text())
        assert [e["seed"] for e in results["episodes"]] == [1_000_000]
        assert results["episodes"][0]["length"] == 12  # the recipe's horizon
        assert results["commit"] and results["config"]["command"].startswith(f"clsdp eval --task {TASK} --method {method}")
        assert results["config"]["benchmark"]["name"] == "smoke"
        assert results["config"]["benchmark"]["recipe"]["stage2"]["steps"] == 4
    report = paths.report.with_name(paths.report.name + ".md").read_text()
    assert "Table II" in report and all(get_method(m).label in report for m in methods)
    assert paths.report.with_name(paths.report.name + ".png").stat().st_size > 0

    # A second run finds every step complete: nothing is started, no file is touched.
    before, text = _files(root), paths.timeline.read_text()
    benchmark_command(argv)
    assert paths.timeline.read_text() == text and _files(root) == before
    plan = make_plan(config, paths)
    assert {plan.status[s.id].state for s in plan.steps} == {DONE}

    # Killed while the default method's last stage was training agent 1: its results file was never
    # written and the checkpoint at the final step does not exist yet.
    spec = get_method(DEFAULT_METHOD)
    runs = paths.run_root(TASK, DEFAULT_METHOD)
    agent1 = stage_run_dir(runs, spec, spec.policy_stage, 1)
    shutil.rmtree(checkpoint_path(agent1, 4))
    paths.results_file(TASK, DEFAULT_METHOD).unlink()
    before, started = _files(root), len(timeline.starts())
    benchmark_command(argv)
    assert timeline.starts()[started:] == [f"{TASK}/{DEFAULT_METHOD}/{spec.policy_stage}", f"{TASK}/{DEFAULT_METHOD}/eval",
                                           "report"]
    after = _files(root)
    steps = {s.id: s for s in make_plan(config, paths).steps}
    logs = {paths.log(steps[f"{TASK}/{DEFAULT_METHOD}/{spec.policy_stage}"], 1),
            paths.log(steps[f"{TASK}/{DEFAULT_METHOD}/eval"])}
    redone = {paths.timeline, *logs, *(paths.report.with_name(paths.report.name + s) for s in (".md", ".json", ".png"))}
    changed = sorted(str(p.relative_to(root)) for p in before
                     if after.get(p) != before[p] and p not in redone and not p.is_relative_to(agent1))
    assert not changed, f"files outside the killed cell changed: {changed}"
    resumed = [p for p in before if p.is_relative_to(checkpoint_path(agent1, 2))]
    assert resumed and all(after[p] == before[p] for p in resumed), "agent 1 resumes from its step-2 checkpoint"
    assert (checkpoint_path(agent1, 4) / "config.json").is_file()
    assert paths.results_file(TASK, DEFAULT_METHOD).is_file()
    (agent1_log,) = [p for p in logs if p.name.endswith("agent1.log")]
    assert agent1_log.read_text().count("$ clsdp train") == 2 and agent1_log.read_text().count("--resume") == 2
    plan = make_plan(config, paths)
    assert {plan.status[s.id].state for s in plan.steps} == {DONE}


def test_the_smoke_benchmark_runs_skips_and_redoes_only_a_killed_cell(tmp_path: Path, liftbarrier_demos) -> None:
    """On the test run's two shared LiftBarrier demos (the slow test below records its own)."""
    config, _ = liftbarrier_demos
    _run_skip_and_redo(tmp_path, [DEFAULT_METHOD], demos=config.task_dir)


@pytest.mark.slow
def test_the_whole_smoke_benchmark_leaves_the_other_cell_alone(tmp_path: Path) -> None:
    methods = [s.name for s in load_config("smoke").method_specs()]
    assert methods[0] == DEFAULT_METHOD and get_method(methods[1]).centralized
    _run_skip_and_redo(tmp_path, methods)
