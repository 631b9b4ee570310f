"""`clsdp eval` on bad runs or arguments: one clear line naming the file or field, before any worker starts."""

from __future__ import annotations

import json
import shlex
import shutil
from pathlib import Path

import pytest
import tyro

from clsdp.cli import main
from clsdp.evaluation.evaluate import EvalArgs
from clsdp.locks import writing
from clsdp.provenance import args_config
from clsdp.runs.layout import EMA_FILE, latest_checkpoint


def _error(argv: list[str]) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(["eval", "--task", "LiftBarrier", "--method", "wo_cls", *argv])
    message = str(exit_info.value.code)
    assert message.startswith("clsdp eval: error: ") and "\n" not in message, message
    return message


def test_zero_episodes_is_refused_before_loading(tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    message = _error(["--checkpoint", str(tmp_path / "no_run"), "--episodes", "0", "--out", str(out)])
    assert "episodes must be >= 1, got 0" in message and not out.exists()


@pytest.mark.parametrize(("argv", "expected"), [
    (["--max-steps", "0"], "--max-steps must be >= 1, got 0"),  # was: the task's whole horizon
    (["--max-steps", "-4"], "--max-steps must be >= 1, got -4"),  # was: refused after the episode
    (["--num-inference-steps", "0"], "--num-inference-steps must be >= 1, got 0"),  # was: DDIM-10, recorded as 0
    (["--workers", "0"], "--workers must be >= 1, got 0"),
    (["--n-action-steps", "0"], "--n-action-steps must be >= 1, got 0"),
    (["--sampler", "ddim10"], "--sampler must be ddpm or ddim, got 'ddim10'"),
    (["--video-episodes", "5"], "--video-episodes [5] are not among this run's 2 episodes (0..1)"),  # was: IndexError
    (["--perturb", "camera_black:agent=0"], "--perturb 'camera_black:agent=0': steps missing"),
    (["--perturb", "camera_black:agent=2,start=1,steps=3"], "LiftBarrier has agents 0..1"),
])
def test_values_that_would_run_something_else_are_refused_before_loading(argv: list[str], expected: str,
                                                                          tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    message = _error(["--checkpoint", str(tmp_path / "no_run"), "--episodes", "2", *argv, "--out", str(out)])
    assert expected in message and not out.exists() and not list(tmp_path.iterdir())  # no journal left either


def test_a_camera_size_other_than_the_demos_is_refused(run_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    message = _error(["--checkpoint", str(run_root), "--episodes", "1", "--camera-height", "240", "--camera-width",
                      "320", "--out", str(out)])
    assert "camera 240x320" in message and "12x16 demo cameras" in message and not out.exists()


def test_a_zero_camera_size_is_refused(run_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    message = _error(["--checkpoint", str(run_root), "--episodes", "1", "--camera-height", "0", "--camera-width", "0",
                      "--out", str(out)])
    assert "camera" in message and not out.exists()


def test_truncated_weights_name_the_file(run_root: Path, tmp_path: Path) -> None:
    copy = tmp_path / "run"
    shutil.copytree(run_root, copy)
    ema = latest_checkpoint(copy / "agent0" / "action-expert") / EMA_FILE
    ema.write_bytes(ema.read_bytes()[:100])
    out = tmp_path / "r.json"
    message = _error(["--checkpoint", str(copy), "--episodes", "1", "--camera-height", "12", "--camera-width", "16",
                      "--out", str(out)])
    assert f"{ema}: unreadable weights" in message and not out.exists()


def test_an_exported_team_without_recorded_cameras_is_checked_against_its_manifest(run_root: Path,
                                                                                     tmp_path: Path) -> None:
    import json

    from clsdp.runs.layout import CAMERA_HW, CONFIG_FILE, DEPLOYMENT_MANIFEST

    copy = tmp_path / "shipped"
    shutil.copytree(run_root, copy)
    for agent in ("agent0", "agent1"):  # an export made before checkpoints recorded their cameras
        config = latest_checkpoint(copy / agent / "action-expert") / CONFIG_FILE
        raw = json.loads(config.read_text())
        raw.pop(CAMERA_HW)
        config.write_text(json.dumps(raw))
    (copy / DEPLOYMENT_MANIFEST).write_text(json.dumps({CAMERA_HW: [12, 16]}))
    message = _error(["--checkpoint", str(copy), "--episodes", "1", "--out", str(tmp_path / "r.json")])
    assert "camera 240x320" in message and "12x16 demo cameras" in message


def test_a_team_trained_on_another_task_is_refused(run_root: Path, tmp_path: Path) -> None:
    """PlaceFood has LiftBarrier's two arms: only the task recorded in the checkpoints tells them apart."""
    out = tmp_path / "r.json"
    message = _error(["--task", "PlaceFood", "--checkpoint", str(run_root), "--episodes", "1", "--camera-height", "12",
                      "--camera-width", "16", "--out", str(out)])
    assert "--task PlaceFood: the policies of" in message and "were trained on LiftBarrier demos" in message
    assert not out.exists()


def test_the_shipped_team_records_its_task() -> None:
    from clsdp.methods import get_method
    from clsdp.runs.team_loader import trained_task

    shipped = Path(__file__).resolve().parents[2] / "pretrained" / "LiftBarrier_clsdp"
    assert trained_task(shipped, get_method("clsdp"), 2) == "LiftBarrier-rf"


def test_an_existing_results_file_is_kept_unless_overwrite(run_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    out.write_text("{}")
    message = _error(["--checkpoint", str(run_root), "--episodes", "1", "--camera-height", "12", "--camera-width", "16",
                      "--max-steps", "2", "--out", str(out)])
    assert f"{out} exists (an earlier evaluation's results): --overwrite" in message and out.read_text() == "{}"
    main(["eval", "--task", "LiftBarrier", "--method", "wo_cls", "--checkpoint", str(run_root), "--episodes", "1",
          "--camera-height", "12", "--camera-width", "16", "--max-steps", "2", "--out", str(out), "--overwrite"])
    results = json.loads(out.read_text())
    assert results["episodes"]
    # the recorded command is the evaluation's own: parsed again, it gives the recorded config
    command = results["config"]["command"]
    assert command.startswith("clsdp eval --task LiftBarrier --checkpoint ") and command.endswith("--overwrite")
    again = tyro.cli(EvalArgs, args=shlex.split(command)[2:])
    assert {**args_config(again), "command": command} == results["config"]


def test_an_evaluation_into_a_results_file_being_written_is_refused(run_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    with writing(out):
        message = _error(["--checkpoint", str(run_root), "--episodes", "1", "--camera-height", "12", "--camera-width",
                          "16", "--max-steps", "2", "--out", str(out)])
    assert f"{out} is being written by another process" in message
    assert list(tmp_path.iterdir()) == []


def test_an_executed_length_the_chunk_cannot_hold_is_refused_naming_the_checkpoint(run_root: Path,
                                                                                    tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    message = _error(["--checkpoint", str(run_root), "--episodes", "1", "--camera-height", "12", "--camera-width", "16",
                      "--n-action-steps", "99", "--out", str(out)])
    assert "--n-action-steps 99: " in message and str(run_root) in message and "can be executed" in message
    assert not out.exists()


def test_the_policies_execute_the_asked_length_of_each_chunk(run_root: Path) -> None:
    from clsdp.methods import DeploySettings, get_method
    from clsdp.runs.team_loader import load_policies

    spec = get_method("wo_cls")
    trained = load_policies(run_root, spec, 2)[0].dims
    policy = load_policies(run_root, spec, 2, DeploySettings(n_action_steps=1))[0]
    assert trained.n_action_steps > 1 and policy.dims.n_action_steps == 1
    assert policy.dims.executed_slice == slice(trained.history - 1, trained.history)
