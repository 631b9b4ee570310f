"""`clsdp bench rollout` at a tiny size: both settings timed on the same episode, the renders counted,
the speed-up the ratio of the medians, and the JSON written with --out carries its provenance."""

import json
from pathlib import Path

import pytest

from clsdp.provenance import git_commit
from clsdp.speed.commands import rollout_command


def test_bench_rollout_times_both_settings_on_the_same_episode(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bench" / "rollout.json"
    rollout_command(["--task", "LiftBarrier", "--method", "wo_cls", "--camera-size", "16", "--steps", "12",
                     "--repeats", "1", "--sampler-steps", "2", "--out", str(out), "--json"])
    result = json.loads(out.read_text())
    assert json.loads(capsys.readouterr().out) == result
    ms = result["median_ms_per_step"]
    assert set(ms) == {"every step", "read steps only"} and all(v > 0 for v in ms.values())
    assert result["speedup_read_steps_only"] == pytest.approx(ms["every step"] / ms["read steps only"])
    # the cpu preset's history 3 and 6 executed actions: 3 of every 6 steps are read
    assert result["rendered_steps"] == {"every step": 12, "read steps only": 6}
    assert result["same_episode"] is True
    phases = result["phase_ms_per_step"]
    assert set(phases) == {"policy", "reset", "physics", "success checks", "observation", "reward", "rest"}
    assert all(v > 0 for k, v in phases.items() if k != "rest")
    assert sum(phases.values()) == pytest.approx(ms["read steps only"])  # one repeat: its median is its mean
    assert result["commit"] == git_commit() and result["config"]["out"] == str(out)


REPO = Path(__file__).resolve().parents[2]
SPEED_PAGE = REPO / "docs" / "usage" / "speed-benchmarks.md"
"""The `clsdp bench` page: its tables must be the committed measurements."""


@pytest.mark.parametrize("method", ["wo_cls", "large_dp"])
def test_speed_page_rollout_row_is_the_committed_measurement(method: str) -> None:
    result = json.loads((REPO / "docs" / "results" / "bench_rollout" / f"TakePhoto_{method}.json").read_text())
    ms = result["median_ms_per_step"]
    row = (f"| {result['task']}, {method} | {result['rendered_steps']['read steps only']} of {result['steps']} | "
           f"{ms['every step']:.1f} | {ms['read steps only']:.1f} | {result['speedup_read_steps_only']:.2f}x |")
    assert result["same_episode"] is True
    assert row in SPEED_PAGE.read_text(), f"{SPEED_PAGE.name}'s rollout row for {method} should read: {row}"
