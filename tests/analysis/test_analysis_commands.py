"""`clsdp analyze attribution | attention | trace | latent-probe` end to end on a 1-step synthetic CLS-DP run."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from clsdp.analysis.attention_study import attention_masses
from clsdp.analysis.latent_probe import probe_r2
from clsdp.cli import main
from clsdp.config import ExperimentConfig
from clsdp.models.contextualizer import ContextualizerPrior
from helpers.cli import FAST_TRAIN
from helpers.demo_files import build_fake_store

FAST = ["--synthetic", "--synthetic-samples", "4", "--steps", "1", *FAST_TRAIN]
CAMERA = ["--camera-height", "32", "--camera-width", "32"]


@pytest.fixture(scope="module")
def run_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("analysis") / "run"
    main(["train", "contextualizer", *FAST, "--out", str(root)])
    main(["train", "action-expert", *FAST, "--out", str(root)])
    return root


def test_attribution_writes_a_strip_and_checked_maps(run_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "attribution"
    main(["analyze", "attribution", "--task", "LiftBarrier", "--checkpoint", str(run_root), "--method", "clsdp",
          "--steps", "0", "2", "--ig-steps", "8", *CAMERA, "--out", str(out)])
    result = json.loads((out / "attribution.json").read_text())
    assert result["schema"] == "clsdp.attribution/1" and result["commit"] and result["config"]["agent"] == 0
    (maps,) = result["methods"].values()
    assert [m["step"] for m in maps] == [0, 2]
    assert all(m["completeness_error"] == abs(m["attribution_sum"] - (m["target"] - m["baseline_target"])) for m in maps)
    assert (out / "attribution.png").read_bytes().startswith(b"\x89PNG")


def test_attention_masses_split_between_text_and_image(run_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "attention"
    main(["analyze", "attention", "--task", "LiftBarrier", "--checkpoint", str(run_root), "--seeds", "2",
          "--instructions", "3", *CAMERA, "--out", str(out)])
    result = json.loads((out / "attention.json").read_text())
    assert result["schema"] == "clsdp.attention/2" and len(result["agents"]) == 2
    assert set(result["readings"]) == {"delta", "delta_per_token"}
    for agent in result["agents"]:
        assert agent["text_mass"] + agent["image_mass"] == pytest.approx(1.0, abs=1e-5)
        assert agent["delta"] == pytest.approx(agent["text_mass"] - agent["image_mass"])
        # per token: the masses over each pair's token counts (the image's is fixed, the text's varies by phrasing)
        assert agent["image_weight_per_token"] == pytest.approx(agent["image_mass"] / agent["image_tokens"])
        assert 0 < agent["text_weight_per_token"] < agent["text_mass"]
        assert agent["delta_per_token"] == pytest.approx(agent["text_weight_per_token"] - agent["image_weight_per_token"])
        heads = len(agent["text_mass_per_layer_and_head"][0])
        assert heads > 1 and sum(agent["text_mass_per_layer_and_head"][0]) / heads == pytest.approx(agent["text_mass"])
    assert (out / "attention.png").read_bytes().startswith(b"\x89PNG")


def test_a_trace_records_every_step_of_the_evaluated_episode(run_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "trace"
    main(["analyze", "trace", "--task", "LiftBarrier", "--checkpoint", str(run_root), "--seed-split", "val",
          "--episode", "2", "--max-steps", "4", *CAMERA, "--out", str(out)])
    trace = json.loads((out / "trace.json").read_text())
    assert trace["schema"] == "clsdp.trace/1" and trace["seed"] == 900_002 and trace["commit"]
    series = trace["series"]
    assert series["step"] == [1, 2, 3, 4]
    assert set(series["tcp"]) == set(series["qpos"]) == set(series["gripper"]) == {"panda-0", "panda-1"}
    assert len(series["gripper"]["panda-0"]) == 4 and all(len(p) == 3 for p in series["tcp"]["panda-1"])
    assert all(len(q) == 9 for q in series["qpos"]["panda-0"]) and series["objects"]
    assert all(len(points) == 4 for points in series["objects"].values())
    assert isinstance(trace["first_steps"], dict)
    assert (out / "trace.png").read_bytes().startswith(b"\x89PNG")
    with pytest.raises(SystemExit, match="--episode must be >= 0"):
        main(["analyze", "trace", "--task", "LiftBarrier", "--checkpoint", str(run_root), "--episode", "-1", *CAMERA,
              "--out", str(tmp_path / "bad")])


def test_bad_options_are_one_line(run_root: Path, tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="give one --method per --checkpoint"):
        main(["analyze", "attribution", "--task", "LiftBarrier", "--checkpoint", str(run_root), str(run_root),
              "--method", "clsdp", "--out", str(tmp_path / "a")])
    with pytest.raises(SystemExit, match="has no contextualizer prior"):
        main(["train", "action-expert", *FAST, "--method", "wo_cls", "--out", str(tmp_path / "wo")])
        main(["analyze", "attention", "--task", "LiftBarrier", "--checkpoint", str(tmp_path / "wo"), "--method",
              "wo_cls", *CAMERA, "--out", str(tmp_path / "b")])
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_a_run_trained_on_another_task_is_refused_before_any_rollout(run_root: Path, tmp_path: Path) -> None:
    other = tmp_path / "placefood_run"
    shutil.copytree(run_root, other)
    for config in other.glob("agent*/action-expert/checkpoints/step_*/config.json"):
        config.write_text(json.dumps({**json.loads(config.read_text()), "task": "PlaceFood-rf"}))
    expected = "--task LiftBarrier: the policies of .* were trained on PlaceFood demos"
    with pytest.raises(SystemExit, match=expected):
        main(["analyze", "attribution", "--task", "LiftBarrier", "--checkpoint", str(other), "--method", "clsdp",
              *CAMERA, "--out", str(tmp_path / "a")])
    with pytest.raises(SystemExit, match=expected):
        main(["analyze", "attention", "--task", "LiftBarrier", "--checkpoint", str(other), *CAMERA,
              "--out", str(tmp_path / "b")])
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_attention_masses_average_over_frames_and_phrasings(tiny_cfg: ExperimentConfig) -> None:
    prior = ContextualizerPrior(tiny_cfg.contextualizer).eval()
    images = torch.rand(3, 3, 32, 32, generator=torch.Generator().manual_seed(0))
    masses = attention_masses(prior, images, ["lift the pot together", "lift it now"])
    text, image = masses.text, masses.image
    assert text.shape == image.shape == (tiny_cfg.contextualizer.fusion_layers,)
    assert ((text + image) == pytest.approx(1.0, abs=1e-5)) and (text > 0).all() and (image > 0).all()
    assert masses.image_tokens == 4 and 0 < masses.text_tokens <= 16  # 2x2 cells; real tokens of 16 slots
    heads = tiny_cfg.contextualizer.n_heads
    assert masses.text_per_head.shape == masses.text_per_token.shape == (tiny_cfg.contextualizer.fusion_layers, heads)
    assert masses.image_per_token == pytest.approx((1 - masses.text_per_head) / 4)


def test_a_latent_probe_scores_z_on_the_validation_episodes(run_root: Path, tmp_path: Path) -> None:
    store = build_fake_store(tmp_path, steps=(20, 24, 22, 26), val_ratio=0.5)
    out = tmp_path / "probe"
    main(["analyze", "latent-probe", "--checkpoint", str(run_root), "--dataset", str(store), "--stride", "3",
          "--out", str(out)])
    result = json.loads((out / "latent_probe.json").read_text())
    assert result["schema"] == "clsdp.latent_probe/1" and result["commit"] and len(result["agents"]) == 2
    agent0 = result["agents"][0]
    assert set(agent0["r2"]) == {"qpos of agent 1", "progress"}
    assert set(agent0["r2"]["progress"]) == {"own_qpos", "z", "own_qpos+z"} and agent0["frames"]["val"] > 0
    assert agent0["z_gain"]["progress"] == agent0["r2"]["progress"]["own_qpos+z"] - agent0["r2"]["progress"]["own_qpos"]
    assert (out / "latent_probe.png").read_bytes().startswith(b"\x89PNG")


def test_a_probe_finds_a_linear_signal_and_not_noise() -> None:
    rng = np.random.default_rng(0)
    x_train, x_val = rng.normal(size=(200, 4)), rng.normal(size=(100, 4))
    signal = np.array([[1.0], [-2.0], [0.5], [0.0]])
    r2 = probe_r2(x_train, x_train @ signal + 0.1 * rng.normal(size=(200, 1)), x_val, x_val @ signal)
    noise = probe_r2(x_train, rng.normal(size=(200, 3)), x_val, rng.normal(size=(100, 3)))
    assert r2 > 0.99 and noise < 0.05


def test_a_store_without_validation_episodes_is_refused(run_root: Path, tmp_path: Path) -> None:
    store = build_fake_store(tmp_path, val_ratio=0.0)
    with pytest.raises(SystemExit, match="no validation episodes: build it with --val-ratio > 0"):
        main(["analyze", "latent-probe", "--checkpoint", str(run_root), "--dataset", str(store), "--out", str(tmp_path / "p")])
