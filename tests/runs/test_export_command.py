"""`clsdp export`: the manifest takes the run's own records; options that contradict them are refused."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from clsdp.cli import main
from clsdp.data.store import DatasetStore
from clsdp.runs.layout import DEPLOYMENT_MANIFEST
from helpers.cli import FAST_TRAIN
from helpers.demo_files import build_fake_store


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(run root, store): a 1-step "w/o CLS" LiftBarrier run on a store of 12 x 16 demo cameras."""
    root = tmp_path_factory.mktemp("export")
    store = build_fake_store(root)
    main(["train", "action-expert", "--method", "wo_cls", "--steps", "1", *FAST_TRAIN, "--dataset", str(store),
          "--out", str(root / "run")])
    return root / "run", store


def _error(argv: list[str]) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(["export", *argv])
    message = str(exit_info.value.code)
    assert message.startswith("clsdp export: error: ") and "\n" not in message, message
    return message


def test_the_manifest_records_what_the_run_was_made_from(run: tuple[Path, Path], tmp_path: Path) -> None:
    root, store = run
    main(["export", "--checkpoint", str(root), "--out", str(tmp_path / "shipped")])
    manifest = json.loads((tmp_path / "shipped" / DEPLOYMENT_MANIFEST).read_text())
    assert (manifest["method"], manifest["num_agents"], manifest["camera_hw"]) == ("wo_cls", 2, [12, 16])
    assert manifest["task"] == "LiftBarrier-rf"
    assert manifest["dataset_fingerprint"] == DatasetStore.open(store).fingerprint


@pytest.mark.parametrize(("argv", "expected"), [
    (["--method", "clsdp"], "--method clsdp: the policies of"),
    (["--num-agents", "3"], "--num-agents 3: the policies of"),
    (["--camera-height", "128", "--camera-width", "128"], "128x128: the policies of"),
])
def test_an_option_that_contradicts_the_run_is_refused(run: tuple[Path, Path], tmp_path: Path, argv: list[str],
                                                       expected: str) -> None:
    message = _error(["--checkpoint", str(run[0]), *argv, "--out", str(tmp_path / "shipped")])
    assert expected in message and not (tmp_path / "shipped").exists()


def test_an_existing_folder_is_kept_unless_overwrite(run: tuple[Path, Path], tmp_path: Path) -> None:
    out = tmp_path / "shipped"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    assert f"{out} exists: --overwrite" in _error(["--checkpoint", str(run[0]), "--out", str(out)])
    assert (out / "mine.txt").read_text() == "keep"
    main(["export", "--checkpoint", str(run[0]), "--out", str(out), "--overwrite"])
    assert not (out / "mine.txt").exists() and (out / DEPLOYMENT_MANIFEST).is_file()
