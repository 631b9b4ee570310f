"""One writer per output (a second writer of a run folder or results file fails at once, naming it), and
Ctrl-C or SIGTERM ends a command with one line (a writing one says how to resume)."""

from __future__ import annotations

from pathlib import Path

import pytest

from clsdp.cli import main
from clsdp.locks import OutputInUse, lock_file_of, writing


def test_a_second_writer_is_refused_until_the_first_ends(tmp_path: Path) -> None:
    out = tmp_path / "results.json"
    with writing(out):
        with pytest.raises(OutputInUse, match=f"{out} is being written by another process"):
            with writing(out):
                pass
    with writing(out):  # released
        pass
    assert not lock_file_of(out).is_relative_to(tmp_path) and list(tmp_path.iterdir()) == []


def test_a_training_into_a_folder_being_written_is_refused(tmp_path: Path) -> None:
    run = tmp_path / "run"
    argv = ["train", "action-expert", "--method", "wo_cls", "--synthetic", "--synthetic-samples", "8", "--agent", "0",
            "--steps", "1", "--batch-size", "2", "--out", str(run)]
    with writing(run / "agent0" / "action-expert"):
        with pytest.raises(SystemExit, match="agent0/action-expert is being written by another process"):
            main(argv)
    assert not (run / "agent0" / "action-expert" / "checkpoints").exists()


@pytest.mark.parametrize(("command", "module", "function", "says"), [
    ("train", "clsdp.training.commands", "run_training", "clsdp train: interrupted; its checkpoints are kept"),
    ("eval", "clsdp.evaluation.commands", "run_evaluation", "clsdp eval: interrupted; its journal keeps"),
])
def test_ctrl_c_ends_the_command_with_one_line(command: str, module: str, function: str, says: str,
                                               monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import importlib

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(importlib.import_module(module), function, interrupted)
    argv = {"train": ["train", "action-expert", "--synthetic", "--out", str(tmp_path)],
            "eval": ["eval", "--task", "LiftBarrier", "--checkpoint", str(tmp_path)]}[command]
    with pytest.raises(SystemExit) as caught:
        main(argv)
    assert str(caught.value.code).startswith(says) and "\n" not in str(caught.value.code)


@pytest.mark.parametrize(("command", "module", "function", "says"), [
    ("train", "clsdp.training.commands", "run_training", "clsdp train: interrupted; its checkpoints are kept"),
    ("eval", "clsdp.evaluation.commands", "run_evaluation", "clsdp eval: interrupted; its journal keeps"),
    ("report", "clsdp.evaluation.commands", "make_report", "clsdp report: interrupted"),
])
def test_sigterm_ends_the_command_as_ctrl_c_does(command: str, module: str, function: str, says: str,
                                                 monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import importlib
    import os
    import signal
    import time

    def terminated(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler interrupts the sleep
        raise AssertionError("SIGTERM did not end the command")

    monkeypatch.setattr(importlib.import_module(module), function, terminated)
    argv = {"train": ["train", "action-expert", "--synthetic", "--out", str(tmp_path)],
            "eval": ["eval", "--task", "LiftBarrier", "--checkpoint", str(tmp_path)],
            "report": ["report", "--results", str(tmp_path), "--out", str(tmp_path / "r")]}[command]
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(SystemExit) as caught:
        main(argv)
    assert str(caught.value.code).startswith(says) and "\n" not in str(caught.value.code)
    assert signal.getsignal(signal.SIGTERM) is before  # restored for the caller
