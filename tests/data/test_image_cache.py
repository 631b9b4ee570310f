"""Training's in-RAM image copy (`TrainConfig.cache_images`): the same samples as lazy reads, only for
the training split, switched on by the cpu preset, and timed side by side by `clsdp bench data`."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
import torch

from clsdp.config import CADENCE_FIELDS, PRESETS
from clsdp.config.dims import TaskDims
from clsdp.constants import OBS_IMAGE
from clsdp.data.build import BuildConfig, build_dataset
from clsdp.data.windows import RecordedWindows
from clsdp.methods.spec import DataView
from clsdp.provenance import git_commit
from clsdp.speed.commands import data_command
from clsdp.speed.data_loading import bench_data_loading
from helpers.demo_files import write_demo_file

DIMS = TaskDims(num_agents=2, history=2, horizon=4, n_action_steps=2, image_size=8)


@pytest.mark.parametrize("view", [DataView.OWN, DataView.JOINT])
def test_cached_training_windows_equal_lazy_ones_copy_only_training_frames_and_validation_stays_lazy(
    build: Callable[..., Path], view: DataView
) -> None:
    path = build(val_ratio=0.5, split_seed=7)
    lazy, cached = (RecordedWindows(path, DIMS, cache_train_images=c) for c in (False, True))
    train_lazy, train_cached = view.open(lazy, 0, "train")[0], view.open(cached, 0, "train")[0]
    assert train_lazy.cached_image_bytes == 0
    agents = 1 if view is DataView.OWN else 2
    frames = len(train_cached)  # one sample per training frame: only the training split is copied
    assert frames < len(train_cached.store.qpos)
    assert train_cached.cached_image_bytes == agents * frames * 3 * 8 * 8
    for i in range(len(train_lazy)):
        assert torch.equal(train_lazy[i][OBS_IMAGE], train_cached[i][OBS_IMAGE])
    assert view.open(cached, 0, "val")[0].cached_image_bytes == 0


def test_the_cpu_preset_caches_images_and_a_resumed_run_may_change_that() -> None:
    assert PRESETS["cpu"]().stage1.cache_images and PRESETS["cpu"]().stage2.cache_images
    assert not PRESETS["paper"]().stage1.cache_images and not PRESETS["paper"]().stage2.cache_images
    assert "cache_images" in CADENCE_FIELDS  # how a run reads its data, not what a step does


def test_bench_data_times_both_reads_of_one_store(build: Callable[..., Path]) -> None:
    result = bench_data_loading(build(), DataView.JOINT, batch_size=2, batches=2, rounds=1)
    assert result["samples"] == 12 and result["batch_size"] == 2
    assert result["lazy_ms_per_batch"] > 0 and result["cached_ms_per_batch"] > 0
    assert result["lazy_over_cached"] == pytest.approx(result["lazy_ms_per_batch"] / result["cached_ms_per_batch"])
    assert result["cache_mib"] * 2**20 == 2 * 12 * 3 * 8 * 8
    assert [len(v) for v in result["rounds_ms"].values()] == [1, 1]


def test_bench_data_command_writes_its_measurement_with_provenance(build: Callable[..., Path], tmp_path: Path,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bench.json"
    data_command(["--store", str(build()), "--batch-size", "2", "--batches", "2", "--rounds", "1", "--json",
                  "--out", str(out)])
    result = json.loads(out.read_text())
    assert json.loads(capsys.readouterr().out) == result
    assert result["samples"] == 12 and result["commit"] == git_commit() and result["config"]["batches"] == 2


def test_bench_data_names_a_missing_store(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no_store.zarr: no such folder"):
        bench_data_loading(tmp_path / "no_store.zarr")


def test_a_split_of_scattered_episodes_is_copied_run_by_run(tmp_path: Path) -> None:
    demos = write_demo_file(tmp_path / "demos", steps=(3, 4, 5, 6, 7))
    path = tmp_path / "dataset.zarr"
    build_dataset(BuildConfig(demos=(demos,), out=path, image_size=8, val_ratio=0.4, split_seed=3))
    lazy, cached = (RecordedWindows(path, DIMS, cache_train_images=c) for c in (False, True))
    plain, train = DataView.OWN.open(lazy, 1, "train")[0], DataView.OWN.open(cached, 1, "train")[0]
    assert all(torch.equal(plain[i][OBS_IMAGE], train[i][OBS_IMAGE]) for i in range(len(plain)))
    assert train.cached_image_bytes == len(train) * 3 * 8 * 8
    assert train.episodes == [1, 2, 4]  # two runs, the first not at the store's start
