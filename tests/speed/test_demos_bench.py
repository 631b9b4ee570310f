"""`clsdp bench demos` at a tiny size: one run per (workers, global camera) setup, its JSON with provenance."""

import json
from pathlib import Path

from clsdp.provenance import git_commit
from clsdp.speed.commands import demos_command

REPO = Path(__file__).resolve().parents[2]
SPEED_PAGE = REPO / "docs" / "usage" / "speed-benchmarks.md"
"""The `clsdp bench` page: its tables must be the committed measurements."""


def test_bench_demos_times_every_setup(tmp_path: Path) -> None:
    out = tmp_path / "demos.json"
    demos_command(["--num", "1", "--workers", "1", "--global-camera", "False", "True", "--camera-height", "16",
                   "--camera-width", "16", "--out", str(out), "--json"])
    result = json.loads(out.read_text())
    assert [(r["workers"], r["global_camera"]) for r in result["runs"]] == [(1, False), (1, True)]
    assert all(r["demos_per_minute"] > 0 for r in result["runs"])
    assert result["commit"] == git_commit() and result["camera_hw"] == [16, 16]


def test_speed_page_global_camera_figures_are_the_committed_measurement() -> None:
    runs = json.loads((REPO / "docs" / "results" / "bench_demos" / "LiftBarrier.json").read_text())["runs"]
    rate = {r["global_camera"]: r["demos_per_minute"] for r in runs if r["workers"] == 1}
    text = f"LiftBarrier {rate[False]:.1f} against {rate[True]:.1f} demos / minute with one\nworker, {rate[False] / rate[True]:.2f}x"
    assert text in SPEED_PAGE.read_text(), f"{SPEED_PAGE.name} should read: {text}"


def test_speed_page_worker_table_is_the_committed_measurement() -> None:
    runs = json.loads((REPO / "docs" / "results" / "bench_demos" / "LiftBarrier_workers.json").read_text())["runs"]
    assert [r["workers"] for r in runs] == [1, 2] and not any(r["global_camera"] for r in runs)
    table = "| workers | demos / minute |\n|---|---|\n" + "".join(
        f"| {r['workers']} | {r['demos_per_minute']:.1f} |\n" for r in runs)
    assert table in SPEED_PAGE.read_text(), f"{SPEED_PAGE.name}'s demo throughput table should read:\n{table}"
