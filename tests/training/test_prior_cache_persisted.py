"""The stage-2 prior cache kept in the run folder: a resumed CLS-DP training reads it instead of running
the prior over every frame again, and any change to the prior, the frames or the shift computes it anew."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from clsdp.cli import main
from clsdp.config import ExperimentConfig
from clsdp.data.build import BuildConfig, build_dataset
from clsdp.methods import prior_cache
from clsdp.methods.prior_cache import SHIFTED_VIEWS, PriorCachedDataset
from clsdp.models.contextualizer import ContextualizerPrior
from clsdp.runs.layout import latest_checkpoint
from clsdp.training.data import make_dataset
from helpers.demo_files import write_demo_file

FAST = ["--method", "clsdp", "--agent", "0", "--batch-size", "2", "--warmup-steps", "0", "--checkpoint-every", "1",
        "--log-every", "1"]


@pytest.fixture
def store(tmp_path: Path) -> Path:
    """Two fake episodes of 20 and 24 steps; the second is the validation episode."""
    h5 = write_demo_file(tmp_path / "demos", steps=(20, 24))
    out = tmp_path / "data.zarr"
    build_dataset(BuildConfig(demos=(h5,), out=out, image_size=64, val_ratio=0.5))
    return out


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
