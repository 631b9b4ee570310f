"""Where training gets its data: dataset construction and a deterministic, resumable batch order.

`window_source` is the one place that chooses between a dataset on disk (the `clsdp data build`
output, `clsdp.data.windows.RecordedWindows`) and synthetic data; `open_training_data` opens the
windows a method's `DataView` names from it (`DataView.open`, as the open-loop diagnostic does).
`EpochBatchSampler` shards a seeded per-epoch permutation over the processes and can start
mid-epoch, so `--resume` reproduces the exact batch sequence of an uninterrupted run without
loading the skipped samples.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Collection, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch.utils.data import Dataset, Sampler

from clsdp.config.dims import TaskDims
from clsdp.constants import PRIV_FUTURE_STATES, PRIV_OBJECT_POSE
from clsdp.data.dataset import Split
from clsdp.data.windows import RecordedWindows, WindowSource
from clsdp.methods.spec import DataView
from clsdp.normalizer import Normalizer
from clsdp.runs.layout import CAMERA_HW, DATASET_FINGERPRINT, TRAINED_TASK
from clsdp.training.synthetic import SyntheticWindows


def window_source(path: Path | None, dims: TaskDims, synthetic_samples: int = 0,
                  observation_keys: Collection[str] | None = None, cache_train_images: bool = False) -> WindowSource:
    """The windows of the store at `path` (`clsdp data build`; `cache_train_images`: the training
    split's images in RAM), or, for `path=None`, `synthetic_samples` synthetic ones; both hold the
    geometry keys among `observation_keys`."""
    if path is None:
        return SyntheticWindows(synthetic_samples, dims, observation_keys)
    return RecordedWindows(Path(path), dims, observation_keys, cache_train_images)


def make_dataset(
    path: Path | None, agent_index: int, dims: TaskDims, synthetic_samples: int = 0, split: Split = "train",
    observation_keys: Collection[str] | None = None,
) -> tuple[Dataset, Normalizer]:
    """Agent `agent_index`'s windows of `split` and the normalizer `clsdp data build` fitted for it
    (`path=None`: synthetic; see `window_source`)."""
    return window_source(path, dims, synthetic_samples, observation_keys).own(agent_index, split)


def make_joint_dataset(
    path: Path | None, dims: TaskDims, synthetic_samples: int = 0, split: Split = "train",
    observation_keys: Collection[str] | None = None, agent_index: int | None = None,
) -> tuple[Dataset, Normalizer]:
    """All agents' windows with the joint action, and the joint normalizer, for the centralized
    baselines; with `agent_index` i, agent i's own action and its statistics (see
    `RecordedWindows.joint`); `path=None` is synthetic."""
    return window_source(path, dims, synthetic_samples, observation_keys).joint(agent_index, split)


@dataclass(frozen=True)
class TrainingData:
    """A stage's training and validation windows, their normalizer, and where they came from."""

    train: Dataset
    val: Dataset | None
    normalizer: Normalizer
    provenance: dict[str, Any]
    """Checkpoint config entries about the data: the demos' camera size and the dataset's fingerprint
    (empty for synthetic data)."""

    def map(self, fn: Callable[[Dataset], Dataset]) -> TrainingData:
        """Both splits passed through `fn` (e.g. a method's `prepare_data`)."""
        return dataclasses.replace(self, train=fn(self.train), val=None if self.val is None else fn(self.val))


def open_training_data(path: Path | None, view: DataView, agent: int | None, dims: TaskDims,
                       synthetic_samples: int = 0, observation_keys: Collection[str] | None = None,
                       cache_train_images: bool = False) -> TrainingData:
    """Both splits of the windows `view` names (agent `agent`'s own, the joint ones, or every agent's
    view with agent `agent`'s action), holding the geometry keys among `observation_keys`, the
    training split's images in RAM with `cache_train_images`; no val split when the dataset has no
    validation episodes (`path=None`, synthetic, has none)."""
    source = window_source(path, dims, synthetic_samples, observation_keys, cache_train_images)
    train, normalizer = view.open(source, agent, "train")
    val = view.open(source, agent, "val")[0] if "val" in source.splits() else None
    store = None if path is None else train.store
    provenance = {} if store is None else {CAMERA_HW: list(store.meta.source_image_hw),
                                           DATASET_FINGERPRINT: store.fingerprint, TRAINED_TASK: store.meta.env_id}
    return TrainingData(train, val, normalizer, provenance)


def dataset_num_agents(dataset: Dataset) -> int:
    """N read off the first sample's privileged futures (N, H, d_s)."""
    return int(dataset[0][PRIV_FUTURE_STATES].shape[0])


def dataset_object_pose_dim(dataset: Dataset) -> int:
    """K * 7 read off the first sample's privileged object poses (L, K * 7); 0 when not recorded."""
    sample = dataset[0]
    return int(sample[PRIV_OBJECT_POSE].shape[-1]) if PRIV_OBJECT_POSE in sample else 0


class EpochBatchSampler(Sampler[list[int]]):
    """Batches of `batch_size` indices for process `rank` of `world` in epoch `epoch`, from `start_batch` on.

    The permutation depends only on (seed, epoch); the tail that does not fill a global batch is
    dropped so every process runs the same number of steps.
    """

    def __init__(self, n: int, batch_size: int, rank: int, world: int, seed: int, epoch: int, start_batch: int = 0):
        self.n, self.batch_size, self.rank, self.world = n, batch_size, rank, world
        self.seed, self.epoch, self.start_batch = seed, epoch, start_batch

    @staticmethod
    def batches_per_epoch(n: int, batch_size: int, world: int) -> int:
        return n // (batch_size * world)

    def __len__(self) -> int:
        return self.batches_per_epoch(self.n, self.batch_size, self.world) - self.start_batch

    def __iter__(self) -> Iterator[list[int]]:
        g = torch.Generator().manual_seed(self.seed * 1_000_003 + self.epoch)
        perm = torch.randperm(self.n, generator=g)
        per_step = self.batch_size * self.world
        for b in range(self.start_batch, self.batches_per_epoch(self.n, self.batch_size, self.world)):
            chunk = perm[b * per_step : (b + 1) * per_step]
            yield chunk[self.rank * self.batch_size : (self.rank + 1) * self.batch_size].tolist()
