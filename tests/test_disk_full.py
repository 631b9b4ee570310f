"""A full disk ends a command with one line, leaves nothing half-written and keeps the last good checkpoint."""

from __future__ import annotations

import errno
from pathlib import Path

import pytest
import safetensors

from clsdp import atomic
from clsdp.cli import disk_full, main
from clsdp.runs.layout import latest_checkpoint
from clsdp.training import checkpoint as checkpoint_module
from helpers.cli import FAST_TRAIN

FULL = 'Error while serializing: IoError(Os { code: 28, kind: StorageFull, message: "No space left on device" })'


def _one_line(argv: list[str]) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    message = str(exit_info.value.code)
    assert "no space left on device" in message and "\n" not in message, message
    return message


def test_a_full_disk_while_saving_a_checkpoint_keeps_the_one_before(tmp_path: Path,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    real_save = checkpoint_module.save_file
    calls = []

    def fills_up(tensors, path, *args, **kwargs):
        calls.append(path)
        if len(calls) > 2:  # step 1's two weight files fit, step 2's do not
            raise safetensors.SafetensorError(FULL)
        real_save(tensors, path, *args, **kwargs)

    monkeypatch.setattr(checkpoint_module, "save_file", fills_up)
    out = tmp_path / "run"
    message = _one_line(["train", "action-expert", "--method", "wo_cls", "--synthetic", "--synthetic-samples", "4",
                         "--steps", "2", "--agent", "0", *FAST_TRAIN, "--out", str(out)])
    assert message.startswith("clsdp train: error: no space left on device") and "--resume" in message
    checkpoints = out / "agent0" / "action-expert" / "checkpoints"
    assert latest_checkpoint(out / "agent0" / "action-expert").name == "step_00000001"
    assert not list(checkpoints.glob(".tmp_*"))  # the half-written step 2 is gone


def test_a_full_disk_while_writing_a_report_names_the_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def no_space(src, dst):
        raise OSError(errno.ENOSPC, "No space left on device", str(dst))

    monkeypatch.setattr(atomic.os, "replace", no_space)
    results = Path(__file__).resolve().parents[1] / "docs" / "results" / "liftbarrier_cpu" / "LiftBarrier_clsdp.json"
    out = tmp_path / "report"
    message = _one_line(["report", "--results", str(results), "--out", str(out), "--allow-incomplete"])
    assert f"writing {out}" in message and not list(tmp_path.iterdir())


def test_only_disk_full_errors_are_recognised() -> None:
    assert disk_full(OSError(errno.ENOSPC, "No space left on device"))
    assert disk_full(safetensors.SafetensorError(FULL))
    assert disk_full(RuntimeError("[enforce fail at inline_container.cc:603] . PytorchStreamWriter failed writing file "
                                  "data/0: file write failed"))
    assert not disk_full(OSError(errno.EACCES, "Permission denied"))
    assert not disk_full(RuntimeError("shape mismatch"))
