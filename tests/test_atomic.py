"""Atomic outputs: nothing half-written, and an output below a file is one line naming both."""

from __future__ import annotations

from pathlib import Path

import pytest

from clsdp.atomic import OutputPathError, atomic_write
from clsdp.cli import main

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "liftbarrier_cpu"


def test_a_failed_write_leaves_neither_the_target_nor_the_temporary(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    atomic_write(target, "old")
    with pytest.raises(TypeError):
        atomic_write(target, 3)  # neither str nor bytes
    assert target.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["out.txt"]


@pytest.mark.parametrize("argv", [
    ["report", "--results", str(RESULTS / "LiftBarrier_clsdp.json"), "--allow-incomplete"],
    ["report", "compare", "--results", str(RESULTS / "LiftBarrier_clsdp.json"), str(RESULTS / "LiftBarrier_dp.json")],
    ["diagnose", "curves", "--runs", str(RESULTS / "metrics" / "clsdp")],
])
def test_an_out_below_a_file_is_one_line_naming_the_file(argv: list[str], tmp_path: Path) -> None:
    blocking = tmp_path / "a_file"
    blocking.write_text("mine")
    with pytest.raises(SystemExit) as exit_info:
        main([*argv, "--out", str(blocking / "report")])
    message = str(exit_info.value.code)
    assert message.startswith("clsdp ") and f"{blocking} is a file, not a folder" in message and "\n" not in message
    assert blocking.read_text() == "mine" and [p.name for p in tmp_path.iterdir()] == ["a_file"]


def test_the_error_is_a_value_error_for_library_callers(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        atomic_write(tmp_path / "f" / "x.json", "{}")
