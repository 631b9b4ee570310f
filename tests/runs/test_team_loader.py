"""Every method through the one training loop and back through `load_policies`."""

import dataclasses
import json
from pathlib import Path

import pytest
import torch

from clsdp.config import ExperimentConfig
from clsdp.constants import INSTRUCTION, OBS_IMAGE, OBS_STATE
from clsdp.methods import DeploySettings, configure, get_method
from clsdp.models.policy import CentralizedDPPolicy, CLSDPPolicy
from clsdp.runs.layout import CONFIG_FILE, latest_checkpoint, policy_run_dirs, stage_run_dir
from clsdp.runs.team_loader import load_policies, training_only_parameters
from clsdp.training.loop import train
from clsdp.training.stages import build_stage
from clsdp.training.synthetic import SyntheticAgentDataset, SyntheticJointDataset


def load_team_policies(root: Path, method: str, n: int, sampler: str | None = None, num_inference_steps: int | None = None,
                       **kw) -> list:
    return load_policies(root, get_method(method), n, DeploySettings(sampler, num_inference_steps), **kw)

STEPS = 2


def _short(cfg: ExperimentConfig) -> ExperimentConfig:
    short = dataclasses.replace(cfg.stage2, steps=STEPS, batch_size=4, checkpoint_every=STEPS)
    return dataclasses.replace(cfg, stage1=dataclasses.replace(short), stage2=short)


def _train_method(cfg: ExperimentConfig, method: str, root: Path) -> ExperimentConfig:
    """Train `method` for every agent (or jointly) under `root` exactly as the CLI lays it out."""
    cfg = configure(_short(cfg), method)
    spec = get_method(method)
    if spec.centralized:
        ds = SyntheticJointDataset(8, cfg.dims)
        train(build_stage("action-expert", cfg, ds.fit_normalizer(), None), ds, policy_run_dirs(root, spec, 2)[0], cfg)
        return cfg
    for i in range(cfg.dims.num_agents):
        ds = SyntheticAgentDataset(8, cfg.dims, i)
        norm, ctx = ds.fit_normalizer(), None
        if method == "clsdp":
            train(build_stage("contextualizer", cfg, norm, None), ds, root / f"agent{i}" / "contextualizer", cfg)
            ctx = latest_checkpoint(root / f"agent{i}" / "contextualizer")
        train(build_stage("action-expert", cfg, norm, ctx), ds, stage_run_dir(root, spec, "action-expert", i), cfg)
    return cfg


def _windows(cfg: ExperimentConfig) -> tuple[dict, dict]:
    d, g = cfg.dims, torch.Generator().manual_seed(3)
    local = {OBS_IMAGE: torch.rand(1, d.history, 3, d.image_size, d.image_size, generator=g),
             OBS_STATE: torch.rand(1, d.history, d.state_dim, generator=g), INSTRUCTION: ["lift the pot together"]}
    n = d.num_agents
    joint = {OBS_IMAGE: torch.rand(1, d.history, n, 3, d.image_size, d.image_size, generator=g),
             OBS_STATE: torch.rand(1, d.history, n, d.state_dim, generator=g), INSTRUCTION: ["lift the pot together"]}
    return local, joint


@pytest.mark.parametrize("method", ["clsdp", "wo_cls", "dp", "large_dp"])
def test_round_trip_through_load_team_policies(tmp_path: Path, tiny_cfg: ExperimentConfig, method: str) -> None:
    torch.manual_seed(0)
    cfg = _train_method(tiny_cfg, method, tmp_path)
    n = cfg.dims.num_agents
    policies = load_team_policies(tmp_path, method, n, "ddim", 2)
    again = load_team_policies(tmp_path, method, n, sampler="ddim", num_inference_steps=2)
    local, joint = _windows(cfg)
    if get_method(method).centralized:
        assert len(policies) == 1 and isinstance(policies[0], CentralizedDPPolicy)
        pairs, window, width = list(zip(policies, again, strict=True)), joint, n * cfg.dims.action_dim
        ckpt = latest_checkpoint(tmp_path / "joint" / "action-expert")
    else:
        assert len(policies) == n and all(isinstance(p, CLSDPPolicy) for p in policies)
        pairs, window, width = list(zip(policies, again, strict=True)), local, cfg.dims.action_dim
        ckpt = latest_checkpoint(tmp_path / "agent0" / "action-expert")
    assert json.loads((ckpt / CONFIG_FILE).read_text())["method"] == method
    for a, b in pairs:
        assert isinstance(a.model, torch.nn.Module) and sum(p.numel() for p in a.model.parameters()) > 0
        out_a = a.predict_action_chunk(window, torch.Generator().manual_seed(7))
        out_b = b.predict_action_chunk(window, torch.Generator().manual_seed(7))
        assert out_a.shape == (1, cfg.dims.horizon, width) and torch.equal(out_a, out_b)
    expected_training_only = 0
    if method == "clsdp":  # kinematics encoder + decoder of each agent's stage 1, not deployed
        from clsdp.models.contextualizer import KinematicsDecoder, KinematicsEncoder

        per_agent = sum(p.numel() for m in (KinematicsEncoder(cfg.contextualizer), KinematicsDecoder(cfg.contextualizer))
                        for p in m.parameters())
        expected_training_only = n * per_agent
    assert training_only_parameters(tmp_path, get_method(method), n) == expected_training_only
    assert (cfg.prior_encoder_name == "none") == (method != "clsdp")


def test_wo_cls_needs_no_stage1_and_has_no_cross_attention(tmp_path: Path, tiny_cfg: ExperimentConfig) -> None:
    cfg = _train_method(tiny_cfg, "wo_cls", tmp_path)
    assert not (tmp_path / "agent0" / "contextualizer").exists()
    policy = load_team_policies(tmp_path, "wo_cls", cfg.dims.num_agents)[0]
    expert = policy.model.expert
    assert policy.model.prior is None and expert.latent_to_tokens is None
    assert all(isinstance(level["attn"], torch.nn.Identity) for level in expert.unet.down)
    assert isinstance(expert.unet.mid["attn"], torch.nn.Identity)
    with pytest.raises(ValueError, match="method"):
        build_stage("contextualizer", cfg, SyntheticAgentDataset(4, cfg.dims).fit_normalizer(), None)


def test_mismatches_give_clear_errors(tmp_path: Path, tiny_cfg: ExperimentConfig) -> None:
    _train_method(tiny_cfg, "dp", tmp_path / "dp")
    with pytest.raises(ValueError, match="trained for 2 agents, but the task has 3"):
        load_team_policies(tmp_path / "dp", "dp", 3)
    with pytest.raises(ValueError, match="action dim"):
        load_team_policies(tmp_path / "dp", "dp", 2, action_dim=7)
    with pytest.raises(ValueError, match="is a 'dp' checkpoint, but method 'large_dp' was asked for"):
        load_team_policies(tmp_path / "dp", "large_dp", 2)
    with pytest.raises(FileNotFoundError, match="wo_cls"):
        load_team_policies(tmp_path / "dp", "wo_cls", 2)


def test_an_exported_team_loads_like_its_run_and_holds_only_deployment_files(tmp_path: Path,
                                                                              tiny_cfg: ExperimentConfig) -> None:
    from clsdp.runs.export import export_deployment
    from clsdp.runs.layout import DEPLOYMENT_MANIFEST

    torch.manual_seed(0)
    cfg = _train_method(tiny_cfg, "clsdp", tmp_path / "run")
    n = cfg.dims.num_agents
    out = export_deployment(tmp_path / "run", "clsdp", n, tmp_path / "shipped", {"trained_by": "test"})
    files = sorted(p.name for p in out.rglob("*") if p.is_file())
    assert files == sorted([DEPLOYMENT_MANIFEST] + ["config.json", "ema.safetensors"] * n)
    manifest = json.loads((out / DEPLOYMENT_MANIFEST).read_text())
    assert manifest["trained_by"] == "test" and manifest["training_only_parameters"] == \
        training_only_parameters(tmp_path / "run", get_method("clsdp"), n)
    local, _ = _windows(cfg)
    for a, b in zip(load_team_policies(tmp_path / "run", "clsdp", n), load_team_policies(out, "clsdp", n), strict=True):
        g1, g2 = torch.Generator().manual_seed(5), torch.Generator().manual_seed(5)
        assert torch.equal(a.predict_action_chunk(local, g1), b.predict_action_chunk(local, g2))
