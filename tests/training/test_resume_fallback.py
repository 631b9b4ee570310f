"""A resume whose latest checkpoint cannot be loaded (a truncated file) falls back to the one before it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from clsdp.config import ExperimentConfig
from clsdp.runs.layout import CHECKPOINTS, STATE_DIR, checkpoint_path
from clsdp.training.loop import train
from clsdp.training.stages import build_stage
from clsdp.training.synthetic import SyntheticAgentDataset


def _stage1(cfg: ExperimentConfig, steps: int) -> ExperimentConfig:
    return dataclasses.replace(cfg, stage1=dataclasses.replace(cfg.stage1, steps=steps, checkpoint_every=1))


@pytest.mark.parametrize("damaged", [f"{STATE_DIR}/state.pt", "model.safetensors"])
def test_a_truncated_latest_checkpoint_is_set_aside_and_the_one_before_resumed(
        damaged: str, tmp_path: Path, tiny_cfg: ExperimentConfig, capsys: pytest.CaptureFixture[str]) -> None:
    ds = SyntheticAgentDataset(16, tiny_cfg.dims, agent_index=0)
    run = tmp_path / "run"
    cfg = _stage1(tiny_cfg, 2)
    train(build_stage("contextualizer", cfg, ds.fit_normalizer(), None), ds, run, cfg)
    target = checkpoint_path(run, 2) / damaged
    target.write_bytes(target.read_bytes()[:100])  # a disk that filled up, a copy cut short
    cfg = _stage1(tiny_cfg, 3)
    summary = train(build_stage("contextualizer", cfg, ds.fit_normalizer(), None), ds, run, cfg, resume=True)
    assert summary["step"] == 3
    out = capsys.readouterr().out
    assert f"cannot resume from {checkpoint_path(run, 2)}" in out and f"resumed from {checkpoint_path(run, 1)}" in out
    aside, *kept = sorted(p.name for p in (run / CHECKPOINTS).iterdir())  # hidden names sort first
    assert kept == ["step_00000001", "step_00000002", "step_00000003"]  # step 2 trained and saved again
    assert aside.startswith(".unreadable_step_00000002_")
