"""--resume trims metrics.jsonl to the checkpoint's step, so no step is logged twice."""

import json
import shutil
from pathlib import Path

import pytest

from clsdp.cli import main
from clsdp.training.loop import METRICS_FILE, _trim_metrics

TOTAL = 6
ARGS = ["train", "contextualizer", "--synthetic", "--synthetic-samples", "16", "--agent", "0", "--batch-size", "4",
        "--steps", str(TOTAL), "--warmup-steps", "2", "--log-every", "1", "--checkpoint-every", "3"]


def _rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_resume_after_a_kill_logs_every_step_once(tmp_path: Path) -> None:
    main([*ARGS, "--out", str(tmp_path / "full")])
    full = _rows(tmp_path / "full" / "agent0" / "contextualizer" / METRICS_FILE)
    # The killed run: it logged all 6 steps and was writing step 7's row, but only checkpoint 3 was saved.
    shutil.copytree(tmp_path / "full", tmp_path / "killed")
    run = tmp_path / "killed" / "agent0" / "contextualizer"
    shutil.rmtree(run / "checkpoints" / "step_00000006")
    with open(run / METRICS_FILE, "a") as f:
        f.write('{"step": 7, "lo')
    main([*ARGS, "--out", str(tmp_path / "killed"), "--resume"])
    resumed = _rows(run / METRICS_FILE)
    assert [r["step"] for r in resumed] == list(range(1, TOTAL + 1))
    assert resumed == full  # rows 1..3 kept, 4..6 logged again by an exact resume
    assert sorted(p.name for p in run.iterdir() if p.name.startswith(".")) == []  # no temporary left


def test_trim_keeps_rows_up_to_the_step_and_drops_a_torn_last_line(tmp_path: Path) -> None:
    path = tmp_path / METRICS_FILE
    path.write_text("".join(json.dumps({"step": s, "loss": 1.0}) + "\n" for s in (1, 2, 2, 3)) + '{"step": 4')
    _trim_metrics(path, 2)
    assert [r["step"] for r in _rows(path)] == [1, 2, 2]
    _trim_metrics(tmp_path / "absent.jsonl", 2)  # a run that never logged: nothing to do
    assert not (tmp_path / "absent.jsonl").exists()


def test_trim_refuses_a_bad_row_naming_the_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / METRICS_FILE
    path.write_text('{"step": 1}\nnot json\n{"step": 2}\n')
    with pytest.raises(ValueError, match=rf"^{path}:2: not a metrics row with a step"):
        _trim_metrics(path, 5)
    assert path.read_text() == '{"step": 1}\nnot json\n{"step": 2}\n'  # left as it was
