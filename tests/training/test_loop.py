"""The shared training loop on tiny synthetic data: losses fall, checkpoints reload, resume is exact."""

import dataclasses
import json
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file
from torch.utils.data import DataLoader

from clsdp.config import ExperimentConfig
from clsdp.constants import ACTION_DIM, OBS_IMAGE
from clsdp.methods import DeploySettings, get_method
from clsdp.runs.checkpoints import load_stage_model
from clsdp.runs.layout import CHECKPOINTS, EMA_FILE, MODEL_FILE, latest_checkpoint
from clsdp.training.loop import METRICS_FILE, lr_factor, train
from clsdp.training.stages import build_stage
from clsdp.training.synthetic import SyntheticAgentDataset


def _data(cfg: ExperimentConfig, n: int = 64) -> tuple[SyntheticAgentDataset, dict]:
    ds = SyntheticAgentDataset(n, cfg.dims, agent_index=0)
    return ds, next(iter(DataLoader(ds, batch_size=n)))


def _eval_loss(model: torch.nn.Module, batch: dict, **kw: float) -> float:
    """Loss on a fixed batch with fixed noise, so before/after compare like with like."""
    model.eval()
    torch.manual_seed(0)
    with torch.no_grad():
        return model(batch, **kw)[0].item()


def _with_steps(cfg: ExperimentConfig, s1: int, s2: int, every: int) -> ExperimentConfig:
    return dataclasses.replace(
        cfg,
        stage1=dataclasses.replace(cfg.stage1, steps=s1, checkpoint_every=every),
        stage2=dataclasses.replace(cfg.stage2, steps=s2, checkpoint_every=every),
    )


def test_both_stages_learn_and_checkpoints_reload(tmp_path: Path, tiny_cfg: ExperimentConfig) -> None:
    cfg = _with_steps(tiny_cfg, 40, 60, 20)
    ds, batch = _data(cfg)
    norm = ds.fit_normalizer()
    stage1 = build_stage("contextualizer", cfg, norm, None)
    before = _eval_loss(stage1.model, batch, kl_beta=0.1)
    summary = train(stage1, ds, tmp_path / "ctx", cfg)
    assert summary["step"] == 40 and _eval_loss(stage1.model, batch, kl_beta=0.1) < 0.7 * before

    ckpt1 = latest_checkpoint(tmp_path / "ctx")
    assert ckpt1.name == "step_00000040"
    reloaded = load_stage_model(ckpt1, "contextualizer", use_ema=False)
    image, text = batch[OBS_IMAGE][:8, -1], batch["instruction"][:8]
    assert all(torch.equal(a, b) for a, b in zip(reloaded.prior(image, text), stage1.model.prior(image, text), strict=True))
    live, ema = load_file(str(ckpt1 / MODEL_FILE)), load_file(str(ckpt1 / EMA_FILE))
    assert live.keys() == ema.keys() and not any(k.startswith("prior.text_encoder.") for k in live)
    assert not torch.equal(live["decoder.queries"], ema["decoder.queries"])  # averaged
    assert all(torch.equal(live[k], ema[k]) for k in live if k.startswith("normalizer."))  # copied

    stage2 = build_stage("action-expert", cfg, norm, ckpt1)
    before = _eval_loss(stage2.model, batch)
    train(stage2, ds, tmp_path / "expert", cfg)
    assert _eval_loss(stage2.model, batch) < 0.9 * before
    ckpt2 = latest_checkpoint(tmp_path / "expert")
    agent = load_stage_model(ckpt2, "action-expert", use_ema=False)
    window = {k: v[:2] for k, v in batch.items()}
    out = [m.generate_actions(window, generator=torch.Generator().manual_seed(3)) for m in (agent, stage2.model.eval())]
    assert torch.equal(out[0], out[1])
    config = json.loads((ckpt2 / "config.json").read_text())
    assert config["prior_encoder_name"] == cfg.prior_encoder_name and config["stage"] == "action-expert"
    assert config["contextualizer_checkpoint"] == str(ckpt1)


def test_resume_continues_bit_for_bit(tmp_path: Path, tiny_cfg: ExperimentConfig) -> None:
    cfg = _with_steps(tiny_cfg, 6, 6, 3)
    ds, _ = _data(cfg, 40)  # 2 batches per epoch: the resume point lies mid-epoch 1
    norm = ds.fit_normalizer()
    train(build_stage("contextualizer", cfg, norm, None), ds, tmp_path / "full", cfg)
    interrupted = tmp_path / "resumed" / CHECKPOINTS
    interrupted.mkdir(parents=True)
    (tmp_path / "full" / CHECKPOINTS / "step_00000003").rename(interrupted / "step_00000003")
    (interrupted / ".tmp_step_00000006").mkdir()  # a save that was interrupted is ignored
    summary = train(build_stage("contextualizer", cfg, norm, None), ds, tmp_path / "resumed", cfg, resume=True)
    assert summary["step"] == 6
    a = load_file(str(tmp_path / "full" / CHECKPOINTS / "step_00000006" / MODEL_FILE))
    b = load_file(str(interrupted / "step_00000006" / MODEL_FILE))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    full = [json.loads(x) for x in (tmp_path / "full" / METRICS_FILE).read_text().splitlines()]
    resumed = [json.loads(x) for x in (tmp_path / "resumed" / METRICS_FILE).read_text().splitlines()]
    assert [r["step"] for r in resumed] == [4, 5, 6] and resumed == full[3:]


def test_checkpoint_for_another_task_is_refused(tmp_path: Path, tiny_cfg: ExperimentConfig) -> None:
    cfg = _with_steps(tiny_cfg, 1, 1, 1)
    ds, _ = _data(cfg, 16)
    norm = ds.fit_normalizer()
    train(build_stage("contextualizer", cfg, norm, None), ds, tmp_path / "ctx", cfg)
    ckpt1 = latest_checkpoint(tmp_path / "ctx")
    three_agents = cfg.with_dims(num_agents=3)
    with pytest.raises(ValueError, match="trained for 2 agents, but the task has 3"):
        build_stage("action-expert", three_agents, norm, ckpt1)
    train(build_stage("action-expert", cfg, norm, ckpt1), ds, tmp_path / "expert", cfg)
    ckpt2 = latest_checkpoint(tmp_path / "expert")
    with pytest.raises(ValueError, match="trained for 2 agents, but the task has 3"):
        load_policy(ckpt2, num_agents=3, action_dim=ACTION_DIM)
    with pytest.raises(ValueError, match="action dim 8, but the task's action dim is 7"):
        load_policy(ckpt2, num_agents=2, action_dim=7)
    with pytest.raises(ValueError, match="not one of stage 'action-expert'"):
        load_policy(ckpt1, num_agents=2, action_dim=ACTION_DIM)
    assert load_policy(ckpt2, num_agents=2, action_dim=ACTION_DIM).dims.num_agents == 2


def load_policy(ckpt: Path, num_agents: int, action_dim: int):
    model = load_stage_model(ckpt, "action-expert", num_agents, action_dim)
    return get_method("clsdp").make_policy(model, DeploySettings())


def test_lr_factor_warms_up_then_decays_to_zero() -> None:
    assert lr_factor(0, 4, 20) == pytest.approx(0.2)
    assert lr_factor(3, 4, 20) == pytest.approx(0.8)
    assert lr_factor(4, 4, 20) == pytest.approx(1.0)
    assert lr_factor(12, 4, 20) == pytest.approx(0.5)
    assert lr_factor(20, 4, 20) == pytest.approx(0.0)
