"""`clsdp benchmark`: the committed configs, the plan and its states, the cost model, bad input (no simulator runs)."""

from __future__ import annotations

import dataclasses
import json
import re
import statistics
from datetime import datetime
from pathlib import Path

import pytest

from clsdp.benchmark.checks import UNCHECKED_CONFIG
from clsdp.benchmark.commands import benchmark_command
from clsdp.benchmark.config import BenchmarkConfigError, check_config, load_config
from clsdp.benchmark.cost import CostModel, estimate_seconds
from clsdp.benchmark.plan import CONFLICT, DONE, NOT_NEEDED, TODO, make_plan
from clsdp.benchmark.runner import step_jobs, wave_threads, write_report
from clsdp.benchmark.steps import BenchmarkPaths, Step, geometry_methods
from clsdp.benchmark.timeline import Timeline
from clsdp.config import PRESETS, apply_overrides, to_dict
from clsdp.data.build import BuildConfig, build_dataset
from clsdp.data.store import DatasetStore
from clsdp.envs.registry import TASK_SPECS
from clsdp.evaluation.commands import report_command
from clsdp.evaluation.journal import EvalJournal, journal_path
from clsdp.evaluation.results import Episode, EvalResults, Parameters, save_results
from clsdp.methods import DEFAULT_METHOD, METHODS, configure
from clsdp.provenance import package_tree
from clsdp.runs.layout import CONFIG_FILE, DATASET_FINGERPRINT, checkpoint_path, stage_run_dir
from clsdp.seeds import EVAL_SEED_START, VAL_SEED_START
from clsdp.training.early_stop import STOP_RECORD
from helpers.demo_files import write_demo_file

REPO = Path(__file__).resolve().parents[2]
BENCHMARK_METHODS = [name for name, spec in METHODS.items() if not (spec.diagnostic or spec.ablation)]


def _expected_ids(config) -> list[str]:
    ids = []
    data = ("demos", "depth", "dataset") if geometry_methods(config) else ("demos", "dataset")
    for recipe in config.tasks:
        ids += [f"{recipe.task}/{kind}" for kind in data]
        for spec in config.method_specs():
            ids += [f"{recipe.task}/{spec.name}/{stage}" for stage in spec.stages] + [f"{recipe.task}/{spec.name}/eval"]
    return [*ids, "report"]


def test_the_cpu_benchmark_covers_every_task_and_method_with_the_scripts_liftbarrier_recipe() -> None:
    config = load_config("cpu")
    assert [r.task for r in config.tasks] == list(TASK_SPECS)
    assert [s.name for s in config.method_specs()] == BENCHMARK_METHODS
    assert (config.preset, config.camera_size, config.workers, config.seed) == ("cpu", 128, 2, 0)
    lift = config.recipe("LiftBarrier")
    assert (lift.demos, lift.image_size, lift.val_ratio, lift.eval_episodes, lift.horizon) == (100, 64, 0.1, 100, None)
    assert (lift.stage1.steps, lift.stage1.eval_every, lift.stage2.steps) == (2000, 250, 8000)
    assert lift.tuned and not any(r.tuned for r in config.tasks if r.task != "LiftBarrier")
    # The script relies on the preset's step counts and stage-2 cadence: the recipe spells the same numbers.
    preset = PRESETS["cpu"]()
    assert (preset.stage1.steps, preset.stage2.steps, preset.dims.image_size) == (2000, 8000, 64)
    assert lift.stage2.eval_every is None and lift.stage2.checkpoint_every is None


def test_liftbarriers_commands_are_the_scripts(tmp_path: Path) -> None:
    """Every flag the benchmark passes for LiftBarrier is the one scripts/liftbarrier_cpu.sh passes."""
    script = (REPO / "scripts" / "liftbarrier_cpu.sh").read_text()
    config = load_config("cpu").select(("LiftBarrier",))
    plan = make_plan(config, BenchmarkPaths.of(config, tmp_path))
    argv = {step.id: " ".join(job.argv) for step in plan.steps for job in step_jobs(step, plan.status[step.id], config, plan.paths)[:1]}
    assert "--num 100 --workers 2" in argv["LiftBarrier/demos"] and "--num 100 --workers 2" in script
    assert "--camera-height 128 --camera-width 128" in argv["LiftBarrier/demos"]
    assert "CAM=(--camera-height 128 --camera-width 128)" in script
    assert argv["LiftBarrier/dataset"].endswith("--image-size 64 --val-ratio 0.1")
    assert "--image-size 64 --val-ratio 0.1" in script
    stage1 = argv[f"LiftBarrier/{DEFAULT_METHOD}/contextualizer"]
    assert "--seed 0 --resume --steps 2000 --eval-every 250 --agent 0" in stage1 and "--override" not in stage1
    assert "contextualizer --eval-every 250" in script and "--seed 0 --resume" in script
    evaluation = argv[f"LiftBarrier/{DEFAULT_METHOD}/eval"]
    assert "--episodes 100 --workers 2 --camera-height 128 --camera-width 128" in evaluation
    assert evaluation.endswith("--video-episodes 0") and "--max-steps" not in evaluation
    assert re.search(r"--episodes 100 --workers 2 \\\n\s+\"\$\{CAM\[@\]\}\" --out \"\$file\" --video-episodes 0 2>&1", script)


def test_a_lone_last_wave_of_agent_trainings_gets_the_idle_cores(tmp_path: Path) -> None:
    assert wave_threads(3, 2) == [1, 1, 2] and wave_threads(4, 2) == [1] * 4 and wave_threads(1, 2) == [2]
    assert wave_threads(5, 4) == [1, 1, 1, 1, 4] and wave_threads(3, 1) == [1, 1, 1]
    config = load_config("cpu").select(("CameraAlignment",), ("clsdp", "dp"))
    plan = make_plan(config, BenchmarkPaths.of(config, tmp_path))
    threads = {step.id: [job.threads for job in step_jobs(step, plan.status[step.id], config, plan.paths)]
               for step in plan.steps if step.kind == "train"}
    assert threads == {"CameraAlignment/clsdp/contextualizer": [1, 1, 2], "CameraAlignment/clsdp/action-expert": [1, 1, 2],
                       "CameraAlignment/dp/action-expert": [2]}


def test_the_cpu_plan_on_an_empty_folder_lists_every_step_to_do(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = load_config("cpu")
    plan = make_plan(config, BenchmarkPaths.of(config, tmp_path))
    assert [s.id for s in plan.steps] == _expected_ids(config)
    assert geometry_methods(config), "the cpu benchmark's methods include geometry ones: a depth step per task"
    total = 6 * 3 + 6 * sum(len(s.stages) + 1 for s in config.method_specs()) + 1
    assert len(plan.steps) == total
    assert {plan.status[s.id].state for s in plan.steps} == {TODO}
    for step in plan.steps:
        if step.kind == "train":
            agents = (None,) if step.spec.centralized else tuple(range(TASK_SPECS[step.task].num_agents))
            assert step.agents == agents == plan.status[step.id].agents
        assert estimate_seconds(step, config, plan.paths) > 0
    benchmark_command(["--config", "cpu", "--plan", "--root", str(tmp_path)])
    out = capsys.readouterr().out
    for step in plan.steps:
        assert re.search(rf"^{re.escape(step.label)}\s+to do\s+\d+\.\d\d\s+-", out, re.M), step.label
    assert re.search(rf"^all\s+{total}\s+0\s+\d+\.\d\d\s+\d+\.\d\d\s+0\.00$", out, re.M)
    assert not any(tmp_path.iterdir()), "--plan writes nothing"


def _fake_checkpoint(run_dir: Path, step: int) -> Path:
    ckpt = checkpoint_path(run_dir, step)
    ckpt.mkdir(parents=True)
    (ckpt / CONFIG_FILE).write_text("{}")
    return ckpt


def _fake_results(path: Path, task: str, method: str, episodes: int, dataset_fingerprint: str | None = None,
                  trained_config: dict | None = None, seed_split: str = "eval") -> None:
    eps = tuple(Episode(seed=(VAL_SEED_START if seed_split == "val" else EVAL_SEED_START) + k, instruction="lift", success_once=k == 0, success_at_end=False, length=5,
                        success_original_once=k == 0, first_steps={"success": 3} if k == 0 else {})
                for k in range(episodes))
    save_results(EvalResults(task=task, num_agents=2, method=method, method_label=METHODS[method].label, preset="cpu",
                             encoder="e", checkpoint="runs", config={}, commit="c", instruction_split="heldout",
                             parameters=Parameters(deployment=1, training_only=0), episodes=eps,
                             seed_split=seed_split, dataset_fingerprint=dataset_fingerprint,
                             trained_config=trained_config), path)


def test_states_follow_the_outputs_and_a_finished_cell_needs_no_training(tmp_path: Path) -> None:
    """Smoke config: the default method's cell has results (its training is not needed even though its
    runs are gone); the centralized cell is half trained; a results file of the wrong size is a conflict."""
    config = load_config("smoke")
    paths = BenchmarkPaths.of(config, tmp_path)
    default, joint = (s for s in config.method_specs())
    assert default.name == DEFAULT_METHOD and joint.centralized and len(default.stages) == 2
    _fake_results(paths.results_file("LiftBarrier", default.name), "LiftBarrier", default.name, 1)
    _fake_checkpoint(stage_run_dir(paths.run_root("LiftBarrier", joint.name), joint, joint.policy_stage), 2)
    plan = make_plan(config, paths)
    state = {s.id: plan.status[s.id] for s in plan.steps}
    assert state[f"LiftBarrier/{default.name}/eval"].state == DONE
    assert state[f"LiftBarrier/{default.name}/eval"].detail == f"success 1/1 ({UNCHECKED_CONFIG})"
    assert {state[f"LiftBarrier/{default.name}/{stage}"].state for stage in default.stages} == {NOT_NEEDED}
    resumed = state[f"LiftBarrier/{joint.name}/{joint.policy_stage}"]
    assert (resumed.state, resumed.detail, resumed.left) == (TODO, "steps 2/4", 0.5)
    assert state["LiftBarrier/demos"].state == state["LiftBarrier/dataset"].state == TODO
    assert state["report"].state == TODO
    # The report made by hand with `clsdp report` quotes the command the benchmark's report step records.
    report_command(["--results", str(paths.results_dir), "--out", str(paths.report), "--allow-incomplete"])
    assert make_plan(config, paths).status["report"].state == DONE
    paths.report.with_suffix(".md").write_text("edited\n")
    assert make_plan(config, paths).status["report"].state == TODO

    # One agent of the default method's last stage finished, the other not: only the other is to do.
    paths.results_file("LiftBarrier", default.name).unlink()
    ae = Step("train", "LiftBarrier", default.name, default.policy_stage, (0, 1))
    _fake_checkpoint(stage_run_dir(paths.run_root("LiftBarrier", default.name), default, ae.stage, 0), 4)
    _fake_checkpoint(stage_run_dir(paths.run_root("LiftBarrier", default.name), default, default.stages[0], 1), 2)
    state = make_plan(config, paths).status
    assert (state[ae.id].state, state[ae.id].agents) == (TODO, (1,))
    first = state[f"LiftBarrier/{default.name}/{default.stages[0]}"]
    assert first.state == NOT_NEEDED, "agent 1's stage 1 is done; agent 0's is not needed (its stage 2 is done)"

    _fake_results(paths.results_file("LiftBarrier", joint.name), "LiftBarrier", joint.name, 3)
    plan = make_plan(config, paths)
    assert plan.status[f"LiftBarrier/{joint.name}/eval"].state == CONFLICT
    with pytest.raises(SystemExit, match=r"has 3 episodes, the recipe asks 1: delete it"):
        benchmark_command(["--config", "smoke", "--root", str(tmp_path)])


def test_a_run_its_stopping_rule_ended_is_finished(tmp_path: Path) -> None:
    """The smoke joint run's latest checkpoint, step 2 of 4: to resume, unless its config records that
    the stopping rule ended the run there."""
    config = load_config("smoke")
    paths = BenchmarkPaths.of(config, tmp_path)
    joint = next(s for s in config.method_specs() if s.centralized)
    ckpt = _fake_checkpoint(stage_run_dir(paths.run_root("LiftBarrier", joint.name), joint, joint.policy_stage), 2)
    step_id = f"LiftBarrier/{joint.name}/{joint.policy_stage}"
    assert make_plan(config, paths).status[step_id].state == TODO
    (ckpt / CONFIG_FILE).write_text(json.dumps({STOP_RECORD: {"stopped_at_step": 2}}))
    status = make_plan(config, paths).status[step_id]
    assert (status.state, status.detail) == (DONE, "steps 2/4 (stopped early)")


def test_an_evaluation_killed_midway_shows_its_journaled_episodes(tmp_path: Path) -> None:
    config = load_config("cpu").select(("LiftBarrier",))
    paths = BenchmarkPaths.of(config, tmp_path)
    journal = EvalJournal(journal_path(paths.results_file("LiftBarrier", DEFAULT_METHOD)),
                          {"config": {}, "code": package_tree()})
    journal.start(keep=True)
    for k in range(37):
        journal.append(Episode(seed=1_000_000 + k, instruction="lift", success_once=False, success_at_end=False,
                               length=5, success_original_once=False))
    status = make_plan(config, paths).status[f"LiftBarrier/{DEFAULT_METHOD}/eval"]
    assert (status.state, status.detail, status.left) == (TODO, "episodes 37/100 (resumes)", pytest.approx(0.63))
    EvalJournal(journal.path, {"config": {}, "code": "f" * 40}).start(keep=False)  # of another commit
    status = make_plan(config, paths).status[f"LiftBarrier/{DEFAULT_METHOD}/eval"]
    assert status.detail == "100 episodes (its journal is set aside: written by other code (package tree ffffffffffff))"


def test_a_cell_trained_on_other_demos_than_the_dataset_is_a_conflict(tmp_path: Path) -> None:
    """The task's dataset on disk has one fingerprint; a results file, or a checkpoint, that recorded
    another was trained on demos recorded before: a conflict naming both. Unrecorded ones pass."""
    config = load_config("smoke")
    paths = BenchmarkPaths.of(config, tmp_path)
    default, joint = (s for s in config.method_specs())
    h5 = write_demo_file(tmp_path / "fake_demos", steps=(20, 24))
    build_dataset(BuildConfig(demos=(h5,), out=paths.dataset("LiftBarrier"), image_size=32, val_ratio=0.0))
    current = DatasetStore.open(paths.dataset("LiftBarrier")).fingerprint
    results = paths.results_file("LiftBarrier", default.name)
    for recorded, state in ((None, DONE), (current, DONE), ("0000000000000000", CONFLICT)):
        _fake_results(results, "LiftBarrier", default.name, 1, dataset_fingerprint=recorded)
        status = make_plan(config, paths).status[f"LiftBarrier/{default.name}/eval"]
        assert status.state == state, recorded
    assert f"0000000000000000, but {paths.dataset('LiftBarrier')} is {current}" in status.detail
    assert status.detail.startswith(f"{results}: trained on dataset")
    run_dir = stage_run_dir(paths.run_root("LiftBarrier", joint.name), joint, joint.policy_stage)
    ckpt = _fake_checkpoint(run_dir, 2)
    assert make_plan(config, paths).status[f"LiftBarrier/{joint.name}/{joint.policy_stage}"].state == TODO
    (ckpt / CONFIG_FILE).write_text(json.dumps({DATASET_FINGERPRINT: "0000000000000000"}))
    status = make_plan(config, paths).status[f"LiftBarrier/{joint.name}/{joint.policy_stage}"]
    assert (status.state, status.detail.split(": trained")[0]) == (CONFLICT, str(run_dir))


def test_a_recipe_override_reaches_training_and_a_run_trained_otherwise_is_a_conflict(tmp_path: Path) -> None:
    smoke = load_config("smoke")
    override = "contextualizer.prior_random_shift=4"
    config = dataclasses.replace(smoke, tasks=(dataclasses.replace(smoke.tasks[0], overrides=(override,)),))
    paths = BenchmarkPaths.of(config, tmp_path)
    default = config.method_specs()[0]
    step_id = f"LiftBarrier/{default.name}/{default.stages[0]}"
    plan = make_plan(config, paths)
    step = next(s for s in plan.steps if s.id == step_id)
    argv = step_jobs(step, plan.status[step_id], config, plan.paths)[0].argv
    assert argv[argv.index("--override") + 1] == override
    ckpt = _fake_checkpoint(stage_run_dir(paths.run_root("LiftBarrier", default.name), default, step.stage, 0), 2)
    for shift, state in ((0, CONFLICT), (4, TODO)):
        trained = apply_overrides(PRESETS["cpu"](), [f"contextualizer.prior_random_shift={shift}"])
        (ckpt / CONFIG_FILE).write_text(json.dumps(to_dict(trained)))
        status = make_plan(config, paths).status[step_id]
        assert status.state == state, shift
        recorded = "contextualizer.prior_random_shift = 0 (the recipe: 4)"
        assert (recorded in status.detail) == (state == CONFLICT)


def test_a_run_or_results_file_trained_with_another_recipe_is_a_conflict_in_the_fields_it_reads(tmp_path: Path) -> None:
    """When the preset changes (here: stage 2's z from shifted frames), a CLS-DP action-expert trained
    before is stale and named with the field; its contextualizer, which does not read the field, is
    not; a results file recording the old training config is stale too; unrecorded ones pass."""
    config = load_config("smoke")
    paths = BenchmarkPaths.of(config, tmp_path)
    default = config.method_specs()[0]
    assert default.name == "clsdp"
    today = configure(PRESETS["cpu"](), default.name)
    before = apply_overrides(today, ["action_expert.latent_image_shift=0"])
    for stage, state in ((default.stages[0], TODO), (default.policy_stage, CONFLICT)):
        ckpt = _fake_checkpoint(stage_run_dir(paths.run_root("LiftBarrier", default.name), default, stage, 0), 1)
        (ckpt / CONFIG_FILE).write_text(json.dumps(to_dict(apply_overrides(before, ["stage1.steps=1", "stage2.steps=1"]))))
        status = make_plan(config, paths).status[f"LiftBarrier/{default.name}/{stage}"]
        assert status.state == state, stage
    assert "was trained with action_expert.latent_image_shift = 0 (the recipe: 4): delete the run" in status.detail
    results = paths.results_file("LiftBarrier", default.name)
    for trained, state in ((None, DONE), (today, DONE), (before, CONFLICT)):
        _fake_results(results, "LiftBarrier", default.name, 1, trained_config=trained and to_dict(trained))
        status = make_plan(config, paths).status[f"LiftBarrier/{default.name}/eval"]
        assert status.state == state, trained
        if state == DONE:
            assert status.detail == "success 1/1" + (f" ({UNCHECKED_CONFIG})" if trained is None else "")
    assert status.detail == (f"{results} was trained with action_expert.latent_image_shift = 0 (the recipe: 4): "
                             "delete it and the runs to train and evaluate again")
    _fake_results(results, "LiftBarrier", default.name, 1, trained_config={"action_expert": "x"})
    status = make_plan(config, paths).status[f"LiftBarrier/{default.name}/eval"]
    assert status.state == CONFLICT and status.detail.startswith(f"{results}: trained_config: ")


def test_an_unreadable_dataset_is_built_again_and_checks_no_fingerprint(tmp_path: Path) -> None:
    """A dataset folder that does not open (a killed build) is built again with --overwrite; a cell that
    recorded a fingerprint is no conflict then, as there is no dataset to compare it with."""
    config = load_config("smoke")
    paths = BenchmarkPaths.of(config, tmp_path)
    default = next(iter(config.method_specs()))
    paths.dataset("LiftBarrier").mkdir(parents=True)
    (paths.dataset("LiftBarrier") / ".zgroup").write_text('{"zarr_format": 2}')
    _fake_results(paths.results_file("LiftBarrier", default.name), "LiftBarrier", default.name, 1,
                  dataset_fingerprint="0000000000000000")
    plan = make_plan(config, paths)
    dataset = plan.status["LiftBarrier/dataset"]
    assert plan.status[f"LiftBarrier/{default.name}/eval"].state == DONE
    assert dataset.state == TODO and dataset.rebuild and dataset.detail.startswith("unreadable (")
    (job,) = step_jobs(next(s for s in plan.steps if s.id == "LiftBarrier/dataset"), dataset, config, paths)
    assert job.argv[-1] == "--overwrite"


def test_a_further_training_seed_shares_the_data_and_keeps_its_runs_and_results_apart(tmp_path: Path) -> None:
    """--training-seed 1: the config's demos and dataset, its own runs, logs, results and report; the
    config's finished cell does not make the seed's cell done."""
    config = load_config("smoke")
    default = next(iter(config.method_specs()))
    paths, seeded = BenchmarkPaths.of(config, tmp_path), BenchmarkPaths.of(config, tmp_path, training_seed=1)
    assert BenchmarkPaths.of(config, tmp_path, training_seed=config.seed) == paths
    assert (seeded.output_root, seeded.dataset("LiftBarrier")) == (paths.output_root, paths.dataset("LiftBarrier"))
    assert seeded.run_root("LiftBarrier", default.name) == paths.output_root / "runs" / "LiftBarrier" / f"{default.name}_seed1"
    assert seeded.results_dir == Path(f"{paths.results_dir}_seed1") and seeded.report == Path(f"{paths.report}_seed1")
    _fake_results(paths.results_file("LiftBarrier", default.name), "LiftBarrier", default.name, 1)
    seeded_config = dataclasses.replace(config, seed=1)
    plan = make_plan(seeded_config, seeded)
    step = next(s for s in plan.steps if s.id == f"LiftBarrier/{default.name}/{default.stages[0]}")
    assert plan.status[f"LiftBarrier/{default.name}/eval"].state == TODO
    (job, *_) = step_jobs(step, plan.status[step.id], seeded_config, seeded)
    argv = " ".join(job.argv)
    assert f"--out {seeded.run_root('LiftBarrier', default.name)} " in argv and "--seed 1 " in argv
    assert job.log.name.endswith("_seed1_agent0.log")
    _one_line_error(["--config", "smoke", "--root", str(tmp_path), "--training-seed", "1", "--readme", "README.md"],
                    r"--readme regenerates the benchmark's own results section; drop --training-seed")


def _one_line_error(argv: list[str], match: str) -> None:
    with pytest.raises(SystemExit) as info:
        benchmark_command(argv)
    message = str(info.value.code)
    assert message.startswith("clsdp benchmark: error: ") and "\n" not in message, message
    assert re.search(match, message), message


def test_bad_input_gives_one_error_line(tmp_path: Path) -> None:
    _one_line_error(["--tasks", "Bogus", "--plan"], r"unknown task 'Bogus'; choose one of: LiftBarrier")
    _one_line_error(["--methods", "bogus", "--plan"], r"unknown method 'bogus'")
    _one_line_error(["--config", "smoke", "--tasks", "TakePhoto", "--plan"], r"task 'TakePhoto' is not in benchmark 'smoke'")
    diagnostic = next(name for name, spec in METHODS.items() if spec.diagnostic)
    _one_line_error(["--methods", diagnostic, "--plan"], rf"method '{diagnostic}' is not in benchmark 'cpu'")
    _one_line_error(["--config", "nope", "--plan"], r"unknown benchmark config 'nope'; choose one of: cpu, smoke")
    broken = tmp_path / "broken.json"
    broken.write_text('{"name": "x",\n "preset": }')
    _one_line_error(["--config", str(broken), "--plan"], rf"{re.escape(str(broken))}: not valid JSON \(.*line 2")
    good = json.loads((REPO / "benchmarks" / "smoke.json").read_text())
    cases = {"unknown field": ({"tasks": [{**good["tasks"][0], "demo": 3}]}, r"tasks\[0\]: unknown field 'demo'"),
             "wrong type": ({"workers": "2"}, r"workers: expected int, got \"2\""),
             "bad task": ({"tasks": [{**good["tasks"][0], "task": "Lift"}]}, r"bad_task\.json: unknown task 'Lift'"),
             "small image": ({"tasks": [{**good["tasks"][0], "image_size": 32}]}, r"image_size: 32 is below the cpu preset's 64"),
             "diagnostic": ({"methods": [diagnostic]}, r"is a diagnostic"),
             "no validation": ({"tasks": [{**good["tasks"][0], "stage2": {"steps": 4}}]}, r"stage2\.eval_every: validation every 1000"),
             "bad override": ({"tasks": [{**good["tasks"][0], "overrides": ["contextualizer.bogus=1"]}]},
                              r"tasks\[0\]\.overrides\[0\]: override 'contextualizer\.bogus=1': no field 'bogus'"),
             "negative noise": ({"tasks": [{**good["tasks"][0], "demo_action_noise": -0.1}]},
                                r"tasks\[0\]\.demo_action_noise: must be >= 0"),
             "recipe override": ({"tasks": [{**good["tasks"][0], "overrides": ["stage2.steps=9"]}]},
                                 r"tasks\[0\]\.overrides\[0\]: 'stage2\.steps=9': set image size and training steps")}
    for name, (change, match) in cases.items():
        path = tmp_path / f"{name.replace(' ', '_')}.json"
        path.write_text(json.dumps({**good, **change}))
        _one_line_error(["--config", str(path), "--plan"], match)


def test_the_cost_model_is_the_liftbarrier_timelines() -> None:
    """The demo and dataset constants are docs/results/liftbarrier_cpu/timeline.txt's first run,
    divided as cost.py says."""
    lines = (REPO / "docs" / "results" / "liftbarrier_cpu" / "timeline.txt").read_text().splitlines()
    stamps = [datetime.strptime(line.split()[0], "%Y-%m-%dT%H:%M:%SZ") for line in lines]
    took = [(b - a).total_seconds() for a, b in zip(stamps, stamps[1:], strict=False)]
    demos, dataset = took[:2]
    frames = 100 * 114.66 * 2
    model = CostModel()
    expected = {"demo_agent_step": demos / frames, "dataset_agent_frame": dataset / frames}
    for name, value in expected.items():
        assert getattr(model, name) == pytest.approx(value, rel=0.01), name
    expert = json.loads((REPO / "docs" / "expert_report.json").read_text())["tasks"][0]
    assert (expert["task"], round(expert["mean_steps_successful"], 2)) == ("LiftBarrier", 114.66)


def test_the_stage1_cost_is_the_benchmarks_uninterrupted_contextualizer_attempts() -> None:
    """cost.py's stage-1 constant: the six-task benchmark's contextualizer attempts up to
    2026-12-21T00:00:00Z that were their step's only start and ended done, seconds over the recipe's
    steps x waves of agents (2 workers); their median."""
    config = load_config("cpu")
    starts: dict[str, int] = {}
    per_step = []
    for line in (REPO / "docs" / "results" / "benchmark_cpu" / "timeline.txt").read_text().splitlines():
        stamp, event, label, *rest = line.split()
        if not label.endswith("/clsdp/contextualizer") or stamp >= "2026-12-21T00:00:00Z":
            continue
        starts[label] = starts.get(label, 0) + (event == "start")
        if event == "done" and starts[label] == 1:
            task = label.split("/")[0]
            waves = -(-TASK_SPECS[task].num_agents // config.workers)
            per_step.append(float(rest[0].removesuffix("s")) / (config.recipe(task).stage1.steps * waves))
    assert len(per_step) == 3
    assert CostModel().stage1_step == pytest.approx(statistics.median(per_step), rel=0.01)


def test_the_stage2_cost_is_the_benchmarks_uninterrupted_per_agent_attempts_on_two_agent_tasks() -> None:
    """cost.py's per-agent stage-2 constant: the six-task benchmark's w/o CLS and CLS-DP stage-2
    trainings of two-agent tasks up to 2026-12-21T00:00:00Z that were their step's only start and
    ended done, seconds over the recipe's steps; their median."""
    config = load_config("cpu")
    starts: dict[str, int] = {}
    per_step = []
    for line in (REPO / "docs" / "results" / "benchmark_cpu" / "timeline.txt").read_text().splitlines():
        stamp, event, label, *rest = line.split()
        task, method, step = (label.split("/") + ["", ""])[:3]
        if method not in ("wo_cls", "clsdp") or step != "action-expert" or stamp >= "2026-12-21T00:00:00Z" \
                or TASK_SPECS[task].num_agents > config.workers:
            continue
        starts[label] = starts.get(label, 0) + (event == "start")
        if event == "done" and starts[label] == 1:
            per_step.append(float(rest[0].removesuffix("s")) / config.recipe(task).stage2.steps)
    assert len(per_step) == 5
    assert CostModel().stage2_step == pytest.approx(statistics.median(per_step), rel=0.01)


def test_the_joint_step_is_the_benchmarks_uninterrupted_dp_and_large_dp_attempts() -> None:
    """cost.py's joint constant: the six-task benchmark's DP and LargeDP trainings up to
    2026-12-21T00:00:00Z that were their step's only start and ended done, seconds over the recipe's
    steps x the method's step ratio; their median, whatever the task's agent count."""
    config, model = load_config("cpu"), CostModel()
    starts: dict[str, int] = {}
    per_step = []
    for line in (REPO / "docs" / "results" / "benchmark_cpu" / "timeline.txt").read_text().splitlines():
        stamp, event, label, *rest = line.split()
        task, method, step = (label.split("/") + ["", ""])[:3]
        if method not in ("dp", "large_dp") or step != "action-expert" or stamp >= "2026-12-21T00:00:00Z":
            continue
        starts[label] = starts.get(label, 0) + (event == "start")
        if event == "done" and starts[label] == 1:
            steps = config.recipe(task).stage2.steps
            per_step.append(float(rest[0].removesuffix("s")) / (steps * model.train_step_ratio.get(method, 1.0)))
    assert len(per_step) == 6
    assert model.joint_step == pytest.approx(statistics.median(per_step), rel=0.01)


def test_the_eval_cost_is_the_benchmark_cells_median_per_executed_agent_step() -> None:
    """cost.py's eval constant: the six-task benchmark's evaluations up to 2026-12-19T00:46:47Z (the
    last of each cell), seconds over the results file's summed episode lengths x agents. The median
    keeps it when a later run rewrites one cell's results file, or when a cell is withdrawn (the
    LiftBarrier Local GauDP-lite cell: docs/methods/gaudp_lite.md)."""
    results = REPO / "docs" / "results" / "benchmark_cpu"
    seconds: dict[str, float] = {}
    for line in (results / "timeline.txt").read_text().splitlines():
        stamp, event, label, *rest = line.split()
        if event == "done" and label.endswith("/eval") and stamp <= "2026-12-19T00:46:47Z":
            seconds[label.removesuffix("/eval")] = float(rest[0].removesuffix("s"))
    assert len(seconds) == 16
    per_step = []
    for cell, took in seconds.items():
        path = results / f"{cell.replace('/', '_')}.json"
        if path.is_file():
            data = json.loads(path.read_text())
            per_step.append(took / (sum(e["length"] for e in data["episodes"]) * data["num_agents"]))
    assert len(per_step) == 15
    assert CostModel().eval_agent_step == pytest.approx(statistics.median(per_step), rel=0.1)


def test_the_timeline_counts_every_ended_attempt(tmp_path: Path) -> None:
    timeline = Timeline(tmp_path / "timeline.txt")
    timeline.append("run", "clsdp benchmark --config cpu (commit abc)")
    for event, seconds in (("start", None), ("interrupted", 30.0), ("start", None), ("done", 12.5), ("start", None)):
        timeline.append(event, "LiftBarrier/demos", seconds)
    timeline.append("start", "LiftBarrier/dataset")
    timeline.append("failed", "LiftBarrier/dataset", 2.0)
    assert timeline.measured() == {"LiftBarrier/demos": 42.5, "LiftBarrier/dataset": 2.0}
    assert timeline.starts() == ["LiftBarrier/demos"] * 3 + ["LiftBarrier/dataset"]


def test_select_keeps_the_configs_order() -> None:
    config = load_config("cpu")
    picked = config.select(("TakePhoto", "LiftBarrier-rf"), tuple(reversed(BENCHMARK_METHODS[:2])))
    assert [r.task for r in picked.tasks] == ["LiftBarrier", "TakePhoto"]
    assert [s.name for s in picked.method_specs()] == BENCHMARK_METHODS[:2]
    assert dataclasses.replace(picked, tasks=config.tasks, methods=config.methods) == config


def test_a_benchmark_on_the_validation_seeds_evaluates_there_and_refuses_evaluation_seed_results(tmp_path: Path) -> None:
    data = json.loads((REPO / "benchmarks" / "smoke.json").read_text())
    path = tmp_path / "val.json"
    path.write_text(json.dumps({**data, "seed_split": "val"}))
    config = load_config(str(path))
    paths = BenchmarkPaths.of(config, tmp_path)
    plan = make_plan(config, paths)
    evaluation = next(s for s in plan.steps if s.id == f"LiftBarrier/{DEFAULT_METHOD}/eval")
    (job,) = step_jobs(evaluation, plan.status[evaluation.id], config, paths)
    assert "--seed-split val" in " ".join(job.argv)

    results = paths.results_file("LiftBarrier", DEFAULT_METHOD)
    _fake_results(results, "LiftBarrier", DEFAULT_METHOD, 1, seed_split="eval")
    status = make_plan(config, paths).status[evaluation.id]
    assert status.state == CONFLICT
    assert "was evaluated on the eval seeds, the benchmark asks the val seeds: delete it" in status.detail
    _fake_results(results, "LiftBarrier", DEFAULT_METHOD, 1, seed_split="val")
    assert make_plan(config, paths).status[evaluation.id].state == DONE


def test_a_benchmark_config_refuses_the_demo_seed_split(tmp_path: Path) -> None:
    data = json.loads((REPO / "benchmarks" / "smoke.json").read_text())
    path = tmp_path / "demo.json"
    path.write_text(json.dumps({**data, "seed_split": "demo"}))
    with pytest.raises(BenchmarkConfigError, match="seed_split: 'demo' is not 'eval' or 'val'"):
        load_config(str(path))


def _tuned_smoke(tmp_path: Path, tuning: list[dict], trial_change: dict | None = None) -> Path:
    """The smoke config with `tuning` on its task and one validation-seed trial file, `trial.json`."""
    good = json.loads((REPO / "benchmarks" / "smoke.json").read_text())
    trial = tmp_path / "trial.json"
    trial.write_text(json.dumps({**good, "name": "trial", "seed_split": "val", **(trial_change or {})}))
    path = tmp_path / "tuned.json"
    path.write_text(json.dumps({**good, "tasks": [{**good["tasks"][0], "tuning": tuning}]}))
    return path


def test_a_tuned_override_reaches_only_its_methods_training(tmp_path: Path) -> None:
    override = "contextualizer.prior_random_shift=4"
    path = _tuned_smoke(tmp_path, [{"method": "clsdp", "trials": [str(tmp_path / "trial.json")], "overrides": [override]},
                                   {"method": "dp", "trials": [str(tmp_path / "trial.json")]}])
    config = load_config(str(path))
    assert config.tasks[0].method_overrides("clsdp") == (override,) and config.tasks[0].method_overrides("dp") == ()
    plan = make_plan(config, BenchmarkPaths.of(config, tmp_path / "root"))
    argv = {step.id: step_jobs(step, plan.status[step.id], config, plan.paths)[0].argv for step in plan.steps
            if step.id in ("LiftBarrier/clsdp/contextualizer", "LiftBarrier/dp/action-expert")}
    assert argv["LiftBarrier/clsdp/contextualizer"][-2:] == ("--override", override)
    assert "--override" not in argv["LiftBarrier/dp/action-expert"]


def test_a_tuning_record_refuses_unequal_budgets_and_trials_off_the_validation_seeds(tmp_path: Path) -> None:
    trial = str(tmp_path / "trial.json")
    cases = {
        "unequal": ([{"method": "clsdp", "trials": [trial, trial]}, {"method": "dp", "trials": [trial]}], None,
                    r"tasks\[0\]\.tuning: unequal tuning budgets \(trials: clsdp 2, dp 1\)"),
        "missing method": ([{"method": "clsdp", "trials": [trial]}], None, r"unequal tuning budgets \(trials: clsdp 1, dp 0\)"),
        "foreign method": ([{"method": "wo_cls", "trials": [trial]}], None,
                           r"tuning\[0\]\.method: 'wo_cls' is not a method of this benchmark"),
        "evaluation seeds": ([{"method": "clsdp", "trials": [trial]}, {"method": "dp", "trials": [trial]}],
                             {"seed_split": "eval"}, r"tuning\[0\]\.trials\[0\]: .* is evaluated on the 'eval' seeds"),
        "untrained method": ([{"method": "clsdp", "trials": [trial]}, {"method": "dp", "trials": [trial]}],
                             {"methods": ["dp"]}, r"tuning\[0\]\.trials\[0\]: .* does not train 'clsdp'"),
        "bad override": ([{"method": "clsdp", "trials": [trial], "overrides": ["stage2.steps=3"]},
                          {"method": "dp", "trials": [trial]}], None, r"tuning\[0\]\.overrides\[0\]: 'stage2\.steps=3'"),
    }
    for tuning, trial_change, match in cases.values():
        path = _tuned_smoke(tmp_path, tuning, trial_change)
        _one_line_error(["--config", str(path), "--plan"], match)


def test_demos_with_dart_noise_are_recorded_with_it_and_others_are_a_conflict(tmp_path: Path) -> None:
    smoke = load_config("smoke")
    config = dataclasses.replace(smoke, tasks=(dataclasses.replace(smoke.tasks[0], demo_action_noise=0.01),))
    paths = BenchmarkPaths.of(config, tmp_path)
    plan = make_plan(config, paths)
    step = next(s for s in plan.steps if s.id == "LiftBarrier/demos")
    argv = step_jobs(step, plan.status[step.id], config, plan.paths)[0].argv
    assert argv[argv.index("--action-noise") + 1] == "0.01"
    clean = step_jobs(step, plan.status[step.id], smoke, BenchmarkPaths.of(smoke, tmp_path))[0].argv
    assert "--action-noise" not in clean
    task_dir = paths.demo_dir("LiftBarrier")
    task_dir.mkdir(parents=True)
    (task_dir / "manifest.json").write_text(json.dumps({"demo_seeds": [0, 1], "camera_hw": [32, 32]}))  # clean
    status = make_plan(config, paths).status["LiftBarrier/demos"]
    assert status.state == CONFLICT and "recorded with action noise 0.0, the recipe asks 0.01" in status.detail


def test_the_report_pools_the_further_trainings_it_names(tmp_path: Path) -> None:
    """`report_training_seeds`: the benchmark's report reads its own results and each further training's
    folder that exists (`--training-seed N` writes it), and pools a cell's trainings."""
    config = dataclasses.replace(load_config("smoke"), report_training_seeds=(1, 2))
    paths = BenchmarkPaths.of(config, tmp_path)
    assert paths.report_inputs == [paths.results_dir]  # seed 1 and 2 not made yet
    method = DEFAULT_METHOD
    _fake_results(paths.results_file("LiftBarrier", method), "LiftBarrier", method, 1, trained_config={"stage2": {"seed": 0}})
    further = BenchmarkPaths.of(config, tmp_path, training_seed=1)
    assert further.report_inputs == [further.results_dir] and further.results_dir.name.endswith("_seed1")
    _fake_results(further.results_file("LiftBarrier", method), "LiftBarrier", method, 1, trained_config={"stage2": {"seed": 1}})
    assert paths.report_inputs == [paths.results_dir, further.results_dir]
    assert make_plan(config, paths).status["report"].state == TODO
    write_report(paths)
    data = json.loads(paths.report.with_suffix(".json").read_text())
    cell = data["table_ii"][0]["cells"]["LiftBarrier"]
    assert cell["episodes"] == 2 and [t["training_seed"] for t in cell["trainings"]] == [0, 1]
    assert str(further.results_dir) in data["command"]
    assert make_plan(config, paths).status["report"].state == DONE


def test_report_training_seeds_must_be_other_seeds() -> None:
    config = load_config("smoke")
    for bad in ((0,), (1, 1), (-1,)):
        with pytest.raises(ValueError, match="report_training_seeds"):
            check_config(dataclasses.replace(config, report_training_seeds=bad))
