"""--resume refuses a checkpoint trained with other settings, naming them; cadence fields may change."""

from __future__ import annotations

from pathlib import Path

from clsdp.cli import main
from clsdp.runs.layout import latest_checkpoint
from helpers.cli import FAST_TRAIN, train_error

ARGS = ["train", "action-expert", "--method", "wo_cls", "--synthetic", "--agent", "0", *FAST_TRAIN]


def test_resume_refuses_other_settings_and_names_them(tmp_path: Path) -> None:
    run = tmp_path / "run"
    main([*ARGS, "--steps", "1", "--out", str(run), "--lr", "3e-4"])
    stage_dir = run / "agent0" / "action-expert"
    first = latest_checkpoint(stage_dir)
    message = train_error([*ARGS, "--steps", "2", "--out", str(run), "--resume", "--lr", "1e-4"])
    assert "stage2.lr = 0.0003 there, 0.0001 now" in message and str(stage_dir) in message
    override = ["--override", "action_expert.diffusion.prediction_type=epsilon"]
    message = train_error([*ARGS, "--steps", "2", "--out", str(run), "--resume", "--lr", "3e-4", *override])
    assert "action_expert.diffusion.prediction_type = 'sample' there, 'epsilon' now" in message
    assert latest_checkpoint(stage_dir) == first, "nothing was trained"


def test_resume_may_train_longer_and_log_at_another_cadence(tmp_path: Path) -> None:
    run = tmp_path / "run"
    main([*ARGS, "--steps", "1", "--out", str(run)])
    main([*ARGS, "--steps", "2", "--out", str(run), "--resume", "--log-every", "2", "--checkpoint-every", "2"])
    assert latest_checkpoint(run / "agent0" / "action-expert").name == "step_00000002"
