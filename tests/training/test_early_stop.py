"""The stopping rule: stale evaluations are counted, the run ends at the checkpoint it records, and a
resume (or the benchmark) takes that run as finished."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from clsdp.config import ExperimentConfig
from clsdp.config.training import TrainConfig
from clsdp.runs.checkpoints import checkpoint_json
from clsdp.runs.layout import latest_checkpoint
from clsdp.training.early_stop import STOP_RECORD, Plateau
from clsdp.training.loop import METRICS_FILE, stopped_early, train
from clsdp.training.stages import build_stage
from clsdp.training.synthetic import SyntheticAgentDataset

METRIC = "open_loop/val/arm_median"
LOSS = "val/loss"


def test_a_fall_smaller_than_the_margin_is_stale_and_patience_stale_evaluations_stop() -> None:
    rule = Plateau(METRIC, patience=2, min_improvement=0.02)
    stops = [rule.observe(step, {METRIC: v}) for step, v in ((1, 1.0), (2, 0.5), (3, 0.495), (4, 0.45), (5, 0.6), (6, 0.45))]
    assert stops == [False, False, False, False, False, True]
    assert (rule.best, rule.best_step) == (0.45, 4)


def test_a_metric_the_stage_does_not_measure_is_named() -> None:
    with pytest.raises(ValueError, match="stop_metric 'open_loop/val/arm_median' is not measured.*val/loss"):
        Plateau(METRIC, 1, 0.0).observe(1, {"val/loss": 0.1})


def test_the_rule_needs_evaluations() -> None:
    with pytest.raises(ValueError, match="stop_patience 2 needs eval_every > 0"):
        TrainConfig(stop_patience=2)


def _stopping_cfg(cfg: ExperimentConfig, steps: int, checkpoint_every: int = 100) -> ExperimentConfig:
    """Stage 1 (the first stage: no checkpoint to build on) with the rule on `val/loss`, evaluated every 2 steps."""
    stage1 = dataclasses.replace(cfg.stage1, steps=steps, eval_every=2, checkpoint_every=checkpoint_every,
                                 stop_patience=2, stop_min_improvement=0.0, stop_metric=LOSS)
    return dataclasses.replace(cfg, stage1=stage1)


def _stage(cfg: ExperimentConfig, ds: SyntheticAgentDataset, values):
    """The contextualizer stage whose evaluations read `values` in turn."""
    built = build_stage("contextualizer", cfg, ds.fit_normalizer(), None)
    return dataclasses.replace(built, evaluate=lambda model, step, total: {LOSS: next(values)})


def test_a_run_stops_at_the_checkpoint_it_records_and_a_resume_finds_it_finished(
        tmp_path: Path, tiny_cfg: ExperimentConfig) -> None:
    cfg = _stopping_cfg(tiny_cfg, steps=20)
    ds = SyntheticAgentDataset(32, cfg.dims, agent_index=0)
    values = iter([0.5, 0.4, 0.4, 0.41, 0.1])  # best at step 4; steps 6 and 8 stale: stops at 8
    run = tmp_path / "run"
    summary = train(_stage(cfg, ds, values), ds, run, cfg)
    assert summary["step"] == 8 and summary["total_steps"] == 20
    assert latest_checkpoint(run).name == "step_00000008"
    record = checkpoint_json(latest_checkpoint(run))[STOP_RECORD]
    assert record == summary["stopped_early"] == stopped_early(run)
    assert record == {"stopped_at_step": 8, "metric": LOSS, "patience": 2, "min_improvement": 0.0, "best": 0.4,
                      "best_step": 4}
    rows = (run / METRICS_FILE).read_text()
    again = train(_stage(cfg, ds, values), ds, run, cfg, resume=True)
    assert again["step"] == 8 and again["stopped_early"] == record
    assert (run / METRICS_FILE).read_text() == rows  # nothing trained or evaluated again


def test_a_resumed_run_counts_the_evaluations_logged_before_it(tmp_path: Path, tiny_cfg: ExperimentConfig) -> None:
    ds = SyntheticAgentDataset(32, tiny_cfg.dims, agent_index=0)
    values = iter([0.5, 0.4, 0.45, 0.45])  # best at step 4, stale at 6 (before the kill) and 8: stops at 8
    run = tmp_path / "run"
    for steps in (6, 20):  # a run of 6 steps stands in for one killed after its step-6 checkpoint
        cfg = _stopping_cfg(tiny_cfg, steps, checkpoint_every=6)
        summary = train(_stage(cfg, ds, values), ds, run, cfg, resume=steps == 20)
    assert summary["step"] == 8 and summary["stopped_early"]["best_step"] == 4
