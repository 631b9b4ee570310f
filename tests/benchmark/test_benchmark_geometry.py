"""`clsdp benchmark` with methods that train on geometry: the depth step, `--geometry` datasets and the
conflict with a plain store (no simulator runs; demo and depth files are stand-ins, the store is built
from tiny synthetic demo files)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
import zarr

from clsdp.benchmark.commands import benchmark_command
from clsdp.benchmark.config import BenchmarkConfig, load_config
from clsdp.benchmark.cost import STEP_COSTS, CostModel, estimate_seconds, expert_steps, step_costs
from clsdp.benchmark.plan import CONFLICT, DONE, NOT_NEEDED, TODO, Plan, make_plan
from clsdp.benchmark.runner import step_jobs
from clsdp.benchmark.steps import BenchmarkPaths, geometry_methods, needs_geometry
from clsdp.benchmark.summary import format_plan
from clsdp.data.build import BuildConfig, build_dataset
from clsdp.data.store import META_ATTR, geometry_keys
from clsdp.evaluation.results import Episode, EvalResults, Parameters, save_results
from clsdp.experts.demos import demo_path
from clsdp.methods import METHODS
from clsdp.methods.prior_cache import SHIFTED_VIEWS
from helpers.demo_files import write_demo_file

TASK = "LiftBarrier"
BENCHMARK = [spec for spec in METHODS.values() if not (spec.diagnostic or spec.ablation)]  # "methods": "all"
PLAIN = [spec.name for spec in BENCHMARK if not needs_geometry(spec)]
GEOMETRY = [spec.name for spec in BENCHMARK if needs_geometry(spec)]


def _smoke(methods: list[str]) -> BenchmarkConfig:
    """The smoke benchmark (LiftBarrier, 2 demos, 32 px cameras) with other methods."""
    return dataclasses.replace(load_config("smoke"), methods=tuple(methods))


def _commands(plan: Plan) -> dict[str, list[str]]:
    """Step id -> the `clsdp` argv of each of its jobs."""
    return {s.id: [" ".join(job.argv) for job in step_jobs(s, plan.status[s.id], plan.config, plan.paths)]
            for s in plan.steps}


def test_the_registry_has_geometry_and_plain_methods() -> None:
    assert GEOMETRY and PLAIN, "the tests below need both kinds"
    assert geometry_methods(load_config("cpu")) == GEOMETRY


def test_without_geometry_methods_the_plan_is_demos_then_a_plain_dataset(tmp_path: Path) -> None:
    config = load_config("cpu").select((TASK,), tuple(PLAIN))
    plan = make_plan(config, BenchmarkPaths.of(config, tmp_path))
    ids = [s.id for s in plan.steps]
    assert ids[:3] == [f"{TASK}/demos", f"{TASK}/dataset", f"{TASK}/{PLAIN[0]}/{METHODS[PLAIN[0]].stages[0]}"]
    assert not any(s.kind == "depth" for s in plan.steps)
    commands = _commands(plan)
    assert all("--geometry" not in c and "demos depth" not in c for cs in commands.values() for c in cs)
    (dataset,) = commands[f"{TASK}/dataset"]
    assert dataset.startswith(f"data build --demos {plan.paths.demo_dir(TASK)} --out {plan.paths.dataset(TASK)} ")
    assert "  geometry (" not in format_plan(plan)


def test_a_geometry_method_adds_the_depth_step_and_every_method_trains_on_the_geometry_store(tmp_path: Path) -> None:
    config = load_config("cpu").select((TASK,), (PLAIN[0], GEOMETRY[0]))
    paths = BenchmarkPaths.of(config, tmp_path)
    plan = make_plan(config, paths)
    assert [s.id for s in plan.steps][:3] == [f"{TASK}/demos", f"{TASK}/depth", f"{TASK}/dataset"]
    assert {plan.status[s.id].state for s in plan.steps} == {TODO}
    commands = _commands(plan)
    assert commands[f"{TASK}/depth"] == [f"demos depth --demos {paths.demo_dir(TASK)} --out {paths.depth_dir(TASK)} "
                                         "--workers 2"]
    assert paths.depth_dir(TASK) == tmp_path / "outputs" / "benchmark_cpu" / "demos_depth" / TASK
    (dataset,) = commands[f"{TASK}/dataset"]
    assert dataset == (f"data build --demos {paths.depth_dir(TASK)} --out {paths.dataset(TASK)} --geometry "
                       "--image-size 64 --val-ratio 0.1")
    trainings = [c for s in plan.steps if s.kind == "train" for c in commands[s.id]]
    assert {s.method for s in plan.steps if s.kind == "train"} == {PLAIN[0], GEOMETRY[0]}
    assert all(f"--dataset {paths.dataset(TASK)} " in c for c in trainings)
    assert sum("--geometry" in c for cs in commands.values() for c in cs) == 1
    step = next(s for s in plan.steps if s.kind == "depth")
    model = CostModel()
    assert model.depth_start < estimate_seconds(step, config, paths) < \
        estimate_seconds(plan.steps[0], config, paths) + model.depth_start
    text = format_plan(plan)
    assert f"{TASK}/depth" in text and f"geometry ({GEOMETRY[0]})" in text


def test_training_estimates_scale_the_baselines_by_the_measured_step_ratios(tmp_path: Path) -> None:
    """benchmarks/step_costs.json names registered methods only (ablations included: a config may name them); a centralized method's training is its
    ratio x DP's (the joint baseline), a per-agent one's its ratio x w/o CLS's (the per-agent baseline)."""
    ratios = step_costs().train_step_ratio
    measurable = tuple(name for name, spec in METHODS.items() if not spec.diagnostic)  # ablations too
    assert ratios and set(ratios) <= set(measurable), STEP_COSTS
    assert set(GEOMETRY) <= set(ratios), "every geometry method's step was measured"
    with pytest.raises(SystemExit, match=r"unknown benchmark config 'step_costs'; choose one of: cpu, smoke \("):
        benchmark_command(["--config", STEP_COSTS.stem, "--plan"])
    config = dataclasses.replace(load_config("cpu"), methods=measurable).select((TASK,))
    plan = make_plan(config, BenchmarkPaths.of(config, tmp_path))
    policy = {s.method: s for s in plan.steps if s.kind == "train" and s.stage == s.spec.policy_stage}
    unmeasured = CostModel(train_step_ratio={})
    for name, ratio in ratios.items():
        step = policy[name]
        assert estimate_seconds(step, config, plan.paths) == \
            pytest.approx(ratio * estimate_seconds(step, config, plan.paths, unmeasured)), name
    baselines = {spec.centralized: spec.name for spec in BENCHMARK if spec.name not in ratios and len(spec.stages) == 1}
    for name, ratio in ratios.items():
        baseline = policy[baselines[policy[name].spec.centralized]]
        assert estimate_seconds(policy[name], config, plan.paths) == \
            pytest.approx(ratio * estimate_seconds(baseline, config, plan.paths)), name


def test_a_policy_stage_whose_prior_reads_shifted_frames_adds_their_cache(tmp_path: Path) -> None:
    """CLS-DP's stage 2 (the cpu preset shifts z's frames) costs w/o CLS's plus, per wave of agents,
    the prior on SHIFTED_VIEWS - 1 more views of every frame; without the shift it costs w/o CLS's."""
    config = load_config("cpu").select((TASK,))
    paths = BenchmarkPaths.of(config, tmp_path)
    policy = {s.method: s for s in make_plan(config, paths).steps if s.kind == "train" and s.stage == s.spec.policy_stage}
    model, recipe = CostModel(), config.recipe(TASK)
    cache = (SHIFTED_VIEWS - 1) * recipe.demos * expert_steps(TASK, paths) * model.shifted_prior_frame_view
    assert cache > 0, "benchmarks/step_costs.json measures the shifted prior view"
    assert estimate_seconds(policy["clsdp"], config, paths) == \
        pytest.approx(estimate_seconds(policy["wo_cls"], config, paths) + cache)  # two agents: one wave
    plain = dataclasses.replace(config, tasks=(dataclasses.replace(recipe, overrides=("action_expert.latent_image_shift=0",)),))
    assert estimate_seconds(policy["clsdp"], plain, paths) == pytest.approx(estimate_seconds(policy["wo_cls"], plain, paths))


def _record_fake_demos(paths: BenchmarkPaths, seeds: tuple[int, ...] = (0, 1), camera: int = 32) -> None:
    """Stand-ins for `clsdp demos`: a manifest and an (empty) h5 + json per seed."""
    task_dir = paths.demo_dir(TASK)
    task_dir.mkdir(parents=True)
    for seed in seeds:
        demo_path(task_dir, seed).touch()
        demo_path(task_dir, seed).with_suffix(".json").write_text("{}")
    (task_dir / "manifest.json").write_text(json.dumps({"demo_seeds": list(seeds), "camera_hw": [camera, camera]}))


def _render_fake_depth(paths: BenchmarkPaths, seed: int, camera: int = 32) -> None:
    """A stand-in for one file of `clsdp demos depth` (its sidecar records the cameras)."""
    depth_dir = paths.depth_dir(TASK)
    depth_dir.mkdir(parents=True, exist_ok=True)
    demo_path(depth_dir, seed).touch()
    sidecar = {"env_info": {"env_kwargs": {"obs_mode": "rgb+depth", "sensor_configs": {"width": camera, "height": camera}}}}
    demo_path(depth_dir, seed).with_suffix(".json").write_text(json.dumps(sidecar))


def test_the_depth_step_is_complete_when_every_demo_has_its_depth_file(tmp_path: Path) -> None:
    config = _smoke([PLAIN[0], GEOMETRY[0]])
    paths = BenchmarkPaths.of(config, tmp_path)
    depth, demos = f"{TASK}/depth", f"{TASK}/demos"
    _record_fake_demos(paths)
    state = make_plan(config, paths).status
    assert (state[demos].state, state[depth].state, state[depth].detail, state[depth].left) == \
        (DONE, TODO, "0/2 demos with depth", 1.0)

    _render_fake_depth(paths, 0)
    demo_path(paths.depth_dir(TASK), 1).touch()  # an h5 without its json is not a finished file
    state = make_plan(config, paths).status
    assert (state[depth].state, state[depth].detail, state[depth].left) == (TODO, "1/2 demos with depth", 0.5)

    _render_fake_depth(paths, 1)
    state = make_plan(config, paths).status
    assert (state[depth].state, state[depth].detail) == (DONE, "2/2 demos with depth")
    assert state[f"{TASK}/dataset"].state == TODO

    # The demos are not needed once rendered: deleting them leaves the depth step complete.
    for path in paths.demo_dir(TASK).iterdir():
        path.unlink()
    state = make_plan(config, paths).status
    assert (state[demos].state, state[depth].state) == (NOT_NEEDED, DONE)


def test_depth_files_made_otherwise_are_conflicts(tmp_path: Path) -> None:
    config = _smoke([GEOMETRY[0]])
    paths = BenchmarkPaths.of(config, tmp_path)
    _record_fake_demos(paths)
    _render_fake_depth(paths, 0)
    _render_fake_depth(paths, 7)
    status = make_plan(config, paths).status[f"{TASK}/depth"]
    assert status.state == CONFLICT and "seed_0000007.h5, which is not a demo of" in status.detail

    demo_path(paths.depth_dir(TASK), 7).unlink()
    _render_fake_depth(paths, 1, camera=64)
    status = make_plan(config, paths).status[f"{TASK}/depth"]
    assert status.state == CONFLICT and "rendered with 64x64 cameras, the benchmark asks 32x32" in status.detail


def _plain_store(paths: BenchmarkPaths) -> Path:
    """A complete plain store of the smoke recipe (2 episodes from 32 x 32 cameras, 64 px, no validation)."""
    demo = write_demo_file(paths.output_root / "fake_demos", steps=(5, 7), image_hw=(32, 32))
    build_dataset(BuildConfig(demos=(demo,), out=paths.dataset(TASK), image_size=64, val_ratio=0.0))
    return paths.dataset(TASK)


def _add_fake_geometry(store: Path) -> None:
    """Mark a plain store as built with `--geometry` (placeholder arrays: only the plan reads it)."""
    root = zarr.open_group(str(store), mode="r+")
    meta = dict(root.attrs[META_ATTR])
    for key in geometry_keys(meta["num_agents"]):
        root.zeros(key, shape=(1,), dtype="f4")
    root.attrs[META_ATTR] = {**meta, "geometry": {"points": 512, "workspace": [[0, 0, 0], [1, 1, 1]]}}


def _write(config: BenchmarkConfig, folder: Path) -> str:
    """The config as a benchmark JSON file (for the CLI)."""
    data = json.loads((Path(__file__).resolve().parents[2] / "benchmarks" / "smoke.json").read_text())
    path = folder / "geometry.json"
    path.write_text(json.dumps({**data, "methods": list(config.methods or ())}))
    return str(path)


def _fake_results(path: Path, method: str) -> None:
    """A complete results file of the smoke recipe (1 episode) for `method`."""
    episode = Episode(seed=1_000_000, instruction="lift", success_once=True, success_at_end=True, length=5,
                      success_original_once=True, first_steps={"success": 3})
    save_results(EvalResults(task=TASK, num_agents=2, method=method, method_label=METHODS[method].label, preset="cpu",
                             encoder="e", checkpoint="runs", config={}, commit="c", instruction_split="heldout",
                             parameters=Parameters(deployment=1, training_only=0), episodes=(episode,)), path)


def test_a_plain_store_is_a_conflict_while_a_geometry_method_still_trains_on_it(tmp_path: Path) -> None:
    config = _smoke([PLAIN[0], GEOMETRY[0]])
    paths = BenchmarkPaths.of(config, tmp_path)
    store = _plain_store(paths)
    assert make_plan(_smoke([PLAIN[0]]), paths).status[f"{TASK}/dataset"].state == DONE, "a plain benchmark uses it"

    plan = make_plan(config, paths)
    status = plan.status[f"{TASK}/dataset"]
    assert status.state == CONFLICT
    assert status.detail == (f"{store} was built without --geometry, which {GEOMETRY[0]} trains on: delete it to "
                             f"build it again from {paths.depth_dir(TASK)} with --geometry")
    with pytest.raises(SystemExit, match=r"LiftBarrier/dataset: .* was built without --geometry"):
        benchmark_command(["--config", _write(config, tmp_path), "--root", str(tmp_path)])

    # Once the geometry method's cell has its results, only the plain method trains: the store serves it.
    results = paths.results_file(TASK, GEOMETRY[0])
    _fake_results(results, GEOMETRY[0])
    state = make_plan(config, paths).status
    assert (state[f"{TASK}/dataset"].state, state[f"{TASK}/depth"].state) == (DONE, NOT_NEEDED)

    results.unlink()
    _add_fake_geometry(store)
    state = make_plan(config, paths).status
    assert (state[f"{TASK}/dataset"].state, state[f"{TASK}/dataset"].detail) == (DONE, "2 episodes at 64 px, with geometry")
    assert state[f"{TASK}/depth"].state == state[f"{TASK}/demos"].state == NOT_NEEDED

