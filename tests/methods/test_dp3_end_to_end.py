"""DP3 (XYZ, XYZ+RGB) end to end: a few steps on a real LiftBarrier `--geometry` store, the checkpoint
loaded as a centralized team, a short LiftBarrier rollout on depth-rendered point clouds."""

import dataclasses
from pathlib import Path

import pytest
import torch

from clsdp.config import ExperimentConfig
from clsdp.constants import OBS_GLOBAL_POINT_CLOUD, OBS_STATE, POINT_CLOUD_POINTS
from clsdp.methods import configure
from clsdp.methods.team import CentralizedTeam
from clsdp.runs.team_loader import TeamLoader
from helpers.end_to_end import short_episode, train_joint_policy, two_step_stage2
from helpers.geometry_store import CAMERA_SIZE, GeometryStore


def _train(cfg: ExperimentConfig, method: str, store: Path, run: Path) -> tuple[ExperimentConfig, dict]:
    """Two steps of a tiny DP3 on the store's joint windows; returns the config and the first sample."""
    cfg = configure(cfg, method)
    small = dataclasses.replace(cfg.dp3, point_hidden=(16, 32), point_feature_dim=16, state_mlp=(16, 16),
                                unet=cfg.action_expert.unet)
    cfg = two_step_stage2(dataclasses.replace(cfg, dp3=small))
    summary, ds = train_joint_policy(cfg, method, store, run)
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
    short_episode(tmp_path / "run", "dp3_xyzrgb", (CAMERA_SIZE, CAMERA_SIZE), max_steps=8)
