"""`build_dataset`: store contents, the validation split, normalizers, and atomic failure."""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch
import zarr

from clsdp.constants import ACTION, OBS_STATE, PRIV_FUTURE_STATES
from clsdp.data import build as build_module
from clsdp.data.build import BuildConfig, BuildError, build_dataset, split_episodes
from clsdp.data.demo_files import DemoFileError
from clsdp.data.store import DatasetStore, normalizer_path
from clsdp.normalizer import Normalizer
from helpers.demo_files import fake_pixel, fake_value, write_demo_file


def test_store_holds_first_T_observations_and_actions(build: Callable[..., Path], demo_h5: Path) -> None:
    store = DatasetStore.open(build())
    assert store.episode_ends.tolist() == [5, 12]
    assert store.qpos.shape == (12, 2, 9) and store.action.shape == (12, 2, 8)
    steps = [(e, t) for e, n in enumerate((5, 7)) for t in range(n)]
    for agent in range(2):
        assert store.qpos[:, agent, 0].tolist() == [fake_value(e, agent, t) for e, t in steps]
        assert store.action[:, agent, 0].tolist() == [-fake_value(e, agent, t) for e, t in steps]
        rgb = store.rgb(agent)[:]
        assert rgb.shape == (12, 3, 8, 8) and rgb.dtype == np.uint8  # conftest builds at 8
        assert rgb[:, :, 3, 5].tolist() == [[fake_pixel(e, agent, t)] * 3 for e, t in steps]
    assert store.instruction_id.tolist() == [0, 1]
    meta = store.meta
    assert (meta.env_id, meta.num_agents, meta.control_mode, meta.image_size) == (
        "LiftBarrier-rf",
        2,
        "pd_joint_pos",
        8,
    )
    assert meta.source_files == (str(demo_h5.resolve()),)
    assert [(e.seed, e.success, e.is_val) for e in meta.episodes] == [(100, True, False), (101, True, False)]
    assert meta.instructions == {0: "lift the barrier together, phrasing 0", 1: "lift the barrier together, phrasing 1"}


def test_split_is_by_episode_and_deterministic() -> None:
    first = split_episodes(50, 0.2, seed=3)
    assert first.sum() == 10 and np.array_equal(first, split_episodes(50, 0.2, seed=3))
    assert not np.array_equal(first, split_episodes(50, 0.2, seed=4))
    assert split_episodes(10, 0.01, seed=0).sum() == 1  # a positive ratio holds out at least one
    assert not split_episodes(10, 0.0, seed=0).any()
    with pytest.raises(BuildError, match="no training episode"):
        split_episodes(1, 0.5, seed=0)


def test_normalizers_are_fitted_on_training_episodes_only(build: Callable[..., Path]) -> None:
    path = build(val_ratio=0.5)
    store = DatasetStore.open(path)
    assert store.is_val.sum() == 1
    train = np.repeat(~store.is_val, np.diff(store.episode_ends, prepend=0))  # (ΣT,) bool
    agent1 = Normalizer.load(normalizer_path(path, "panda-1"))
    for key, values in [(ACTION, store.action[train, 1]), (OBS_STATE, store.qpos[train, 1])]:
        lo, hi = torch.from_numpy(values.min(0)), torch.from_numpy(values.max(0))
        assert torch.allclose(agent1.normalize(key, lo), -torch.ones_like(lo))
        assert torch.allclose(agent1.normalize(key, hi), torch.ones_like(hi))
    pooled = torch.from_numpy(store.qpos[train].reshape(-1, 9))
    assert torch.allclose(agent1.normalize(PRIV_FUTURE_STATES, pooled.min(0).values), -torch.ones(9))
    joint = Normalizer.load(normalizer_path(path, "joint"))
    assert joint.dims() == {ACTION: 16, OBS_STATE: 9}


def test_max_episodes_keeps_the_first_and_says_so(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    a = write_demo_file(tmp_path / "demos", "a", steps=(3, 4))
    b = write_demo_file(tmp_path / "demos", "b", steps=(5, 6), first_episode=2)
    cfg = BuildConfig(demos=(tmp_path / "demos",), out=tmp_path / "d.zarr", image_size=8, val_ratio=0, max_episodes=3)
    with caplog.at_level(logging.INFO):
        meta = build_dataset(cfg)
    assert [(Path(e.file), e.num_steps) for e in meta.episodes] == [
        (a.resolve(), 3),
        (a.resolve(), 4),
        (b.resolve(), 5),
    ]
    assert meta.max_episodes == 3 and "keeping the first 3 of 4 episodes" in caplog.text


def test_failed_episodes_are_kept_with_a_warning(
    build: Callable[..., Path], demo_h5: Path, caplog: pytest.LogCaptureFixture
) -> None:
    sidecar = demo_h5.with_suffix(".json")
    data = json.loads(sidecar.read_text())
    data["episodes"][1]["success"] = False
    sidecar.write_text(json.dumps(data))
    with caplog.at_level(logging.WARNING):
        path = build()
    assert "1 episode(s) did not succeed and are kept: demo.h5:traj_1" in caplog.text
    assert [e.success for e in DatasetStore.open(path).meta.episodes] == [True, False]


def _left_behind(folder: Path, before: set[Path]) -> set[Path]:
    return set(folder.iterdir()) - before


def test_bad_demo_writes_nothing(tmp_path: Path, bad_demo: tuple[Path, str]) -> None:
    h5, fragment = bad_demo
    before = set(tmp_path.iterdir())
    with pytest.raises(DemoFileError) as caught:
        build_dataset(BuildConfig(demos=(h5,), out=tmp_path / "d.zarr", image_size=8))
    assert fragment in str(caught.value)
    assert not _left_behind(tmp_path, before)


def test_damaged_chunk_found_mid_build_writes_nothing(tmp_path: Path, rot_demo: Path) -> None:
    before = set(tmp_path.iterdir())
    with pytest.raises(DemoFileError, match="corrupt"):
        build_dataset(BuildConfig(demos=(rot_demo,), out=tmp_path / "d.zarr", image_size=8, val_ratio=0))
    assert not _left_behind(tmp_path, before)


def test_interrupted_build_writes_nothing(tmp_path: Path, demo_h5: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def interrupt(frames: np.ndarray, size: int) -> np.ndarray:
        raise KeyboardInterrupt

    monkeypatch.setattr(build_module, "resize_frames", interrupt)
    before = set(tmp_path.iterdir())
    with pytest.raises(KeyboardInterrupt):
        build_dataset(BuildConfig(demos=(demo_h5,), out=tmp_path / "d.zarr", image_size=8, val_ratio=0))
    assert not _left_behind(tmp_path, before)


def test_mixed_tasks_are_refused(tmp_path: Path, demo_h5: Path) -> None:
    other = write_demo_file(tmp_path / "other", env_id="PlaceFood-rf")
    with pytest.raises(DemoFileError, match="build one dataset per task") as caught:
        build_dataset(BuildConfig(demos=(demo_h5, other), out=tmp_path / "d.zarr", image_size=8))
    assert str(caught.value).startswith(f"{other.resolve()}: holds PlaceFood-rf with 2 agents, but {demo_h5.resolve()}")
    assert not (tmp_path / "d.zarr").exists()


def test_conflicting_instruction_ids_are_refused(tmp_path: Path) -> None:
    a = write_demo_file(tmp_path, "a", steps=(3,), instructions=[(0, "lift it")])
    b = write_demo_file(tmp_path, "b", steps=(3,), instructions=[(0, "raise it")], first_episode=1)
    with pytest.raises(DemoFileError, match="instruction_id 0 is 'raise it' here but 'lift it'"):
        build_dataset(BuildConfig(demos=(a, b), out=tmp_path / "d.zarr", image_size=8, val_ratio=0))


def test_existing_output_needs_overwrite(build: Callable[..., Path]) -> None:
    path = build()
    with pytest.raises(BuildError, match="already exists"):
        build()
    build(overwrite=True, image_size=16)
    assert DatasetStore.open(path).meta.image_size == 16
    assert sorted(p.name for p in path.parent.iterdir() if p.name.startswith(".")) == []
    assert zarr.open_group(str(path), mode="r")["data/rgb/panda-0"].shape[-1] == 16


def test_overwrite_refuses_a_folder_that_is_not_a_dataset(tmp_path: Path, demo_h5: Path) -> None:
    precious = tmp_path / "results"
    (precious / "keep.txt").parent.mkdir()
    (precious / "keep.txt").write_text("x")
    with pytest.raises(BuildError, match="not a dataset built by"):
        build_dataset(BuildConfig(demos=(demo_h5,), out=precious, image_size=8, val_ratio=0, overwrite=True))
    assert [p.name for p in precious.iterdir()] == ["keep.txt"]


@pytest.mark.parametrize("field, value", [("image_size", 4), ("max_episodes", 0), ("val_ratio", 1.0), ("demos", ())])
def test_config_rejects_bad_values(tmp_path: Path, field: str, value: object) -> None:
    fields = dict(demos=(tmp_path,), out=tmp_path / "d.zarr")
    with pytest.raises(ValueError):
        BuildConfig(**{**fields, field: value})
