"""`clsdp benchmark --executor ray` on a Ray cluster of simulated nodes on this machine, each test's own,
in a network namespace with only the loopback interface (`helpers.ray_cluster`).

The default test runs the last steps of a plan whose trainings are done (an evaluation's parts are
merged, then the report is written) as tasks on a one-node cluster: 27-52 s on this 2-core machine
(idle to busy), most of it starting the node and importing the package in the driver and the
worker. The slow test runs the tiny benchmark (one task, two methods, a few training steps, two
episodes a cell, each evaluation in two parts) on two nodes, stops it (SIGTERM) during its first
training, resumes it, kills the driver (SIGKILL) and the cluster in the middle, resumes on a fresh
cluster, and checks the results files episode for episode against the local runner's on the same
config: about 12 minutes here under load (the local run about 7 of them).
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from clsdp.benchmark.commands import benchmark_command
from clsdp.benchmark.config import BenchmarkConfig
from clsdp.benchmark.plan import DONE, make_plan
from clsdp.benchmark.runner import eval_job
from clsdp.benchmark.steps import BenchmarkPaths, Step, split_episodes
from clsdp.benchmark.timeline import Event, Timeline
from helpers.fake_benchmark import (
    DEFAULT,
    JOINT,
    TASK,
    fake_part,
    smoke,
    smoke_with_one_cell_left,
)
from helpers.ray_cluster import loopback_cluster

FIRST_TRAINING = f"{TASK}/{DEFAULT}/contextualizer"
"""The slow test stops the run while this step runs, and kills the resumed run once it is done."""


def _driver(root: Path, config: Path, address: str) -> list[str]:
    return [sys.executable, "-m", "clsdp.cli", "benchmark", "--config", str(config), "--root", str(root),
            "--executor", "ray", "--ray-address", address, "--eval-parts", "2"]


def _nodes(events: list[Event]) -> set[str]:
    return {e.node for e in events if e.node}


def test_a_cluster_merges_an_evaluations_parts_and_writes_the_report(tmp_path: Path) -> None:
    config, path, paths = smoke_with_one_cell_left(tmp_path)
    step = next(s for s in make_plan(config, paths).steps if s.id == f"{TASK}/{DEFAULT}/eval")
    parts = split_episodes(2, 2)
    for part in parts:
        fake_part(config, paths, step, part)
    cluster = loopback_cluster(nodes=1)  # the slow test shows two nodes; one starts in half the time
    try:
        run = cluster.run(_driver(tmp_path, path, cluster.address), timeout=300)
    finally:
        cluster.stop()
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert "2 steps in" in run.stdout
    results = json.loads(paths.results_file(TASK, DEFAULT).read_text())
    assert [e["seed"] for e in results["episodes"]] == [1_000_000, 1_000_001]
    assert results["config"]["command"] == eval_job(step, config, paths).command
    assert len(results["config"]["benchmark"]["eval_parts"]) == 2
    assert not paths.eval_parts_dir(TASK, DEFAULT).exists()
    assert paths.report.with_name(paths.report.name + ".md").is_file()
    plan = make_plan(config, paths)
    assert plan.status[step.id].state == plan.status["report"].state == DONE
    timeline = Timeline(paths.timeline)
    assert [(e.event, e.what) for e in timeline.events()] == [
        ("run", timeline.events()[0].what), ("start", step.id), ("done", step.id), ("start", "report"), ("done", "report")]
    assert re.search(r"; ray [\d.]+, 1 node, 2 CPUs, 0 GPUs\)$", timeline.events()[0].what)
    nodes = _nodes(timeline.events())
    assert len(nodes) == 1 and re.fullmatch(r"\S+:[0-9a-f]{8}", nodes.pop())


def _cut_short(events: list[Event]) -> set[str]:
    """The steps whose last attempt started and did not end."""
    last = {e.what: e.event for e in events if e.event != "run"}
    return {what for what, event in last.items() if event == "start"}


def _wait_for(timeline: Timeline, ready: Callable[[list[Event]], bool], driver: subprocess.Popen, what: str) -> None:
    deadline = time.monotonic() + 1800
    while not ready(timeline.events()):
        assert driver.poll() is None, f"the driver ended ({driver.returncode}) before {what}"
        assert time.monotonic() < deadline, f"not {what} in 30 minutes"
        time.sleep(1)


def _done_and_another_running(step: str) -> Callable[[list[Event]], bool]:
    return lambda events: any(e.event == "done" and e.what == step for e in events) and bool(_cut_short(events))


def _started(step: str) -> Callable[[list[Event]], bool]:
    return lambda events: any(e.event == "start" and e.what == step for e in events)


def _clsdp_processes(root: Path) -> list[str]:
    """Command lines of the `clsdp` processes working under `root`."""
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            args = cmdline.read_bytes().decode(errors="replace").split("\0")
        except OSError:
            continue
        if "clsdp.cli" in args and any(str(root) in a for a in args):
            found.append(" ".join(args))
    return found


def plan_steps(config: BenchmarkConfig, paths: BenchmarkPaths) -> list[Step]:
    return make_plan(config, paths).steps


def _episodes(paths: BenchmarkPaths, method: str) -> list[dict]:
    return json.loads(paths.results_file(TASK, method).read_text())["episodes"]


@pytest.mark.slow
def test_a_killed_cluster_run_resumes_and_gives_the_local_runners_results(tmp_path: Path) -> None:
    config, path = smoke(tmp_path)
    local, clustered = tmp_path / "local", tmp_path / "ray"
    benchmark_command(["--config", str(path), "--root", str(local)])
    local_paths, paths = BenchmarkPaths.of(config, local), BenchmarkPaths.of(config, clustered)
    timeline = Timeline(paths.timeline)

    cluster = loopback_cluster()
    try:
        # Stopped (SIGTERM) while a training runs: the driver cancels its tasks, which stop their processes.
        driver = cluster.popen(_driver(clustered, path, cluster.address), stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
        _wait_for(timeline, _started(FIRST_TRAINING), driver, f"{FIRST_TRAINING} started")
        driver.send_signal(signal.SIGTERM)
        out, _ = driver.communicate(timeout=300)
        assert driver.returncode == 1 and "interrupted; finished steps are kept" in out, out[-3000:]
        events = timeline.events()
        assert ("interrupted", FIRST_TRAINING) in [(e.event, e.what) for e in events] and not _cut_short(events)
        assert not _clsdp_processes(clustered)
        # Killed outright (SIGKILL) later on, and the cluster with it.
        driver = cluster.popen(_driver(clustered, path, cluster.address), stdout=subprocess.DEVNULL)
        _wait_for(timeline, _done_and_another_running(FIRST_TRAINING), driver, f"{FIRST_TRAINING} done")
        driver.send_signal(signal.SIGKILL)
        driver.wait()
    finally:
        cluster.stop()
    assert not _clsdp_processes(clustered), "the cluster's end ends its steps' processes"
    before = timeline.events()
    done = {e.what for e in before if e.event == "done"}
    assert FIRST_TRAINING in done and _cut_short(before), "killed while a step ran"
    # What the files say is left (a step whose end the kill left unwritten may have finished).
    left = {s.id for s in make_plan(config, paths).todo()}
    assert f"{TASK}/{DEFAULT}/action-expert" in left and f"{TASK}/{DEFAULT}/eval" in left

    cluster = loopback_cluster()
    try:
        resumed = cluster.run(_driver(clustered, path, cluster.address), timeout=1800)
    finally:
        cluster.stop()
    assert resumed.returncode == 0, resumed.stdout[-3000:] + resumed.stderr[-3000:]
    after = timeline.events()[len(before):]
    assert after[0].event == "run"
    started = {e.what.partition("#")[0] for e in after if e.event == "start"}  # an evaluation's parts as the evaluation
    assert started == left, "what was left runs, and only that"
    agent0 = paths.log(next(s for s in plan_steps(config, paths) if s.id == f"{TASK}/{DEFAULT}/action-expert"), 0)
    assert agent0.read_text().count("--resume") == 2, "the training the kill cut short ran again, resuming"
    # The training left (a node's 2 CPUs) and the other cell's next step start at once: on both nodes.
    assert len(_nodes(after)) == 2, "both nodes of the fresh cluster ran steps"
    plan = make_plan(config, paths)
    assert {plan.status[s.id].state for s in plan.steps} == {DONE}
    for method in (DEFAULT, JOINT):
        assert _episodes(paths, method) == _episodes(local_paths, method), method
        assert len(_episodes(paths, method)) == 2
        ray_config = json.loads(paths.results_file(TASK, method).read_text())["config"]
        local_config = json.loads(local_paths.results_file(TASK, method).read_text())["config"]
        assert ray_config["command"] == local_config["command"].replace(str(local), str(clustered))
