"""DP on a dataset built by `clsdp data build`: joint windows + normalizer/joint, then the eval loader."""

import dataclasses
import json
from pathlib import Path

import torch

from clsdp.config import ExperimentConfig, from_dict, to_dict
from clsdp.constants import OBS_IMAGE, OBS_STATE
from clsdp.data.build import BuildConfig, build_dataset
from clsdp.methods import DeploySettings, configure, get_method
from clsdp.runs.checkpoints import read_checkpoint_config
from clsdp.runs.layout import CONFIG_FILE, policy_run_dirs
from clsdp.runs.team_loader import load_policies
from clsdp.training.data import make_joint_dataset
from clsdp.training.loop import train
from clsdp.training.stages import build_stage
from helpers.demo_files import write_demo_file


def test_dp_trains_on_a_built_dataset_and_acts_on_the_eval_window(tmp_path: Path, tiny_cfg: ExperimentConfig) -> None:
    h5 = write_demo_file(tmp_path / "demos", steps=(20, 24))
    store = tmp_path / "dataset.zarr"
    build_dataset(BuildConfig(demos=(h5,), out=store, image_size=48, val_ratio=0.0))
    cfg = configure(tiny_cfg, "dp")
    cfg = dataclasses.replace(cfg, stage2=dataclasses.replace(cfg.stage2, steps=2, checkpoint_every=2, batch_size=4))
    ds, norm = make_joint_dataset(store, cfg.dims)
    (run_dir,) = policy_run_dirs(tmp_path / "run", get_method("dp"), 2)
    summary = train(build_stage("action-expert", cfg, norm, None), ds, run_dir, cfg)
    assert summary["step"] == 2 and torch.isfinite(torch.tensor(summary["loss"]))
    (policy,) = load_policies(tmp_path / "run", get_method("dp"), 2, DeploySettings())
    item = ds[0]  # (N, L, ...) -> eval window layout (1, L, N, ...)
    window = {k: item[k].transpose(0, 1)[None] for k in (OBS_IMAGE, OBS_STATE)}
    assert policy.predict_action_chunk(window).shape == (1, cfg.dims.horizon, 2 * 8)


def test_checkpoint_configs_without_a_method_read_as_clsdp(tmp_path: Path, tiny_cfg: ExperimentConfig) -> None:
    raw = to_dict(tiny_cfg)
    raw.pop("method")
    (tmp_path / CONFIG_FILE).write_text(json.dumps(raw))
    assert read_checkpoint_config(tmp_path)[0].method == "clsdp"
    assert from_dict(to_dict(configure(tiny_cfg, "large_dp"))).action_expert.unet.down_dims == (96, 192)  # 3 x (32, 64)
