"""`clsdp train` on bad data or arguments: one clear line naming the file or field, nothing written."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from clsdp.cli import main
from clsdp.data.store import normalizer_path
from helpers.cli import FAST_TRAIN, train_error
from helpers.demo_files import build_fake_store

FAST = ["--method", "wo_cls", "--agent", "0", "--steps", "1", *FAST_TRAIN]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_fake_store(tmp_path_factory.mktemp("train_errors"))


def _broken(dataset: Path, tmp_path: Path, remove: str) -> Path:
    copy = tmp_path / "broken.zarr"
    shutil.copytree(dataset, copy)
    target = copy / remove
    shutil.rmtree(target) if target.is_dir() else target.unlink()
    return copy


def test_the_fixture_dataset_trains(dataset: Path, tmp_path: Path) -> None:
    main(["train", "action-expert", *FAST, "--dataset", str(dataset), "--out", str(tmp_path / "run")])
    assert (tmp_path / "run" / "agent0" / "action-expert" / "checkpoints" / "step_00000001").is_dir()


def test_a_folder_that_holds_a_run_needs_resume_or_overwrite(dataset: Path, tmp_path: Path) -> None:
    """A 1-step run into a 2-step run's folder kept the old step 2 (the one deployed) and logged steps 1, 2, 1."""
    run, stage = tmp_path / "run", tmp_path / "run" / "agent0" / "action-expert"
    argv = ["train", "action-expert", *FAST, "--dataset", str(dataset), "--out", str(run)]
    main([*argv, "--steps", "2"])
    message = train_error(argv)
    assert f"{stage} holds a run: --resume to continue it, or --overwrite" in message
    assert (stage / "checkpoints" / "step_00000002").is_dir()  # refused: nothing touched
    main([*argv, "--overwrite"])
    assert sorted(p.name for p in (stage / "checkpoints").iterdir()) == ["step_00000001"]
    assert {json.loads(line)["step"] for line in (stage / "metrics.jsonl").read_text().splitlines()} == {1}
    assert "give one" in train_error([*argv, "--overwrite", "--resume"])


def test_an_out_that_is_a_file_is_named(dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.write_text("not a folder")
    message = train_error(["train", "action-expert", *FAST, "--dataset", str(dataset), "--out", str(out)])
    assert f"--out {out}: {out} is a file, not a folder" in message and out.read_text() == "not a folder"


@pytest.mark.parametrize("array", ["data/qpos", "data/action", "data/rgb/panda-0"])
def test_a_missing_array_is_named(dataset: Path, tmp_path: Path, array: str) -> None:
    broken = _broken(dataset, tmp_path, array)
    message = train_error(["train", "action-expert", *FAST, "--dataset", str(broken), "--out", str(tmp_path / "run")])
    assert f"array {array} is missing" in message and str(broken) in message
    assert not (tmp_path / "run").exists()


def test_a_missing_normalizer_is_named(dataset: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy.zarr"
    shutil.copytree(dataset, copy)
    normalizer = normalizer_path(copy, "panda-0")
    normalizer.unlink()
    message = train_error(["train", "action-expert", *FAST, "--dataset", str(copy), "--out", str(tmp_path / "run")])
    assert str(normalizer) in message and "normalizer missing" in message
    assert not (tmp_path / "run").exists()


def test_a_bad_step_count_names_the_field(dataset: Path, tmp_path: Path) -> None:
    argv = ["train", "action-expert", *FAST, "--steps", "-5", "--dataset", str(dataset), "--out", str(tmp_path / "run")]
    assert "TrainConfig.steps must be > 0, got -5" in train_error(argv)
    assert not (tmp_path / "run").exists()


def test_a_missing_dataset_folder_is_named(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.zarr"
    message = train_error(["train", "action-expert", *FAST, "--dataset", str(missing), "--out", str(tmp_path / "run")])
    assert f"--dataset {missing}: no such folder" in message
    assert not (tmp_path / "run").exists()


def test_a_stage_the_method_lacks_is_refused(tmp_path: Path) -> None:
    message = train_error(["train", "contextualizer", "--method", "wo_cls", "--synthetic", "--out", str(tmp_path / "run")])
    assert "'wo_cls' has no contextualizer stage" in message
