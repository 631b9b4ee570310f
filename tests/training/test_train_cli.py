"""`clsdp train` as a user runs it: kill mid-run then --resume, and 2 DDP processes via accelerate."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from clsdp.config import cpu_preset
from clsdp.models.contextualizer import kl_beta_at
from clsdp.training.loop import lr_factor

TOTAL, WARMUP = 40, 4
ARGS = ["contextualizer", "--synthetic", "--synthetic-samples", "16", "--agent", "0", "--batch-size", "4",
        "--steps", str(TOTAL), "--warmup-steps", str(WARMUP), "--log-every", "1", "--checkpoint-every", "2"]


def _env() -> dict[str, str]:
    return {**os.environ, "OMP_NUM_THREADS": "1", "TOKENIZERS_PARALLELISM": "false"}


def _records(run: Path) -> list[dict]:
    return [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]


def test_kill_then_resume_continues_step_lr_and_beta(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "clsdp.cli", "train", *ARGS, "--out", str(tmp_path)]
    run = tmp_path / "agent0" / "contextualizer"
    proc = subprocess.Popen(cmd, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while not (run / "checkpoints" / "step_00000004" / "config.json").exists():
        assert proc.poll() is None and time.time() < deadline, "training ended before its 2nd checkpoint"
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = sorted(p.name for p in (run / "checkpoints").glob("step_*"))
    assert done and done[-1] != f"step_{TOTAL:08d}", "the run finished before it was killed"
    killed_at = int(done[-1].split("_")[1])

    result = subprocess.run([*cmd, "--resume"], env=_env(), capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert f"at step {killed_at}" in result.stdout
    records = _records(run)  # the rows the killed run logged after its checkpoint were dropped on resume
    assert [r["step"] for r in records] == list(range(1, TOTAL + 1))
    resumed = records[killed_at:]
    ctx, lr = cpu_preset().contextualizer, cpu_preset().stage1.lr
    for r in resumed:
        assert r["lr"] == pytest.approx(lr * lr_factor(r["step"] - 1, WARMUP, TOTAL), rel=1e-12)
        assert r["beta"] == pytest.approx(kl_beta_at(r["step"] - 1, TOTAL, ctx), rel=1e-12)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["step"] == TOTAL and "offline-minilm-l6" in summary["prior_encoder_name"]


@pytest.mark.skipif(shutil.which("accelerate") is None and not Path(sys.executable).with_name("accelerate").exists(),
                    reason="accelerate launcher not installed")
def test_two_ddp_processes_through_accelerate(tmp_path: Path) -> None:
    launcher = shutil.which("accelerate") or str(Path(sys.executable).with_name("accelerate"))
    args = [a if a != str(TOTAL) else "3" for a in ARGS]
    cmd = [launcher, "launch", "--multi_gpu", "--num_processes", "2", "--num_machines", "1",
           "--mixed_precision", "no", "--dynamo_backend", "no", "-m", "clsdp.cli", "train", *args, "--out", str(tmp_path)]
    result = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    run = tmp_path / "agent0" / "contextualizer"
    records = _records(run)
    assert [r["step"] for r in records] == [1, 2, 3] and all(r["world_size"] == 2 for r in records)
    rng_1 = run / "checkpoints" / "step_00000003" / "training_state" / "rng_1.pt"
    # Only the second process reads rng_1.pt: cut short, both must fall back to step 2 together (not hang).
    rng_1.write_bytes(rng_1.read_bytes()[:50])
    again = [a if a != "3" else "4" for a in cmd] + ["--resume"]
    result = subprocess.run(again, env=_env(), capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "cannot resume from" in result.stdout and "resumed from" in result.stdout and "step_00000002" in result.stdout
    assert [r["step"] for r in _records(run)] == [1, 2, 3, 4]
    assert len(list((run / "checkpoints").glob(".unreadable_step_00000003_*"))) == 1
