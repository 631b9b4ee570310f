"""2D / 3D Dense Policy end to end: a few steps on a built dataset, the checkpoint loaded as a
centralized team, a short LiftBarrier rollout (`clsdp info`'s listing of both: tests/test_info.py)."""

import dataclasses
from pathlib import Path

from clsdp.config import ExperimentConfig
from clsdp.config.models import DensePolicyConfig
from clsdp.methods import configure
from clsdp.methods.team import CentralizedTeam
from helpers.demo_files import build_fake_store
from helpers.end_to_end import short_episode, train_joint_policy, two_step_stage2
from helpers.geometry_store import GeometryStore

TINY_HEAD = DensePolicyConfig(d_model=32, n_heads=4, num_layers=1, ffn_dim=64, point_feature_dim=16,
                              point_hidden=(16, 32))


def _train(cfg: ExperimentConfig, method: str, store: Path, run: Path) -> None:
    cfg = two_step_stage2(dataclasses.replace(configure(cfg, method), dense_policy=TINY_HEAD))
    summary, _ = train_joint_policy(cfg, method, store, run)
    assert summary["step"] == 2


def test_2d_dense_policy_trains_on_a_built_dataset_and_runs_lift_barrier(tmp_path: Path, tiny_cfg: ExperimentConfig
                                                                         ) -> None:
    store = build_fake_store(tmp_path, image_size=32)
    _train(tiny_cfg, "dense_2d", store, tmp_path / "run")
    short_episode(tmp_path / "run", "dense_2d", (32, 32), max_steps=8, team=CentralizedTeam)


def test_3d_dense_policy_trains_on_a_geometry_store_and_runs_lift_barrier(
        tmp_path: Path, tiny_cfg: ExperimentConfig, liftbarrier_geometry_store: GeometryStore) -> None:
    """The global point cloud of the `--geometry` store for training, of a depth-rendering env at evaluation."""
    _train(tiny_cfg, "dense_3d", liftbarrier_geometry_store.store, tmp_path / "run")
    short_episode(tmp_path / "run", "dense_3d", (64, 64), max_steps=8, team=CentralizedTeam)  # the store's demo cameras
