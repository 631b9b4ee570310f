"""2D / 3D Dense Policy end to end: a few steps on a built dataset, the checkpoint loaded as a
centralized team, a short LiftBarrier rollout; and both listed by `clsdp info`."""

import dataclasses
from pathlib import Path

from clsdp.config import PRESETS, ExperimentConfig
from clsdp.config.models import DensePolicyConfig
from clsdp.data.build import BuildConfig, build_dataset
from clsdp.evaluation.rollout import RolloutSettings, evaluate
from clsdp.info import InfoArgs, info_report
from clsdp.methods import configure, get_method
from clsdp.methods.team import CentralizedTeam
from clsdp.runs.layout import policy_run_dirs
from clsdp.runs.team_loader import TeamLoader
from clsdp.seeds import eval_seeds
from clsdp.training.data import make_joint_dataset
from clsdp.training.loop import train
from clsdp.training.stages import build_stage
from helpers.demo_files import write_demo_file
from helpers.geometry_store import GeometryStore

TINY_HEAD = DensePolicyConfig(d_model=32, n_heads=4, num_layers=1, ffn_dim=64, point_feature_dim=16,
                              point_hidden=(16, 32))


def _train(cfg: ExperimentConfig, method: str, store: Path, run: Path) -> None:
    cfg = dataclasses.replace(configure(cfg, method), dense_policy=TINY_HEAD)
    cfg = dataclasses.replace(cfg, stage2=dataclasses.replace(cfg.stage2, steps=2, checkpoint_every=2, batch_size=4))
    ds, norm = make_joint_dataset(store, cfg.dims, observation_keys=get_method(method).dataset_keys)
    (run_dir,) = policy_run_dirs(run, get_method(method), 2)
    summary = train(build_stage("action-expert", cfg, norm, None), ds, run_dir, cfg)
    assert summary["step"] == 2


def _rollout(run: Path, method: str, camera_hw: tuple[int, int]) -> None:
    loader = TeamLoader(run, method, 2)
    assert isinstance(loader(), CentralizedTeam)
    settings = RolloutSettings(task="LiftBarrier", make_team=loader, camera_hw=camera_hw, max_steps=8)
    (result,) = evaluate(settings, eval_seeds(1), workers=1)
    assert result.length == 8


def test_2d_dense_policy_trains_on_a_built_dataset_and_runs_lift_barrier(tmp_path: Path, tiny_cfg: ExperimentConfig
                                                                         ) -> None:
    h5 = write_demo_file(tmp_path / "demos", steps=(20, 24))
    store = tmp_path / "dataset.zarr"
    build_dataset(BuildConfig(demos=(h5,), out=store, image_size=32, val_ratio=0.0))
    _train(tiny_cfg, "dense_2d", store, tmp_path / "run")
    _rollout(tmp_path / "run", "dense_2d", (32, 32))


def test_3d_dense_policy_trains_on_a_geometry_store_and_runs_lift_barrier(
        tmp_path: Path, tiny_cfg: ExperimentConfig, liftbarrier_geometry_store: GeometryStore) -> None:
    """The global point cloud of the `--geometry` store for training, of a depth-rendering env at evaluation."""
    _train(tiny_cfg, "dense_3d", liftbarrier_geometry_store.store, tmp_path / "run")
    _rollout(tmp_path / "run", "dense_3d", (64, 64))  # the store's demo cameras


def test_info_lists_both_variants_for_two_to_four_agents() -> None:
    teams = info_report(InfoArgs(preset="cpu"))["cpu"]["teams"]
    for method in ("dense_2d", "dense_3d"):
        counts = [teams[method][f"N={n}"]["trainable"] for n in (2, 3, 4)]
        assert 0 < counts[0] < counts[1] < counts[2] and teams[method]["N=2"]["frozen"] == 0
    assert teams["dense_2d"]["N=2"]["sizes"]["levels"] == 3  # H = 8
    paper = configure(PRESETS["paper"](), "dense_3d")
    assert get_method("dense_3d").parameter_breakdown(paper)["sizes"]["d_model"] == 512  # the paper code's width
