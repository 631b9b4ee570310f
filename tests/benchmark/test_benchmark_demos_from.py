"""`demos_from`: a recipe variant reads another benchmark's demos, read-only, and never records into them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from clsdp.benchmark.commands import benchmark_command
from clsdp.benchmark.config import BenchmarkConfigError, load_config
from clsdp.benchmark.plan import CONFLICT, DONE, TODO, make_plan
from clsdp.benchmark.steps import BenchmarkPaths
from clsdp.experts.demos import demo_path

REPO = Path(__file__).resolve().parents[2]


def _variant(tmp_path: Path, **change: object) -> Path:
    """The smoke benchmark at another image size, in its own folders, on the smoke benchmark's demos."""
    data = json.loads((REPO / "benchmarks" / "smoke.json").read_text())
    data.update({"name": "variant", "output_root": "outputs/variant", "results_dir": "outputs/variant/results",
                 "report": "outputs/variant/report", "demos_from": "smoke", **change})
    data["tasks"][0]["image_size"] = 96
    path = tmp_path / "variant.json"
    path.write_text(json.dumps(data))
    return path


def _record_fake_demos(task_dir: Path, seeds: tuple[int, ...], camera: int) -> None:
    """Stand-ins for `clsdp demos`: a manifest and an (empty) h5 + json per seed."""
    task_dir.mkdir(parents=True)
    for seed in seeds:
        demo_path(task_dir, seed).touch()
        demo_path(task_dir, seed).with_suffix(".json").write_text("{}")
    (task_dir / "manifest.json").write_text(json.dumps({"demo_seeds": list(seeds), "camera_hw": [camera, camera]}))


def test_a_variant_reads_the_source_benchmarks_demos_and_keeps_its_own_data_and_runs(tmp_path: Path) -> None:
    config = load_config(str(_variant(tmp_path)))
    source = load_config("smoke")
    task = config.tasks[0].task
    paths = BenchmarkPaths.of(config, tmp_path)
    assert paths.demo_dir(task) == BenchmarkPaths.of(source, tmp_path).demo_dir(task)
    assert paths.dataset(task) == tmp_path / "outputs" / "variant" / "data" / f"{task}.zarr"
    assert paths.run_root(task, "dp").is_relative_to(tmp_path / "outputs" / "variant")

    plan = make_plan(config, paths)
    demos = plan.status[f"{task}/demos"]
    assert demos.state == CONFLICT and "come from benchmark 'smoke'" in demos.detail
    assert f"clsdp benchmark --config smoke --tasks {task}" in demos.detail

    _record_fake_demos(paths.demo_dir(task), seeds=(0, 1), camera=source.camera_size)
    plan = make_plan(config, paths)
    assert plan.status[f"{task}/demos"].state == DONE
    assert plan.status[f"{task}/dataset"].state == TODO  # built here, at the variant's 96 px


def test_a_variant_asking_another_demo_count_is_a_conflict_that_does_not_say_delete(tmp_path: Path) -> None:
    config = load_config(str(_variant(tmp_path)))
    task = config.tasks[0].task
    paths = BenchmarkPaths.of(config, tmp_path)
    _record_fake_demos(paths.demo_dir(task), seeds=(0, 1, 2), camera=config.camera_size)
    status = make_plan(config, paths).status[f"{task}/demos"]
    assert status.state == CONFLICT and "read-only here" in status.detail and "delete" not in status.detail


def test_the_run_refuses_incomplete_borrowed_demos_and_records_nothing(tmp_path: Path) -> None:
    variant = _variant(tmp_path)
    with pytest.raises(SystemExit, match=r"demos: the demos come from benchmark 'smoke'"):
        benchmark_command(["--config", str(variant), "--root", str(tmp_path)])
    assert not (tmp_path / "outputs" / "benchmark_smoke").exists()


def test_demos_from_an_unknown_benchmark_or_other_cameras_is_refused(tmp_path: Path) -> None:
    with pytest.raises(BenchmarkConfigError, match=r"variant\.json: unknown benchmark config 'nope'"):
        load_config(str(_variant(tmp_path, demos_from="nope")))
    with pytest.raises(BenchmarkConfigError, match=r"demos_from: benchmark 'smoke' records 32x32 cameras, this one asks 64"):
        load_config(str(_variant(tmp_path, camera_size=64)))


@pytest.mark.parametrize("variant", sorted((REPO / "benchmarks" / "variants").glob("*.json")), ids=lambda p: p.stem)
def test_every_committed_variant_borrows_the_cpu_demos_it_can_use(variant: Path) -> None:
    """A variant reads the cpu benchmark's demos, unless it changes how they are recorded (DART noise):
    then it records its own, in its own folders."""
    config = load_config(str(variant))
    cpu = load_config("cpu")
    assert config.output_root != cpu.output_root and config.results_dir != cpu.results_dir
    for recipe in config.tasks:
        own_demos = recipe.demo_action_noise != cpu.recipe(recipe.task).demo_action_noise
        assert (config.demos_from == "") == own_demos, "borrow the cpu demos unless the demo recipe differs"
        if not own_demos:
            assert recipe.demos == cpu.recipe(recipe.task).demos, "a variant reads the cpu demos: ask their number"
        assert recipe != cpu.recipe(recipe.task), "a variant changes something of the recipe"
