"""`clsdp data build` refuses one (task, seed) recorded twice, before anything is written."""

from __future__ import annotations

from pathlib import Path

import pytest

from clsdp.cli import main
from clsdp.data.build import BuildConfig, BuildError, build_dataset
from helpers.demo_files import write_demo_file


def _same_seed_in_two_folders(tmp_path: Path) -> tuple[Path, Path]:
    """Two demo folders whose files both hold seeds 100 and 101 (e.g. one run copied twice)."""
    return write_demo_file(tmp_path / "run_a"), write_demo_file(tmp_path / "run_b")


def test_duplicate_seed_is_refused_naming_task_seed_and_both_files(tmp_path: Path) -> None:
    a, b = _same_seed_in_two_folders(tmp_path)
    cfg = BuildConfig(demos=(a.parent, b.parent), out=tmp_path / "d.zarr", image_size=8, val_ratio=0.5)
    with pytest.raises(BuildError) as caught:
        build_dataset(cfg)
    message = str(caught.value)
    assert "LiftBarrier-rf seed 100 is recorded twice" in message
    assert str(a.resolve()) in message and str(b.resolve()) in message
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run_a", "run_b"]  # nothing written, not even staging


def test_duplicate_seed_inside_one_file_is_refused(tmp_path: Path) -> None:
    h5 = write_demo_file(tmp_path / "demos", steps=(3, 4))
    sidecar = h5.with_suffix(".json")
    sidecar.write_text(sidecar.read_text().replace('"episode_seed": 101', '"episode_seed": 100'))
    with pytest.raises(BuildError, match=r"seed 100 is recorded twice, in .*demo.h5 \(traj_0\) and .*demo.h5 \(traj_1\)"):
        build_dataset(BuildConfig(demos=(h5,), out=tmp_path / "d.zarr", image_size=8, val_ratio=0))
    assert not (tmp_path / "d.zarr").exists()


def test_build_command_prints_one_error_line_and_exits_non_zero(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a, b = _same_seed_in_two_folders(tmp_path)
    out = tmp_path / "d.zarr"
    with pytest.raises(SystemExit) as caught:
        main(["data", "build", "--demos", str(a.parent), str(b.parent), "--out", str(out), "--image-size", "8"])
    assert caught.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("clsdp data build: error: LiftBarrier-rf seed 100 is recorded twice")
    assert len(err.splitlines()) == 1 and str(a.resolve()) in err and str(b.resolve()) in err
    assert not out.exists()
