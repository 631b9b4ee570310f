"""`clsdp benchmark --executor ray` without a cluster: the task graph and its resources, `--plan`, the
parts of a split evaluation and their merge, the timeline's nodes (no simulator, no Ray)."""

from __future__ import annotations

import dataclasses
import json
import os
import re
from pathlib import Path

import pytest
import tyro

from clsdp.benchmark.commands import benchmark_command
from clsdp.benchmark.config import load_config
from clsdp.benchmark.dag import RayOptions, make_units
from clsdp.benchmark.eval_parts import merge_parts
from clsdp.benchmark.plan import DONE, TODO, make_plan
from clsdp.benchmark.runner import BenchmarkError, eval_job
from clsdp.benchmark.steps import BenchmarkPaths, Part, split_episodes, step_needs
from clsdp.benchmark.timeline import Timeline
from clsdp.evaluation.evaluate import EvalArgs
from clsdp.evaluation.results import load_results
from clsdp.provenance import args_config
from clsdp.runs.layout import CONFIG_FILE, latest_checkpoint, stage_run_dir
from helpers.fake_benchmark import (
    DEFAULT,
    JOINT,
    TASK,
    fake_part,
    fake_results,
    smoke,
    smoke_with_one_cell_left,
)


def _units(plan, options: RayOptions, cluster_gpus: float | None = None) -> list[tuple[str, float, float | None, tuple]]:
    return [(u.id, u.cpus, u.gpus, u.needs) for u in make_units(plan, options, cluster_gpus)]


def test_each_step_needs_the_steps_whose_outputs_it_reads() -> None:
    config = load_config("cpu").select(("LiftBarrier", "TakePhoto"), ("clsdp", "dp", "dp3_xyz"))
    needs = step_needs(make_plan(config, BenchmarkPaths.of(config, Path("/nonexistent"))).steps)
    for task in ("LiftBarrier", "TakePhoto"):
        assert needs[f"{task}/demos"] == ()
        assert needs[f"{task}/depth"] == (f"{task}/demos",)  # dp3_xyz trains on point clouds
        assert needs[f"{task}/dataset"] == (f"{task}/depth",)
        assert needs[f"{task}/clsdp/contextualizer"] == (f"{task}/dataset",)
        assert needs[f"{task}/clsdp/action-expert"] == (f"{task}/clsdp/contextualizer",)
        assert needs[f"{task}/clsdp/eval"] == (f"{task}/clsdp/action-expert",)
        assert needs[f"{task}/dp/action-expert"] == needs[f"{task}/dp3_xyz/action-expert"] == (f"{task}/dataset",)
    assert needs["report"] == tuple(f"{t}/{m}/eval" for t in ("LiftBarrier", "TakePhoto") for m in ("clsdp", "dp", "dp3_xyz"))


def test_an_empty_folder_is_every_step_as_a_task_with_its_cpus_and_gpus(tmp_path: Path) -> None:
    config, _ = smoke(tmp_path)
    plan = make_plan(config, BenchmarkPaths.of(config, tmp_path))
    parts = ("LiftBarrier/clsdp/eval#1of2", "LiftBarrier/clsdp/eval#2of2")
    joint_parts = ("LiftBarrier/dp/eval#1of2", "LiftBarrier/dp/eval#2of2")
    expected = [("LiftBarrier/demos", 2, 0, ()), ("LiftBarrier/dataset", 1, 0, ("LiftBarrier/demos",)),
                ("LiftBarrier/clsdp/contextualizer", 2, None, ("LiftBarrier/dataset",)),
                ("LiftBarrier/clsdp/action-expert", 2, None, ("LiftBarrier/clsdp/contextualizer",)),
                *((p, 1, 0, ("LiftBarrier/clsdp/action-expert",)) for p in parts),
                ("LiftBarrier/clsdp/eval", 1, 0, parts),
                ("LiftBarrier/dp/action-expert", 2, None, ("LiftBarrier/dataset",)),
                *((p, 1, 0, ("LiftBarrier/dp/action-expert",)) for p in joint_parts),
                ("LiftBarrier/dp/eval", 1, 0, joint_parts),
                ("report", 1, 0, ("LiftBarrier/clsdp/eval", "LiftBarrier/dp/eval"))]
    assert _units(plan, RayOptions(eval_parts=2)) == expected
    # Unsplit, an evaluation is one task of the config's `workers` processes; trainings take a GPU where there is one.
    whole = _units(plan, RayOptions(), cluster_gpus=4)
    assert ("LiftBarrier/clsdp/eval", 2, 0, ("LiftBarrier/clsdp/action-expert",)) in whole
    assert {gpus for name, _, gpus, _ in whole if name.endswith("action-expert")} == {1.0}
    assert {u[2] for u in _units(plan, RayOptions(), cluster_gpus=0) if u[0].endswith("contextualizer")} == {0.0}
    assert {u[2] for u in _units(plan, RayOptions(train_gpus=0.5), cluster_gpus=0) if "/eval" not in u[0]} == {0.5, 0.0}


def test_the_plan_prints_the_graph_with_each_tasks_resources(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _, path = smoke(tmp_path)
    benchmark_command(["--config", str(path), "--root", str(tmp_path), "--executor", "ray", "--eval-parts", "2", "--plan"])
    out = capsys.readouterr().out
    assert re.search(r"^LiftBarrier/dataset\s+to do", out, re.M), "the usual plan first"
    assert "ray executor: 12 tasks for 8 steps to do (0 skipped: done or not needed)" in out
    assert re.search(r"^task\s+cpu\s+gpu\s+needs$", out, re.M)
    assert re.search(r"^LiftBarrier/demos\s+2\s+0  -$", out, re.M)
    assert re.search(r"^LiftBarrier/clsdp/action-expert\s+2\s+auto  LiftBarrier/clsdp/contextualizer$", out, re.M)
    assert re.search(r"^LiftBarrier/dp/eval#2of2\s+1\s+0  LiftBarrier/dp/action-expert$", out, re.M)
    assert re.search(r"^LiftBarrier/dp/eval\s+1\s+0  LiftBarrier/dp/eval#1of2, LiftBarrier/dp/eval#2of2 "
                     r"\(merges parts 1of2, 2of2\)$", out, re.M)
    assert re.search(r"^report\s+1\s+0  LiftBarrier/clsdp/eval, LiftBarrier/dp/eval$", out, re.M)
    assert "gpu auto: 1 per training on a cluster with GPUs" in out
    assert not any(p.name != "ray_smoke.json" for p in tmp_path.iterdir()), "--plan writes nothing"


def test_ray_options_need_the_ray_executor(tmp_path: Path) -> None:
    _, path = smoke(tmp_path)
    for argv, message in ((["--eval-parts", "2"], "--eval-parts is an option of --executor ray"),
                          (["--ray-address", "auto"], "--ray-address is an option of --executor ray"),
                          (["--executor", "ray", "--eval-parts", "0"], "--eval-parts must be >= 1, got 0"),
                          (["--executor", "ray", "--train-gpus", "-1"], "--train-gpus must be >= 0")):
        with pytest.raises(SystemExit) as info:
            benchmark_command(["--config", str(path), "--root", str(tmp_path), "--plan", *argv])
        assert str(info.value.code).startswith(f"clsdp benchmark: error: {message}")


def test_an_evaluation_splits_into_contiguous_blocks_of_its_seeds(tmp_path: Path) -> None:
    assert [(p.offset, p.episodes, p.label) for p in split_episodes(5, 2)] == [(0, 3, "1of2"), (3, 2, "2of2")]
    assert [(p.offset, p.episodes) for p in split_episodes(2, 4)] == [(0, 1), (1, 1)], "one episode a part at most"
    assert split_episodes(7, 1) == [Part(0, 1, 0, 7)]
    config, _ = smoke(tmp_path)
    config = dataclasses.replace(config, video_episodes=(0, 4), tasks=(dataclasses.replace(config.tasks[0], eval_episodes=5),))
    paths = BenchmarkPaths.of(config, tmp_path)
    step = next(s for s in make_plan(config, paths).steps if s.id == f"{TASK}/{DEFAULT}/eval")
    first, second = split_episodes(5, 2)
    argv = " ".join(eval_job(step, config, paths, second).argv)
    assert "--episodes 2 --workers 2 " in argv and "--seed-offset 3" in argv and argv.endswith("--video-episodes 1")
    assert f"--out {paths.eval_part_file(TASK, DEFAULT, second)} " in argv
    assert eval_job(step, config, paths, second).log.name == "clsdp_eval_part2of2.log"
    assert "--seed-offset" not in " ".join(eval_job(step, config, paths, first).argv)
    assert " ".join(eval_job(step, config, paths).argv).endswith("--video-episodes 0 4")


def test_a_finished_part_is_not_run_again_until_its_policies_are_retrained(tmp_path: Path) -> None:
    config, path, paths = smoke_with_one_cell_left(tmp_path)
    plan = make_plan(config, paths)
    assert {s.id for s in plan.todo()} == {f"{TASK}/{DEFAULT}/eval", "report"}
    step = next(s for s in plan.steps if s.id == f"{TASK}/{DEFAULT}/eval")
    first, _ = split_episodes(2, 2)
    fake_part(config, paths, step, first, age=0.0)
    expected = [(f"{TASK}/{DEFAULT}/eval#2of2", 1, 0, ()), (f"{TASK}/{DEFAULT}/eval", 1, 0, (f"{TASK}/{DEFAULT}/eval#2of2",)),
                ("report", 1, 0, (f"{TASK}/{DEFAULT}/eval",))]
    assert _units(plan, RayOptions(eval_parts=2)) == expected
    # Agent 1's deployed checkpoint written after the part: the part is stale and runs again.
    deployed = latest_checkpoint(stage_run_dir(paths.run_root(TASK, DEFAULT), step.spec, step.spec.policy_stage, 1))
    later = paths.eval_part_file(TASK, DEFAULT, first).stat().st_mtime + 5
    os.utime(deployed / CONFIG_FILE, (later, later))
    assert [u[0] for u in _units(plan, RayOptions(eval_parts=2))][:2] == [f"{TASK}/{DEFAULT}/eval#1of2",
                                                                          f"{TASK}/{DEFAULT}/eval#2of2"]
    # A part file of other seeds (another split) is not this part's.
    fake_part(config, paths, step, Part(0, 1, 0, 2), age=0.0).rename(paths.eval_part_file(TASK, DEFAULT, first))
    os.utime(deployed / CONFIG_FILE, (later - 3600, later - 3600))
    assert f"{TASK}/{DEFAULT}/eval#1of2" in [u[0] for u in _units(plan, RayOptions(eval_parts=2))]


def test_merged_parts_are_the_results_file_of_the_whole_evaluation(tmp_path: Path) -> None:
    config, _ = smoke(tmp_path)
    config = dataclasses.replace(config, tasks=(dataclasses.replace(config.tasks[0], eval_episodes=3),))
    paths = BenchmarkPaths.of(config, tmp_path)
    step = next(s for s in make_plan(config, paths).steps if s.id == f"{TASK}/{DEFAULT}/eval")
    parts = split_episodes(3, 2)
    for part in reversed(parts):
        fake_part(config, paths, step, part)
    video = paths.eval_parts_dir(TASK, DEFAULT) / "videos" / "part2of2" / f"{TASK}_seed1000002.mp4"
    video.parent.mkdir(parents=True)
    video.write_bytes(b"mp4")
    merged = merge_parts(step, config, paths, parts, "clsdp benchmark --executor ray")
    out = paths.results_file(TASK, DEFAULT)
    assert load_results(out) == merged
    assert [e.seed for e in merged.episodes] == [1_000_000, 1_000_001, 1_000_002]
    whole = eval_job(step, config, paths)
    recorded = {k: v for k, v in merged.config.items() if k not in ("command", "benchmark")}
    assert recorded == args_config(tyro.cli(EvalArgs, args=list(whole.argv[1:])))
    assert (recorded["episodes"], recorded["seed_offset"], recorded["out"]) == (3, 0, str(out))
    assert merged.config["command"] == whole.command
    assert merged.config["benchmark"]["eval_parts"] == [eval_job(step, config, paths, p).command for p in parts]
    assert merged.config["benchmark"]["invocation"] == "clsdp benchmark --executor ray"
    assert (out.parent / "videos" / out.stem / video.name).read_bytes() == b"mp4"
    assert not paths.eval_parts_dir(TASK, DEFAULT).parent.exists()
    assert make_plan(config, paths).status[step.id].state == DONE
    # Parts of other code (or other policies) are refused, and kept.
    for part, commit in zip(parts, ("a", "b"), strict=True):
        path = paths.eval_part_file(TASK, DEFAULT, part)
        path.parent.mkdir(parents=True, exist_ok=True)
        seeds = [1_000_000 + part.offset + k for k in range(part.episodes)]
        fake_results(path, DEFAULT, seeds, commit=commit)
    with pytest.raises(BenchmarkError, match=rf"{TASK}/{DEFAULT}/eval: its parts differ in commit: delete "):
        merge_parts(step, config, paths, parts, "x")
    assert paths.eval_parts_dir(TASK, DEFAULT).is_dir()
    assert make_plan(config, paths).status[step.id].state == DONE


def test_the_timeline_names_the_node_of_each_attempt_and_counts_parts_towards_their_step(tmp_path: Path) -> None:
    timeline = Timeline(tmp_path / "timeline.txt")
    timeline.append("run", "clsdp benchmark --executor ray (commit abc; ray 2.61.0, 2 nodes, 4 CPUs, 0 GPUs)")
    with timeline.attempt("LiftBarrier/demos", "host:0a1b2c3d"):
        pass
    with pytest.raises(KeyboardInterrupt), timeline.attempt("LiftBarrier/clsdp/eval#1of2", "host:99aa88bb"):
        raise KeyboardInterrupt
    with pytest.raises(ValueError), timeline.attempt("LiftBarrier/clsdp/eval#2of2"):
        raise ValueError
    timeline.append("done", "LiftBarrier/clsdp/eval", 2.0, "host:0a1b2c3d")
    events = timeline.events()
    assert [(e.event, e.what, e.node) for e in events[1:]] == [
        ("start", "LiftBarrier/demos", "host:0a1b2c3d"), ("done", "LiftBarrier/demos", "host:0a1b2c3d"),
        ("start", "LiftBarrier/clsdp/eval#1of2", "host:99aa88bb"), ("interrupted", "LiftBarrier/clsdp/eval#1of2", "host:99aa88bb"),
        ("start", "LiftBarrier/clsdp/eval#2of2", None), ("failed", "LiftBarrier/clsdp/eval#2of2", None),
        ("done", "LiftBarrier/clsdp/eval", "host:0a1b2c3d")]
    assert events[0].what.endswith("0 GPUs)") and events[0].node is None
    measured = timeline.measured()
    assert set(measured) == {"LiftBarrier/demos", "LiftBarrier/clsdp/eval"}
    assert measured["LiftBarrier/clsdp/eval"] == pytest.approx(2.0, abs=0.2)
    assert re.fullmatch(r"\S+ done LiftBarrier/clsdp/eval 2\.0s node=host:0a1b2c3d",
                        timeline.path.read_text().splitlines()[-1])
    plan_lines = [line.split() for line in timeline.path.read_text().splitlines()[1:]]
    assert all(len(fields) >= 3 for fields in plan_lines)  # the cost tests' `stamp, event, label, *rest`


def test_the_smoke_plan_states_are_those_the_dag_reads(tmp_path: Path) -> None:
    """Units exist for the steps to do only: a finished cell adds none, and its report waits on the other cell."""
    config, _ = smoke(tmp_path)
    paths = BenchmarkPaths.of(config, tmp_path)
    fake_results(paths.results_file(TASK, JOINT), JOINT, [1_000_000, 1_000_001])
    plan = make_plan(config, paths)
    assert plan.status[f"{TASK}/{JOINT}/eval"].state == DONE and plan.status[f"{TASK}/demos"].state == TODO
    units = _units(plan, RayOptions())
    assert [u[0] for u in units] == [f"{TASK}/demos", f"{TASK}/dataset", f"{TASK}/{DEFAULT}/contextualizer",
                                     f"{TASK}/{DEFAULT}/action-expert", f"{TASK}/{DEFAULT}/eval", "report"]
    assert units[-1][3] == (f"{TASK}/{DEFAULT}/eval",)
    assert json.loads(paths.results_file(TASK, JOINT).read_text())["method"] == JOINT
