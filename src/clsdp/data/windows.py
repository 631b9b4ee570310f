"""Where windows come from: a source opens one agent's own windows or every agent's joint windows.

`WindowSource` is what `clsdp.methods.spec.DataView.open` asks for a method's training windows;
`RecordedWindows` opens them from a store written by `clsdp data build`, with the normalizer the
build fitted for them (the synthetic source of the tests and benchmarks is
`clsdp.training.synthetic.SyntheticWindows`). Training and the open-loop diagnostic both open a
method's windows this way, so they read the same samples with the same keys. Nothing is written.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from torch.utils.data import Dataset

from clsdp.config.dims import TaskDims
from clsdp.constants import ACTION, OBS_STATE, agent_uid
from clsdp.data.dataset import JointWindowedDataset, Split, WindowedAgentDataset
from clsdp.data.store import JOINT_NORMALIZER, DatasetStore, normalizer_path
from clsdp.normalizer import Normalizer


class WindowSource(Protocol):
    """Opens one split of windows (holding the source's observation keys) and their normalizer."""

    def splits(self) -> tuple[Split, ...]:
        """The splits it has windows of ("train", and "val" when it holds validation episodes)."""
        ...

    def own(self, agent: int, split: Split) -> tuple[Dataset, Normalizer]:
        """Agent `agent`'s own camera, joints and action chunk (`WindowedAgentDataset`'s layout)."""
        ...

    def joint(self, agent: int | None, split: Split) -> tuple[Dataset, Normalizer]:
        """Every agent's cameras and joints (`JointWindowedDataset`'s layout) with the joint action
        (`agent` None) or agent `agent`'s own action."""
        ...


def select_stats(sources: dict[str, Normalizer]) -> Normalizer:
    """One normalizer holding key k's statistics from `sources[k]` (e.g. one agent's actions and
    every agent's pooled qpos)."""
    dims = {key: source.dims()[key] for key, source in sources.items()}
    state = {}
    for key, source in sources.items():
        names = Normalizer.identity({key: dims[key]}).state_dict()  # the buffers that hold key's statistics
        state.update({name: source.state_dict()[name] for name in names})
    merged = Normalizer.identity(dims)
    merged.load_state_dict(state)
    return merged


def _load_normalizer(path: Path) -> Normalizer:
    if not path.is_file():
        raise FileNotFoundError(f"{path}: normalizer missing; rebuild the dataset with `clsdp data build`")
    return Normalizer.load(path)


@dataclass(frozen=True)
class RecordedWindows:
    """The windows of a `clsdp data build` store, shaped by `dims`, holding the geometry keys among
    `observation_keys` (None: none; they need a store built with `--geometry`)."""

    path: Path
    dims: TaskDims
    observation_keys: Collection[str] | None = None
    cache_train_images: bool = False
    """Copy the training split's frames into RAM for its windows (`TrainConfig.cache_images`); the
    validation split, read only at validation, stays lazy."""

    def splits(self) -> tuple[Split, ...]:
        is_val = DatasetStore.open(self.path).is_val  # (E,) bool
        return tuple(split for split, held in (("train", ~is_val), ("val", is_val)) if held.any())

    def _cache(self, split: Split) -> bool:
        return self.cache_train_images and split == "train"

    def own(self, agent: int, split: Split) -> tuple[Dataset, Normalizer]:
        """Agent `agent`'s windows and `normalizer/panda-<agent>`."""
        d = self.dims
        ds = WindowedAgentDataset(self.path, agent, d.history, d.horizon, d.image_size, split=split,
                                  cache_images=self._cache(split), observation_keys=self.observation_keys)
        return ds, _load_normalizer(normalizer_path(Path(self.path), agent_uid(agent)))

    def joint(self, agent: int | None, split: Split) -> tuple[Dataset, Normalizer]:
        """Joint windows and `normalizer/joint`; with `agent` i, agent i's own action and a normalizer
        of its actions' statistics (`normalizer/panda-<i>`) with every agent's pooled qpos."""
        d = self.dims
        ds = JointWindowedDataset(self.path, d.history, d.horizon, d.image_size, split=split,
                                  cache_images=self._cache(split), observation_keys=self.observation_keys,
                                  agent_index=agent)
        joint = _load_normalizer(normalizer_path(Path(self.path), JOINT_NORMALIZER))
        if agent is None:
            return ds, joint
        own = _load_normalizer(normalizer_path(Path(self.path), agent_uid(agent)))
        return ds, select_stats({ACTION: own, OBS_STATE: joint})
