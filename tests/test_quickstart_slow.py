"""The README's main job end to end, shortened (slow: run with `pytest -m slow`)."""

from __future__ import annotations

import json

import pytest

from clsdp.quickstart import QuickstartArgs, quickstart


@pytest.mark.slow
def test_quickstart_runs_every_stage(tmp_path):
    outputs = quickstart(QuickstartArgs(out=tmp_path, demos=2, camera_size=64, stage1_steps=4, stage2_steps=4,
                                        eval_episodes=2, ddim_steps=2, pretrained_episodes=1))
    results = json.loads(outputs["results"].read_text())
    assert [e["seed"] for e in results["episodes"]] == [1_000_000, 1_000_001]
    assert "Table II" in outputs["report"].read_text()
    assert any(outputs["video_dir"].glob("*.mp4"))
    shipped = json.loads(outputs["pretrained_results"].read_text())  # the trained team in pretrained/
    assert shipped["method"] == "clsdp" and [e["seed"] for e in shipped["episodes"]] == [1_000_000]
    assert shipped["episodes"][0]["success_once"]
