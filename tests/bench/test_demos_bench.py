"""`clsdp bench demos` at a tiny size: one run per (workers, global camera) setup, its JSON with provenance."""

import json
from pathlib import Path

from clsdp.bench.commands import demos_command
from clsdp.provenance import git_commit


def test_bench_demos_times_every_setup(tmp_path: Path) -> None:
    out = tmp_path / "demos.json"
    demos_command(["--num", "1", "--workers", "1", "--global-camera", "False", "True", "--camera-height", "16",
                   "--camera-width", "16", "--out", str(out), "--json"])
    result = json.loads(out.read_text())
    assert [(r["workers"], r["global_camera"]) for r in result["runs"]] == [(1, False), (1, True)]
    assert all(r["demos_per_minute"] > 0 for r in result["runs"])
    assert result["commit"] == git_commit() and result["camera_hw"] == [16, 16]
