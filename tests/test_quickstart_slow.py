"""The README's main job end to end, shortened (slow: run with `pytest -m slow`)."""

from __future__ import annotations

import json

import pytest

from clsdp.quickstart import QuickstartArgs, quickstart


@pytest.mark.slow
def test_quickstart_runs_every_stage(tmp_path):
    outputs = quickstart(QuickstartArgs(out=tmp_path, demos=2, camera_size=64, stage1_steps=4, stage2_steps=4,
                                        eval_episodes=2, ddim_steps=2))
    results = json.loads(outputs["results"].read_text())
    assert [e["seed"] for e in results["episodes"]] == [1_000_000, 1_000_001]
    assert "Table II" in outputs["report"].read_text()
    assert any(outputs["video_dir"].glob("*.mp4"))
