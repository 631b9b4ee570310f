"""Min-max normalization of actions and joint states to [-1, 1], stored with the weights.

`Normalizer.fit` reads per-key arrays shaped (N, D) from the dataset builder; the fitted
statistics live in non-grad buffers, so they travel inside every model checkpoint (and EMA
copies them rather than averaging them). `save` / `load` write and read a standalone
safetensors file, the format the dataset build leaves next to its arrays.

Keys are the batch keys of `clsdp.constants`. `PRIV_FUTURE_STATES` holds joint positions like
`OBS_STATE`, so it is normalized with the qpos statistics unless it was fitted on its own.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load_file, save_file

from clsdp.constants import OBS_STATE, PRIV_FUTURE_STATES

STATS_ALIASES: dict[str, str] = {PRIV_FUTURE_STATES: OBS_STATE}
"""Key -> key whose statistics it borrows when it has none of its own."""

MIN_RANGE = 1e-4
"""A dimension whose max - min is below this is treated as constant (maps to 0, no blow-up)."""

_KEYS_METADATA = "normalizer_keys"


def _buffer_name(key: str, stat: str) -> str:
    """Buffer names may not contain dots; batch keys do (``observation.state``)."""
    return f"{key.replace('.', '__')}___{stat}"


class Normalizer(torch.nn.Module):
    """Per-key affine map of the last axis to [-1, 1]; buffers `<key>___min`, `<key>___max`."""

    def __init__(self, stats: dict[str, tuple[torch.Tensor, torch.Tensor]]) -> None:
        """`stats` maps a batch key to its (min, max), each a (D,) tensor."""
        super().__init__()
        self.keys = tuple(stats)
        for key, (lo, hi) in stats.items():
            if lo.shape != hi.shape or lo.ndim != 1:
                raise ValueError(f"{key}: min {tuple(lo.shape)} and max {tuple(hi.shape)} must be equal (D,)")
            self.register_buffer(_buffer_name(key, "min"), lo.detach().float().clone())
            self.register_buffer(_buffer_name(key, "max"), hi.detach().float().clone())

    @classmethod
    def fit(cls, arrays: dict[str, np.ndarray]) -> Normalizer:
        """Statistics over axis 0 of each (N, D) array."""
        stats = {}
        for key, arr in arrays.items():
            if arr.ndim != 2 or arr.shape[0] == 0:
                raise ValueError(f"{key}: expected a non-empty (N, D) array, got shape {arr.shape}")
            t = torch.as_tensor(np.asarray(arr, dtype=np.float32))
            stats[key] = (t.min(dim=0).values, t.max(dim=0).values)
        return cls(stats)

    @classmethod
    def identity(cls, dims: dict[str, int]) -> Normalizer:
        """Placeholder with min=-1, max=1 (a no-op), shaped so a fitted state_dict loads into it."""
        return cls({k: (-torch.ones(d), torch.ones(d)) for k, d in dims.items()})

    def _stats_key(self, key: str) -> str:
        if key in self.keys:
            return key
        alias = STATS_ALIASES.get(key)
        if alias in self.keys:
            return alias
        raise KeyError(f"Normalizer has no statistics for {key!r}; it holds {list(self.keys)}")

    def _scale_offset(self, key: str) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-dim (scale, offset) with normalized = x * scale + offset; each (D,)."""
        k = self._stats_key(key)
        lo, hi = getattr(self, _buffer_name(k, "min")), getattr(self, _buffer_name(k, "max"))
        span = hi - lo
        const = span < MIN_RANGE
        scale = torch.where(const, torch.ones_like(span), 2.0 / span.clamp_min(MIN_RANGE))
        offset = torch.where(const, -lo, -1.0 - lo * scale)
        return scale, offset

    def normalize(self, key: str, x: torch.Tensor) -> torch.Tensor:
        """(..., D) raw values -> (..., D) in [-1, 1] over the fitted range."""
        scale, offset = self._scale_offset(key)
        return x * scale.to(x) + offset.to(x)

    def unnormalize(self, key: str, x: torch.Tensor) -> torch.Tensor:
        """(..., D) normalized values -> (..., D) raw values; inverse of `normalize`."""
        scale, offset = self._scale_offset(key)
        return (x - offset.to(x)) / scale.to(x)

    def dims(self) -> dict[str, int]:
        """Key -> D, enough to rebuild an `identity` placeholder of the same shape."""
        return {k: int(getattr(self, _buffer_name(k, "min")).shape[0]) for k in self.keys}

    def save(self, path: str | Path) -> None:
        """Write the buffers to a safetensors file; the key names go in its metadata."""
        tensors = {name: t.contiguous() for name, t in self.state_dict().items()}
        save_file(tensors, str(path), metadata={_KEYS_METADATA: json.dumps(list(self.keys))})

    @classmethod
    def load(cls, path: str | Path) -> Normalizer:
        """Read a file written by `save`."""
        from safetensors import safe_open

        with safe_open(str(path), framework="pt") as f:
            keys = json.loads(f.metadata()[_KEYS_METADATA])
        tensors = load_file(str(path))
        return cls({k: (tensors[_buffer_name(k, "min")], tensors[_buffer_name(k, "max")]) for k in keys})
