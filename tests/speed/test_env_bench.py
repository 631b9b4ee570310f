"""`clsdp bench env` at a tiny size: every setup timed, the speed-ups are ratios of the medians, and the JSON
written with --out carries its command, config, commit and date."""

import json
from pathlib import Path

import pytest

from clsdp.provenance import git_commit
from clsdp.speed.commands import env_command
from clsdp.speed.env_step import SETUPS


def test_bench_env_writes_every_setup_with_its_provenance(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bench" / "LiftBarrier.json"
    env_command(["--task", "LiftBarrier", "--camera-size", "16", "--blocks", "2", "--steps-per-block", "1",
                 "--out", str(out), "--json"])
    result = json.loads(out.read_text())
    assert json.loads(capsys.readouterr().out) == result
    ms = result["median_ms_per_step"]
    assert set(ms) == set(SETUPS) and all(v > 0 for v in ms.values())
    assert result["speedup_fast_vs_stock"] == pytest.approx(ms["stock"] / ms["fast"])
    assert result["speedup_agent_cameras_vs_all"] == pytest.approx(ms["fast"] / ms["fast, agents' cameras"])
    assert (result["task"], result["cameras"], result["steps"], result["camera_size"]) == ("LiftBarrier", 3, 2, 16)
    assert result["commit"] == git_commit() and result["date"] and result["cpu"]
    assert result["config"]["out"] == str(out) and result["config"]["blocks"] == 2


REPO = Path(__file__).resolve().parents[2]
SPEED_PAGE = REPO / "docs" / "usage" / "speed-benchmarks.md"
"""The `clsdp bench` page: its tables must be the committed measurements."""


@pytest.mark.parametrize("task", ["LiftBarrier", "TakePhoto"])
def test_speed_page_env_step_row_is_the_committed_measurement(task: str) -> None:
    result = json.loads((REPO / "docs" / "results" / "bench_env" / f"{task}.json").read_text())
    ms = result["median_ms_per_step"]
    agents_cameras = ms["fast, agents' cameras"]
    row = (f"| {task} ({result['cameras']}) | {ms['fast']:.1f} | {ms['stock']:.1f} | "
           f"{result['speedup_fast_vs_stock']:.1f}x | {agents_cameras:.1f} | "
           f"{result['speedup_agent_cameras_vs_all']:.2f}x |")
    assert row in SPEED_PAGE.read_text(), f"{SPEED_PAGE.name}'s env-step row for {task} should read: {row}"
