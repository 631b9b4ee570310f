"""A method end to end in a few seconds: two training steps on a store's joint windows, then one short
LiftBarrier episode of the team loaded from the run folder."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from clsdp.config import ExperimentConfig
from clsdp.evaluation.rollout import RolloutSettings, evaluate
from clsdp.methods import get_method
from clsdp.runs.layout import policy_run_dirs
from clsdp.runs.team_loader import TeamLoader
from clsdp.seeds import eval_seeds
from clsdp.training.data import make_joint_dataset
from clsdp.training.loop import train
from clsdp.training.stages import build_stage


def two_step_stage2(cfg: ExperimentConfig) -> ExperimentConfig:
    """`cfg` with a stage 2 of two steps on batches of 4, checkpointed at the end."""
    return dataclasses.replace(cfg, stage2=dataclasses.replace(cfg.stage2, steps=2, checkpoint_every=2, batch_size=4))


def train_joint_policy(cfg: ExperimentConfig, method: str, store: Path, run: Path) -> tuple[dict, object]:
    """Stage 2 of centralized `method` on `store`'s joint windows (the keys its spec reads) into `run`;
    (the training summary, the dataset)."""
    spec = get_method(method)
    ds, norm = make_joint_dataset(store, cfg.dims, observation_keys=spec.dataset_keys)
    (run_dir,) = policy_run_dirs(run, spec, 2)
    return train(build_stage("action-expert", cfg, norm, None), ds, run_dir, cfg), ds


def short_episode(run: Path, method: str, camera_hw: tuple[int, int], max_steps: int, team: type | None = None):
    """One LiftBarrier episode of `max_steps` steps (evaluation seed 0) by the 2-agent team of `run`, first
    checking that the loader builds a `team`; the episode's result."""
    loader = TeamLoader(run, method, 2)
    if team is not None:
        assert isinstance(loader(), team)
    settings = RolloutSettings(task="LiftBarrier", make_team=loader, camera_hw=camera_hw, max_steps=max_steps)
    (result,) = evaluate(settings, eval_seeds(1), workers=1)
    assert result.length == max_steps
    return result
