"""The stage-2 prior cache: the prior of each current frame (or of shifted views of it, as the cpu preset
asks), kept in the run folder so that a resumed CLS-DP training reads it instead of running the prior over
every frame again, and computed anew on any change to the prior, the frames or the shift."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch

from clsdp.cli import main
from clsdp.config import ExperimentConfig, apply_overrides, cpu_preset
from clsdp.constants import PRIOR_LOG_STD, PRIOR_MEAN
from clsdp.methods import METHODS, configure, prior_cache
from clsdp.methods.prior_cache import SHIFTED_VIEWS, PriorCachedDataset
from clsdp.models.contextualizer import ContextualizerPrior
from clsdp.runs.layout import latest_checkpoint
from clsdp.training.data import make_dataset
from helpers.cli import FAST_TRAIN
from helpers.demo_files import build_fake_store

FAST = ["--method", "clsdp", "--agent", "0", *FAST_TRAIN]


@pytest.fixture
def store(tmp_path: Path) -> Path:
    """Two fake episodes of 20 and 24 steps; the second is the validation episode."""
    return build_fake_store(tmp_path, store="data.zarr", val_ratio=0.5)


def _refuse_to_compute(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*args, **kwargs):
        raise AssertionError("the prior ran although its statistics were cached")
    monkeypatch.setattr(prior_cache, "prior_statistics", refuse)


def test_a_saved_cache_is_read_back_and_any_change_computes_another(store: Path, tiny_cfg: ExperimentConfig,
                                                                    tmp_path: Path,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    train, val = make_dataset(store, 0, tiny_cfg.dims)[0], make_dataset(store, 0, tiny_cfg.dims, split="val")[0]
    prior = ContextualizerPrior(tiny_cfg.contextualizer).eval()
    cache = tmp_path / "cache"
    first = PriorCachedDataset(train, prior, shift=4, cache_dir=cache)
    assert first.mu.shape == (len(train), SHIFTED_VIEWS, tiny_cfg.contextualizer.latent_dim)
    [saved] = cache.glob("prior_cache_*.npz")
    assert not list(cache.glob(".*"))  # no temporary left behind

    with monkeypatch.context() as patch:
        _refuse_to_compute(patch)
        again = PriorCachedDataset(train, prior, shift=4, cache_dir=cache)
    assert np.array_equal(again.mu, first.mu) and np.array_equal(again.log_std, first.log_std)

    PriorCachedDataset(val, prior, shift=4, cache_dir=cache)  # other frames
    PriorCachedDataset(train, prior, cache_dir=cache)  # no shift
    weights = {name: tensor.clone() for name, tensor in prior.state_dict().items()}
    with torch.no_grad():
        next(prior.parameters()).add_(1.0)  # another prior
    PriorCachedDataset(train, prior, shift=4, cache_dir=cache)
    assert len(list(cache.glob("prior_cache_*.npz"))) == 4

    saved.write_bytes(b"not a cache")  # a damaged file is computed again and replaced
    prior.load_state_dict(weights)
    mended = PriorCachedDataset(train, prior, shift=4, cache_dir=cache)
    assert np.array_equal(mended.mu, first.mu)
    with np.load(saved) as data:
        assert np.array_equal(data["mu"], mended.mu)


def test_a_resumed_stage_two_reads_the_cache_of_its_run_folder(store: Path, tmp_path: Path,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    run = tmp_path / "run"
    base = [*FAST, "--dataset", str(store), "--out", str(run)]
    main(["train", "contextualizer", *base, "--steps", "1"])
    main(["train", "action-expert", *base, "--steps", "1"])
    stage_dir = run / "agent0" / "action-expert"
    assert len(list(stage_dir.glob("prior_cache_*.npz"))) == 2  # the training and validation frames

    _refuse_to_compute(monkeypatch)
    main(["train", "action-expert", *base, "--steps", "2", "--resume"])
    assert latest_checkpoint(stage_dir).name == "step_00000002"


def test_prior_cache_holds_the_prior_of_each_current_frame(store: Path, tiny_cfg: ExperimentConfig) -> None:
    ds, _ = make_dataset(store, 1, tiny_cfg.dims)
    prior = ContextualizerPrior(tiny_cfg.contextualizer).eval()
    cached = PriorCachedDataset(ds, prior)
    item = cached[7]
    with torch.no_grad():
        mu, log_std = prior(item["observation.image"][-1:], [item["instruction"]])
    assert torch.allclose(item[PRIOR_MEAN], mu[0], atol=1e-5) and torch.allclose(item[PRIOR_LOG_STD], log_std[0], atol=1e-5)
    assert cached.episodes == ds.episodes and np.array_equal(cached.steps, ds.steps)


def test_shifted_prior_cache_holds_shifted_views_of_each_frame(tiny_cfg: ExperimentConfig) -> None:
    """latent_image_shift: each sample reads the prior of one of SHIFTED_VIEWS shifted copies of its frame."""

    class Frames:  # a windowed dataset's frame access, with textured images (the fake demos' are uniform)
        images = torch.rand(12, 3, 32, 32, generator=torch.Generator().manual_seed(0))

        def __len__(self) -> int:
            return len(self.images)

        def __getitem__(self, index: int) -> dict:
            return {}

        def current_frame(self, index: int) -> tuple[torch.Tensor, str]:
            return self.images[index], "lift"

    prior = ContextualizerPrior(tiny_cfg.contextualizer).eval()
    plain, shifted = PriorCachedDataset(Frames(), prior), PriorCachedDataset(Frames(), prior, shift=4)
    assert shifted.mu.shape == (12, SHIFTED_VIEWS, plain.mu.shape[1])
    assert not np.allclose(shifted.mu[7], plain.mu[7][None])  # the views are not the frame as it is
    assert np.array_equal(PriorCachedDataset(Frames(), prior, shift=4).mu, shifted.mu)  # a fixed seed
    torch.manual_seed(0)
    means = {tuple(shifted[7][PRIOR_MEAN].numpy()) for _ in range(40)}
    assert len(means) > 1 and means <= {tuple(view) for view in shifted.mu[7]}
    with pytest.raises(ValueError, match="latent_image_shift"):
        dataclasses.replace(tiny_cfg.action_expert, latent_image_shift=-1)
    with pytest.raises(ValueError, match="latent_image_shift needs use_latent"):
        dataclasses.replace(tiny_cfg.action_expert, use_latent=False, latent_image_shift=4)


@pytest.mark.parametrize("method", sorted(METHODS))
def test_cpu_preset_shifts_z_as_the_policy_image_and_methods_without_latent_drop_it(method: str) -> None:
    """The cpu recipe draws stage 2's z from frames shifted as much as the policy's own image; a method
    without a latent has no z, so its config carries no shift (it would be refused)."""
    poses = [f"{part}.dims.object_pose_dim=7" for part in ("contextualizer", "action_expert")]  # state_dp reads them
    preset = apply_overrides(cpu_preset(), poses)
    cfg = configure(preset, method)
    expert = cfg.action_expert
    if expert.use_latent:
        assert expert.latent_image_shift == expert.image_head.random_shift > 0
    else:
        assert expert.latent_image_shift == 0
