"""DP3 (XYZ, XYZ+RGB) end to end: a few steps on a real LiftBarrier `--geometry` store, the checkpoint
loaded as a centralized team, a short LiftBarrier rollout on depth-rendered point clouds."""

import dataclasses
from pathlib import Path

import pytest
import torch

from clsdp.config import ExperimentConfig
from clsdp.constants import OBS_GLOBAL_POINT_CLOUD, OBS_STATE, POINT_CLOUD_POINTS
from clsdp.evaluation.rollout import RolloutSettings, evaluate
from clsdp.methods import configure, get_method
from clsdp.methods.team import CentralizedTeam
from clsdp.runs.layout import policy_run_dirs
from clsdp.runs.team_loader import TeamLoader
from clsdp.seeds import eval_seeds
from clsdp.training.data import make_joint_dataset
from clsdp.training.loop import train
from clsdp.training.stages import build_stage
from helpers.geometry_store import CAMERA_SIZE, GeometryStore


def _train(cfg: ExperimentConfig, method: str, store: Path, run: Path) -> tuple[ExperimentConfig, dict]:
    """Two steps of a tiny DP3 on the store's joint windows; returns the config and the first sample."""
    spec = get_method(method)
    cfg = configure(cfg, method)
    small = dataclasses.replace(cfg.dp3, point_hidden=(16, 32), point_feature_dim=16, state_mlp=(16, 16),
                                unet=cfg.action_expert.unet)
    cfg = dataclasses.replace(cfg, dp3=small,
                              stage2=dataclasses.replace(cfg.stage2, steps=2, checkpoint_every=2, batch_size=4))
    ds, norm = make_joint_dataset(store, cfg.dims, observation_keys=spec.dataset_keys)
    (run_dir,) = policy_run_dirs(run, spec, 2)
    summary = train(build_stage("action-expert", cfg, norm, None), ds, run_dir, cfg)
    assert summary["step"] == 2 and torch.isfinite(torch.tensor(summary["loss"]))
    return cfg, ds[0]


@pytest.mark.parametrize("method", ["dp3_xyz", "dp3_xyzrgb"])
def test_dp3_trains_on_a_geometry_store_and_acts_on_its_windows(
        tmp_path: Path, tiny_cfg: ExperimentConfig, liftbarrier_geometry_store: GeometryStore, method: str) -> None:
    cfg, item = _train(tiny_cfg, method, liftbarrier_geometry_store.store, tmp_path / "run")
    assert item[OBS_GLOBAL_POINT_CLOUD].shape == (cfg.dims.history, POINT_CLOUD_POINTS, 6)
    team = TeamLoader(tmp_path / "run", method, 2)()
    assert isinstance(team, CentralizedTeam)
    # the sample (L, P, 6), (N, L, d_s) as the eval window (1, L, P, 6), (1, L, N, d_s)
    window = {OBS_GLOBAL_POINT_CLOUD: item[OBS_GLOBAL_POINT_CLOUD][None], OBS_STATE: item[OBS_STATE].transpose(0, 1)[None]}
    assert team.policy.predict_action_chunk(window).shape == (1, cfg.dims.horizon, 2 * 8)


def test_dp3_runs_lift_barrier_on_depth_rendered_clouds(
        tmp_path: Path, tiny_cfg: ExperimentConfig, liftbarrier_geometry_store: GeometryStore) -> None:
    """XYZ+RGB (it reads every channel of the team view's global cloud): one short episode."""
    _train(tiny_cfg, "dp3_xyzrgb", liftbarrier_geometry_store.store, tmp_path / "run")
    loader = TeamLoader(tmp_path / "run", "dp3_xyzrgb", 2)
    settings = RolloutSettings(task="LiftBarrier", make_team=loader, camera_hw=(CAMERA_SIZE, CAMERA_SIZE), max_steps=8)
    (result,) = evaluate(settings, eval_seeds(1), workers=1)
    assert result.length == 8
