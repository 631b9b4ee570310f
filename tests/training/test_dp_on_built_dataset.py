"""DP on a dataset built by `clsdp data build`: joint windows + normalizer/joint, then the eval loader."""

from pathlib import Path

import torch

from clsdp.config import ExperimentConfig
from clsdp.constants import OBS_IMAGE, OBS_STATE
from clsdp.methods import DeploySettings, configure, get_method
from clsdp.runs.layout import policy_run_dirs
from clsdp.runs.team_loader import load_policies
from clsdp.training.data import make_joint_dataset
from clsdp.training.loop import train
from clsdp.training.stages import build_stage
from helpers.demo_files import build_fake_store
from helpers.end_to_end import two_step_stage2


def test_dp_trains_on_a_built_dataset_and_acts_on_the_eval_window(tmp_path: Path, tiny_cfg: ExperimentConfig) -> None:
    store = build_fake_store(tmp_path, image_size=48)
    cfg = two_step_stage2(configure(tiny_cfg, "dp"))
    ds, norm = make_joint_dataset(store, cfg.dims)
    (run_dir,) = policy_run_dirs(tmp_path / "run", get_method("dp"), 2)
    summary = train(build_stage("action-expert", cfg, norm, None), ds, run_dir, cfg)
    assert summary["step"] == 2 and torch.isfinite(torch.tensor(summary["loss"]))
    (policy,) = load_policies(tmp_path / "run", get_method("dp"), 2, DeploySettings())
    item = ds[0]  # (N, L, ...) -> eval window layout (1, L, N, ...)
    window = {k: item[k].transpose(0, 1)[None] for k in (OBS_IMAGE, OBS_STATE)}
    assert policy.predict_action_chunk(window).shape == (1, cfg.dims.horizon, 2 * 8)
