"""Where training gets its data: dataset construction and a deterministic, resumable batch order.

`make_dataset` is the one place that knows how a dataset on disk is opened (the `clsdp data
build` output) or that synthetic data was asked for. `EpochBatchSampler` shards a seeded
per-epoch permutation over the processes and can start mid-epoch, so `--resume` reproduces the
exact batch sequence of an uninterrupted run without loading the skipped samples.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch.utils.data import Dataset, Sampler

from clsdp.config.dims import TaskDims
from clsdp.constants import PRIV_FUTURE_STATES, PRIV_OBJECT_POSE, agent_uid
from clsdp.normalizer import Normalizer
from clsdp.runs.layout import CAMERA_HW
from clsdp.training.synthetic import SyntheticAgentDataset, SyntheticJointDataset


def make_dataset(
    path: Path | None, agent_index: int, dims: TaskDims, synthetic_samples: int = 0, split: str = "train"
) -> tuple[Dataset, Normalizer]:
    """Agent `agent_index`'s windows of `split` and the normalizer `clsdp data build` fitted for it.

    `path=None` builds `SyntheticAgentDataset(synthetic_samples)` with `dims` instead.
    """
    if path is None:
        ds = SyntheticAgentDataset(synthetic_samples, dims, agent_index)
        return ds, ds.fit_normalizer()
    from clsdp.data.dataset import WindowedAgentDataset
    from clsdp.data.store import normalizer_path

    ds = WindowedAgentDataset(path, agent_index, dims.history, dims.horizon, dims.image_size, split=split)
    return ds, _load_normalizer(normalizer_path(Path(path), agent_uid(agent_index)))


def _load_normalizer(path: Path) -> Normalizer:
    if not path.is_file():
        raise FileNotFoundError(f"{path}: normalizer missing; rebuild the dataset with `clsdp data build`")
    return Normalizer.load(path)


def make_joint_dataset(
    path: Path | None, dims: TaskDims, synthetic_samples: int = 0, split: str = "train"
) -> tuple[Dataset, Normalizer]:
    """All agents' windows with the joint action, for the centralized DP baselines, and the joint
    normalizer `clsdp data build` wrote (`normalizer/joint.safetensors`); `path=None` is synthetic."""
    if path is None:
        ds = SyntheticJointDataset(synthetic_samples, dims)
        return ds, ds.fit_normalizer()
    from clsdp.data.dataset import JointWindowedDataset
    from clsdp.data.store import JOINT_NORMALIZER, normalizer_path

    ds = JointWindowedDataset(path, dims.history, dims.horizon, dims.image_size, split=split)
    return ds, _load_normalizer(normalizer_path(Path(path), JOINT_NORMALIZER))


@dataclass(frozen=True)
class TrainingData:
    """A stage's training and validation windows, their normalizer, and where they came from."""

    train: Dataset
    val: Dataset | None
    normalizer: Normalizer
    provenance: dict[str, Any]
    """Checkpoint config entries about the data: the demos' camera size (empty for synthetic data)."""

    def map(self, fn: Callable[[Dataset], Dataset]) -> TrainingData:
        """Both splits passed through `fn` (e.g. a method's `prepare_data`)."""
        return dataclasses.replace(self, train=fn(self.train), val=None if self.val is None else fn(self.val))


def open_training_data(path: Path | None, joint: bool, agent: int | None, dims: TaskDims,
                       synthetic_samples: int = 0) -> TrainingData:
    """Agent `agent`'s windows (or the joint ones) of both splits; `path=None` is synthetic (no val split)."""
    make = (lambda split: make_joint_dataset(path, dims, synthetic_samples, split)) if joint else \
        (lambda split: make_dataset(path, agent, dims, synthetic_samples, split))
    train, normalizer = make("train")
    if path is None:
        return TrainingData(train, None, normalizer, {})
    try:
        val = make("val")[0]
    except ValueError:  # the dataset has no validation episodes
        val = None
    return TrainingData(train, val, normalizer, {CAMERA_HW: list(train.store.meta.source_image_hw)})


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
