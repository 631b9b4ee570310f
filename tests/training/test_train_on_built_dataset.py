"""Both stages on a dataset built by `clsdp data build` from tiny fake demo files, then a policy."""

import dataclasses
from pathlib import Path

import torch

from clsdp.config import ExperimentConfig
from clsdp.constants import ACTION_DIM, INSTRUCTION, LOCAL_OBS_KEYS
from clsdp.methods import DeploySettings, get_method
from clsdp.runs.checkpoints import load_stage_model
from clsdp.runs.layout import latest_checkpoint
from clsdp.training.data import dataset_num_agents, make_dataset
from clsdp.training.loop import train
from clsdp.training.stages import build_stage
from helpers.demo_files import build_fake_store


def test_train_both_stages_on_a_built_dataset(tmp_path: Path, tiny_cfg: ExperimentConfig) -> None:
    store = build_fake_store(tmp_path, image_size=48)
    ds, norm = make_dataset(store, 1, tiny_cfg.dims)  # stored 48 px, resized to 32 px on read
    assert dataset_num_agents(ds) == 2
    cfg = dataclasses.replace(
        tiny_cfg,
        stage1=dataclasses.replace(tiny_cfg.stage1, steps=2, checkpoint_every=2),
        stage2=dataclasses.replace(tiny_cfg.stage2, steps=2, checkpoint_every=2),
    )
    train(build_stage("contextualizer", cfg, norm, None), ds, tmp_path / "ctx", cfg)
    summary = train(build_stage("action-expert", cfg, norm, latest_checkpoint(tmp_path / "ctx")), ds, tmp_path / "ex", cfg)
    assert summary["step"] == 2 and torch.isfinite(torch.tensor(summary["loss"]))
    model = load_stage_model(latest_checkpoint(tmp_path / "ex"), "action-expert", num_agents=2, action_dim=ACTION_DIM)
    policy = get_method("clsdp").make_policy(model, DeploySettings())
    item = ds[0]
    window = {k: item[k][None] for k in LOCAL_OBS_KEYS if k != INSTRUCTION} | {INSTRUCTION: [item[INSTRUCTION]]}
    assert policy.predict_action_chunk(window).shape == (1, cfg.dims.horizon, ACTION_DIM)
