"""Learning diagnostics: open-loop error (falls when a model overfits), logging while training,
`clsdp diagnose open-loop`, and z deployed as asked (`--latent-from`)."""

import dataclasses
import json
import shlex
from pathlib import Path

import pytest
import torch

from clsdp.cli import main
from clsdp.config import ExperimentConfig, apply_overrides
from clsdp.data.store import DatasetStore
from clsdp.diagnostics.measure import OpenLoopArgs, apply_latent_from, parse_sampler, run_open_loop
from clsdp.diagnostics.open_loop import open_loop_error, window_errors
from clsdp.methods import configure
from clsdp.models.contextualizer import ContextualizerPrior
from clsdp.runs.layout import latest_checkpoint
from clsdp.training.data import make_dataset
from clsdp.training.loop import train
from clsdp.training.stages import build_stage
from clsdp.training.validation import ValidationData, make_evaluator
from helpers.demo_files import build_fake_store


@pytest.fixture
def store(tmp_path: Path) -> Path:
    """Two fake episodes of 30 steps; the second is the validation episode."""
    return build_fake_store(tmp_path, store="data.zarr", steps=(30, 30), image_hw=(32, 32), image_size=32, val_ratio=0.5)


def _wo_cls(cfg: ExperimentConfig, steps: int) -> ExperimentConfig:
    cfg = apply_overrides(configure(cfg, "wo_cls"), ["action_expert.diffusion.prediction_type=sample"])
    return dataclasses.replace(cfg, stage2=dataclasses.replace(cfg.stage2, steps=steps, checkpoint_every=steps,
                                                               log_every=steps, warmup_steps=5))


def test_window_errors_use_the_executed_arm_joints_only() -> None:
    from clsdp.config.dims import TaskDims

    dims = TaskDims(history=2, horizon=4, n_action_steps=2)  # executed: chunk indices 1, 2
    pred, target = torch.zeros(1, 4, 8), torch.zeros(1, 4, 8)
    target[0, 0, :7] = 9.0  # not executed
    target[0, 1, 3] = 0.5  # executed arm joint
    target[0, 2, 7] = 1.0  # executed gripper
    target[0, 2, 0] = 3.0  # executed, but padded
    arm, grip = window_errors(pred, target, torch.tensor([[False, False, True, True]]), dims)
    assert arm.tolist() == [0.5] and grip.tolist() == [0.0]


def test_open_loop_error_falls_when_a_model_overfits_one_episode(store: Path, tiny_cfg: ExperimentConfig,
                                                                 tmp_path: Path) -> None:
    cfg = _wo_cls(tiny_cfg, steps=150)
    train_ds, normalizer = make_dataset(store, 0, cfg.dims)
    stage = build_stage("action-expert", cfg, normalizer, None)
    before = open_loop_error(stage.model, train_ds, cfg.dims).median
    train(stage, train_ds, tmp_path / "run", cfg)
    after = open_loop_error(stage.model, train_ds, cfg.dims).median
    assert after < 0.5 * before


def test_training_logs_validation_loss_and_open_loop_error(store: Path, tiny_cfg: ExperimentConfig,
                                                           tmp_path: Path) -> None:
    cfg = _wo_cls(tiny_cfg, steps=4)
    cfg = dataclasses.replace(cfg, stage2=dataclasses.replace(cfg.stage2, eval_every=2))
    train_ds, normalizer = make_dataset(store, 0, cfg.dims)
    val_ds, _ = make_dataset(store, 0, cfg.dims, split="val")
    assert set(train_ds.episodes).isdisjoint(val_ds.episodes)
    stage = build_stage("action-expert", cfg, normalizer, None)
    stage = dataclasses.replace(stage, evaluate=make_evaluator(ValidationData(val_ds, train_ds, loss_batches=2),
                                                               stage.loss_kwargs, cfg.dims))
    train(stage, train_ds, tmp_path / "agent0" / "action-expert", cfg)
    rows = [json.loads(line) for line in (tmp_path / "agent0" / "action-expert" / "metrics.jsonl").open()]
    evaluated = [r for r in rows if "val/loss" in r]
    assert [r["step"] for r in evaluated] == [2, 4]
    assert {"open_loop/train/arm_median", "open_loop/val/arm_median"} <= evaluated[0].keys()

    report = run_open_loop(OpenLoopArgs(checkpoint=tmp_path, dataset=store, samplers=("default", "ddpm"),
                                        out=tmp_path / "diag"))
    assert set(report["policies"]["agent0"]) == {"default/train", "default/val", "ddpm/train", "ddpm/val"}
    assert (tmp_path / "diag" / "open_loop_agent0.png").read_bytes().startswith(b"\x89PNG")
    assert report["dataset_fingerprint"] == DatasetStore.open(store).fingerprint
    assert report["config"]["samplers"] == ["default", "ddpm"] and report["commit"]
    # The recorded command line writes the same measurements again.
    program, *argv = shlex.split(report["command"].replace(str(tmp_path / "diag"), str(tmp_path / "again")))
    assert program == "clsdp"
    main(argv)
    again = json.loads((tmp_path / "again" / "open_loop.json").read_text())
    assert again["policies"] == report["policies"]

    # A policy without a latent measures as it is and says that --latent-from was ignored.
    zero = run_open_loop(OpenLoopArgs(checkpoint=tmp_path, dataset=store, latent_from="zero", out=tmp_path / "zero"))
    assert zero["notes"] == {"agent0": "no latent: ignored --latent-from zero"}
    assert "--latent-from zero" in zero["command"] and zero["config"]["latent_from"] == "zero"
    assert zero["policies"]["agent0"]["default/val"] == report["policies"]["agent0"]["default/val"]


def test_open_loop_measures_the_named_policies_only(store: Path, tiny_cfg: ExperimentConfig, tmp_path: Path) -> None:
    cfg = _wo_cls(tiny_cfg, steps=2)
    train_ds, normalizer = make_dataset(store, 0, cfg.dims)
    train(build_stage("action-expert", cfg, normalizer, None), train_ds, tmp_path / "agent0" / "action-expert", cfg)
    (tmp_path / "agent1" / "action-expert" / "checkpoints").mkdir(parents=True)  # still training: no checkpoint yet
    with pytest.raises(FileNotFoundError, match="agent1"):
        run_open_loop(OpenLoopArgs(checkpoint=tmp_path, dataset=store, out=tmp_path / "all"))

    report = run_open_loop(OpenLoopArgs(checkpoint=tmp_path, dataset=store, policies=("agent0",),
                                        out=tmp_path / "diag"))
    assert set(report["policies"]) == {"agent0"} and "--policies agent0" in report["command"]
    with pytest.raises(ValueError, match="no policy folder agent7 .*agent0, agent1"):
        run_open_loop(OpenLoopArgs(checkpoint=tmp_path, dataset=store, policies=("agent7",), out=tmp_path / "x"))


def test_sampler_specs_are_parsed_with_clear_errors() -> None:
    assert parse_sampler("ddim:10") == {"sampler": "ddim", "num_inference_steps": 10}
    assert parse_sampler("default") == {}
    with pytest.raises(ValueError, match="ddim:<steps>"):
        parse_sampler("ddim:ten")


def test_latent_from_the_prior_mean_removes_the_sampling_noise(store: Path, tiny_cfg: ExperimentConfig) -> None:
    from torch.utils.data import default_collate

    from clsdp.models.action_expert import ActionExpert, CLSDPAgent

    ds, normalizer = make_dataset(store, 0, tiny_cfg.dims)
    prior = ContextualizerPrior(tiny_cfg.contextualizer).eval()
    agent = CLSDPAgent(ActionExpert(tiny_cfg.action_expert, normalizer), prior).eval()
    batch = default_collate([ds[0], ds[5]])
    sampled = agent.sample_latent(batch, torch.Generator().manual_seed(0))
    agent.latent_from = "mean"
    mean = agent.sample_latent(batch, torch.Generator().manual_seed(0))
    with torch.no_grad():
        mu, _ = prior(batch["observation.image"][:, -1], batch["instruction"])
    assert torch.allclose(mean, mu) and not torch.allclose(sampled, mu)


def test_latent_from_zero_deploys_z_equal_to_zero(store: Path, tiny_cfg: ExperimentConfig) -> None:
    from torch.utils.data import default_collate

    from clsdp.models.action_expert import ActionExpert, CLSDPAgent

    ds, normalizer = make_dataset(store, 0, tiny_cfg.dims)
    agent = CLSDPAgent(ActionExpert(tiny_cfg.action_expert, normalizer), ContextualizerPrior(tiny_cfg.contextualizer)).eval()
    agent.latent_from = "zero"
    z = agent.sample_latent(default_collate([ds[0], ds[5]]), torch.Generator().manual_seed(0))
    assert z.shape == (2, tiny_cfg.contextualizer.latent_dim) and not z.any()


def test_open_loop_check_deploys_z_as_asked(store: Path, tiny_cfg: ExperimentConfig) -> None:
    from clsdp.models.action_expert import ActionExpert, CLSDPAgent

    _, normalizer = make_dataset(store, 0, tiny_cfg.dims)
    agent = CLSDPAgent(ActionExpert(tiny_cfg.action_expert, normalizer), ContextualizerPrior(tiny_cfg.contextualizer))
    assert apply_latent_from(agent, "zero") is None and agent.latent_from == "zero"
    assert apply_latent_from(agent, "sample") is None and agent.latent_from == "sample"
    assert apply_latent_from(torch.nn.Linear(2, 2), "mean") == "no latent: ignored --latent-from mean"
    assert apply_latent_from(torch.nn.Linear(2, 2), "sample") is None


def test_open_loop_refuses_a_store_of_another_task(store: Path, tiny_cfg: ExperimentConfig, tmp_path: Path) -> None:
    cfg = _wo_cls(tiny_cfg, steps=2)
    train_ds, normalizer = make_dataset(store, 0, cfg.dims)
    run = tmp_path / "agent0" / "action-expert"
    train(build_stage("action-expert", cfg, normalizer, None), train_ds, run, cfg)
    config = latest_checkpoint(run) / "config.json"
    config.write_text(json.dumps({**json.loads(config.read_text()), "task": "PlaceFood-rf"}))  # as training records it
    with pytest.raises(ValueError, match=r"--dataset .*data\.zarr holds LiftBarrier demos, but the policies of .* were "
                                         r"trained on PlaceFood demos"):
        run_open_loop(OpenLoopArgs(checkpoint=tmp_path, dataset=store, policies=("agent0",), out=tmp_path / "diag"))
