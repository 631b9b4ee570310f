"""`clsdp bench data`: what a training batch costs to read from a real store, images lazy vs in RAM.

Training reads its windows from the `clsdp data build` store; without `TrainConfig.cache_images`
(the paper preset) each sample decompresses the zarr chunks its image frames lie in, with it (the
cpu preset) the images are copied into RAM when training starts. This times the same
shuffled batches (a seeded order, torch's default collate, one process) from one store opened both
ways, in alternating rounds so that a noisy CPU affects both alike: the median milliseconds per
batch of each, their ratio, the seconds the in-RAM copy takes to make, and its size.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from pathlib import Path
from typing import Any

import torch
from torch.utils.data import DataLoader, Dataset

from clsdp.config import PRESETS
from clsdp.config.dims import TaskDims
from clsdp.data.store import DatasetStore
from clsdp.data.windows import RecordedWindows
from clsdp.methods.spec import DataView
from clsdp.speed.timing import median_seconds


def _open(store: Path, view: DataView, dims: TaskDims, cache_images: bool) -> tuple[Dataset, float]:
    """The training split of `view`'s windows (agent 0 where the view has one) and its opening seconds."""
    t0 = time.perf_counter()
    source = RecordedWindows(store, dims, cache_train_images=cache_images)
    dataset, _ = view.open(source, None if view is DataView.JOINT else 0, "train")
    return dataset, time.perf_counter() - t0


def _batch_seconds(dataset: Dataset, batch_size: int, batches: int, seed: int) -> float:
    """Median seconds per batch over `batches` batches of a seeded shuffled order (first one untimed)."""
    loader = iter(DataLoader(dataset, batch_size=batch_size, shuffle=True,
                             generator=torch.Generator().manual_seed(seed)))
    return median_seconds(lambda: next(loader), batches, warmup=1)


def bench_data_loading(store: Path, view: DataView = DataView.JOINT, preset: str = "cpu", batch_size: int | None = None,
                       batches: int = 20, rounds: int = 3, num_threads: int = 1) -> dict[str, Any]:
    """Median ms per batch with images read lazily and from RAM, side by side on `store` (at its stored
    image size; the preset gives the window's history and horizon and the default batch size)."""
    if not Path(store).is_dir():
        raise FileNotFoundError(f"--store {store}: no such folder (build one with `clsdp data build`)")
    torch.set_num_threads(num_threads)
    cfg = PRESETS[preset]()
    batch_size = batch_size or cfg.stage2.batch_size
    dims = dataclasses.replace(cfg.dims, image_size=DatasetStore.open(store).meta.image_size)
    lazy, _ = _open(store, view, dims, cache_images=False)
    cached, cache_seconds = _open(store, view, dims, cache_images=True)
    per_round: dict[str, list[float]] = {"lazy": [], "cached": []}
    for r in range(rounds):
        per_round["lazy"].append(_batch_seconds(lazy, batch_size, batches, seed=r))
        per_round["cached"].append(_batch_seconds(cached, batch_size, batches, seed=r))
    lazy_ms = 1000 * statistics.median(per_round["lazy"])
    cached_ms = 1000 * statistics.median(per_round["cached"])
    return {
        "store": str(store), "view": view.value, "preset": preset, "batch_size": batch_size,
        "batches_per_round": batches, "rounds": rounds, "num_threads": num_threads, "samples": len(lazy),
        "lazy_ms_per_batch": lazy_ms, "cached_ms_per_batch": cached_ms, "lazy_over_cached": lazy_ms / cached_ms,
        "cache_seconds": cache_seconds, "cache_mib": cached.cached_image_bytes / 2**20,
        "rounds_ms": {k: [1000 * s for s in v] for k, v in per_round.items()},
    }
