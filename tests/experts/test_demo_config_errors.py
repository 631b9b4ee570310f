"""`clsdp demos` with a bad option, or workers that cannot build their env: one error line naming
the field, a non-zero exit, no hang, and no --out folder left behind."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from clsdp.cli import main

CLSDP = Path(sys.executable).with_name("clsdp")
BASE = ["demos", "--task", "LiftBarrier", "--num", "1", "--workers", "1"]

BAD_OPTIONS = {
    "camera_height": (["--camera-height", "0", "--camera-width", "0"], "camera_height must be >= 1, got 0"),
    "camera_width": (["--camera-width", "-4"], "camera_width must be >= 1, got -4"),
    "render_profile": (["--render-profile", "bogus"], "render_profile must be one of ('fast', 'stock'), got 'bogus'"),
    "max_attempts": (["--max-attempts", "0"], "max_attempts must be >= 1, got 0"),
    "num": (["--num", "0"], "num must be >= 1, got 0"),
    "workers": (["--workers", "0"], "workers must be >= 1, got 0"),
    "task": (["--task", "LiftBarier"], "unknown task 'LiftBarier'; choose one of: LiftBarrier,"),
}
"""Field -> (options after BASE, the start of the message after 'clsdp demos: error: ')."""


@pytest.mark.parametrize("field", sorted(BAD_OPTIONS))
def test_bad_option_is_one_error_line_naming_the_field(tmp_path: Path, field: str) -> None:
    options, message = BAD_OPTIONS[field]
    out = tmp_path / "demos"
    with pytest.raises(SystemExit) as caught:
        main([*BASE, *options, "--out", str(out)])
    error = str(caught.value.code)
    assert error.startswith(f"clsdp demos: error: {message}") and "\n" not in error
    assert not out.exists()


def test_an_out_that_is_a_file_is_one_error_line(tmp_path: Path) -> None:
    out = tmp_path / "demos"
    out.write_text("not a folder")
    with pytest.raises(SystemExit, match=f"^clsdp demos: error: --out {out}/LiftBarrier: {out} is a file, not a folder$"):
        main([*BASE, "--out", str(out)])
    assert out.read_text() == "not a folder"


def _clsdp_demos(options: list[str], out: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """The installed `clsdp` as a user runs it; a hang fails the test through the timeout."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", **(env or {})}
    return subprocess.run([str(CLSDP), *BASE, *options, "--out", str(out)], capture_output=True, text=True,
                          timeout=180, env=env)


@pytest.mark.parametrize("field", ["camera_height", "render_profile"])
def test_command_exits_non_zero_with_the_error_as_its_last_line(tmp_path: Path, field: str) -> None:
    options, message = BAD_OPTIONS[field]
    done = _clsdp_demos(options, tmp_path / "demos")
    assert done.returncode != 0
    assert done.stderr.strip().splitlines()[-1] == f"clsdp demos: error: {message}"
    assert "Traceback" not in done.stderr and not (tmp_path / "demos").exists()


def test_worker_that_cannot_build_its_env_fails_the_command_instead_of_hanging(tmp_path: Path) -> None:
    # No Vulkan driver: every worker's make_env raises; multiprocessing alone would restart them forever.
    done = _clsdp_demos(["--camera-height", "32", "--camera-width", "32"], tmp_path / "demos",
                        env={"VK_ICD_FILENAMES": str(tmp_path / "no_such_driver.json")})
    assert done.returncode != 0
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("clsdp demos: error: worker setup clsdp.experts.demos._start_worker failed: "), last
    assert "Traceback" not in done.stderr and not (tmp_path / "demos").exists()


def test_the_expert_report_refuses_zero_seeds(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="seeds must be >= 1, got 0"):
        main(["demos", "report", "--seeds", "0", "--out", str(tmp_path / "r")])
    assert not list(tmp_path.iterdir())
