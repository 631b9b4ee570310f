"""Normalizer: fit over axis 0, [-1, 1] range, constant dims, round-trip and save/load."""

from pathlib import Path

import numpy as np
import pytest
import torch

from clsdp.constants import ACTION, OBS_STATE, PRIV_FUTURE_STATES
from clsdp.normalizer import Normalizer


def _fitted() -> tuple[Normalizer, np.ndarray]:
    rng = np.random.default_rng(0)
    qpos = rng.uniform(-2.0, 3.0, size=(50, 9)).astype(np.float32)
    qpos[:, 8] = 0.04  # a constant finger joint
    action = rng.uniform(-1.0, 1.0, size=(50, 8)).astype(np.float32)
    return Normalizer.fit({OBS_STATE: qpos, ACTION: action}), qpos


def test_fit_maps_range_to_minus_one_one() -> None:
    norm, qpos = _fitted()
    out = norm.normalize(OBS_STATE, torch.from_numpy(qpos))
    assert torch.allclose(out[:, :8].min(0).values, -torch.ones(8), atol=1e-6)
    assert torch.allclose(out[:, :8].max(0).values, torch.ones(8), atol=1e-6)
    assert torch.all(out[:, 8] == 0.0)


def test_round_trip_and_alias() -> None:
    norm, qpos = _fitted()
    x = torch.from_numpy(qpos).reshape(5, 10, 9)  # (B, T, D)
    assert torch.allclose(norm.unnormalize(OBS_STATE, norm.normalize(OBS_STATE, x)), x, atol=1e-5)
    assert torch.equal(norm.normalize(PRIV_FUTURE_STATES, x), norm.normalize(OBS_STATE, x))
    with pytest.raises(KeyError):
        norm.normalize("unknown", x)


def test_save_load_and_state_dict(tmp_path: Path) -> None:
    norm, qpos = _fitted()
    norm.save(tmp_path / "norm.safetensors")
    loaded = Normalizer.load(tmp_path / "norm.safetensors")
    x = torch.from_numpy(qpos)
    assert torch.equal(loaded.normalize(OBS_STATE, x), norm.normalize(OBS_STATE, x))
    placeholder = Normalizer.identity(norm.dims())
    placeholder.load_state_dict(norm.state_dict())
    assert torch.equal(placeholder.normalize(ACTION, x[:, :8]), norm.normalize(ACTION, x[:, :8]))
    assert all(not b.requires_grad for b in placeholder.buffers())
