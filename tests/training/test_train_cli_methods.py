"""`clsdp train action-expert --method ...` for the baselines: no stage 1, the right run folders."""

import json
from pathlib import Path

import pytest

from clsdp.runs.layout import latest_checkpoint
from clsdp.training.commands import train_command as run
from helpers.cli import FAST_TRAIN

COMMON = ["--synthetic", "--synthetic-samples", "4", "--steps", "1", *FAST_TRAIN]


@pytest.mark.parametrize(("method", "run_dir"), [("wo_cls", "agent0/action-expert"), ("dp", "joint/action-expert")])
def test_baselines_train_without_stage1(tmp_path: Path, method: str, run_dir: str) -> None:
    extra = ["--agent", "0"] if method == "wo_cls" else []
    run(["action-expert", "--method", method, *COMMON, *extra, "--out", str(tmp_path)])
    ckpt = latest_checkpoint(tmp_path / run_dir)
    assert ckpt is not None and json.loads((ckpt / "config.json").read_text())["method"] == method
    assert not (tmp_path / "agent0" / "contextualizer").exists()


def test_baselines_have_no_contextualizer_stage(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="no contextualizer stage"):
        run(["contextualizer", "--method", "dp", *COMMON, "--out", str(tmp_path)])
