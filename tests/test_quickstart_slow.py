"""The README's main job end to end, shortened (slow: run with `pytest -m slow`)."""

from __future__ import annotations

import json

import pytest

from clsdp.cli import main
from clsdp.data.store import DatasetStore
from clsdp.quickstart import QuickstartArgs, quickstart, summary_lines
from clsdp.runs.checkpoints import read_checkpoint_config
from clsdp.runs.layout import latest_checkpoint, stage_run_dirs


@pytest.mark.slow
def test_quickstart_runs_every_stage(tmp_path):
    args = QuickstartArgs(out=tmp_path, demos=2, camera_size=64, stage1_steps=4, stage2_steps=4, eval_episodes=2,
                          ddim_steps=2, pretrained_episodes=1)
    outputs = quickstart(args)
    results = json.loads(outputs.results.read_text())
    assert [e["seed"] for e in results["episodes"]] == [1_000_000, 1_000_001]
    assert "Table II" in outputs.report.read_text()
    assert any(outputs.video_dir.glob("*.mp4"))
    shipped = json.loads(outputs.pretrained_results.read_text())  # the trained team in pretrained/
    assert shipped["method"] == "clsdp" and [e["seed"] for e in shipped["episodes"]] == [1_000_000]
    assert shipped["episodes"][0]["success_once"]
    summary = summary_lines(outputs, args)
    assert "1/1 held-out episodes succeed, 100% [21, 100] (Wilson 95%)" in summary[2]
    assert str(outputs.report) in summary[3] and str(outputs.pretrained_video_dir) in summary[4]


@pytest.mark.slow
def test_quickstart_image_size_reaches_training_and_evaluation(tmp_path, capsys):
    main(["quickstart", "--out", str(tmp_path), "--image-size", "96", "--demos", "2", "--camera-size", "96",
          "--stage1-steps", "2", "--stage2-steps", "2", "--eval-episodes", "1", "--ddim-steps", "2",
          "--pretrained-episodes", "0"])
    assert DatasetStore.open(tmp_path / "LiftBarrier.zarr").meta.image_size == 96
    runs = stage_run_dirs(tmp_path / "runs" / "LiftBarrier")
    assert len(runs) == 4  # 2 agents x (contextualizer, action-expert)
    assert {read_checkpoint_config(latest_checkpoint(run))[0].dims.image_size for run in runs} == {96}
    record = json.loads((tmp_path / "results" / "LiftBarrier_clsdp.json").read_text())
    assert record["trained_config"]["action_expert"]["dims"]["image_size"] == 96  # the policies evaluated
    printed = capsys.readouterr().out.splitlines()
    assert len(printed) == 6, printed  # the opening line and the summary
    assert "at 96 px" in printed[2] and "/1 held-out episodes succeed" in printed[2]
