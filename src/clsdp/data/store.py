"""Layout of the training dataset: one zarr (v2) directory store written by `clsdp data build`.

    <store>/                               attrs["clsdp_dataset"] = DatasetMeta as JSON
      data/rgb/panda-<i>   (ΣT, 3, h, w) uint8  agent i's head camera, resized, chunked by frames
      data/qpos            (ΣT, N, 9) float32   every agent's measured qpos s_t (proprio + privileged)
      data/action          (ΣT, N, 8) float32   every agent's commanded action a_t
      data/object_pose     (ΣT, K * 7) float32  every task object's pose (privileged; when recorded)
      meta/episode_ends    (E,) int64           cumulative step counts (diffusion_policy convention)
      meta/instruction_id  (E,) int64           per episode; text in DatasetMeta.instructions
      meta/is_val          (E,) bool            the fixed validation split, by episode
      normalizer/panda-<i>.safetensors          fitted on the training episodes (see build.py)
      normalizer/joint.safetensors              the same for the centralized (joint-action) policy

Step t of the store pairs s_t with a_t (the final observation s_T of each demo is dropped).
`DatasetStore` opens a store for reading; images stay on disk and are read per slice.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zarr

from clsdp.constants import agent_uid

FORMAT_VERSION = 1
META_ATTR = "clsdp_dataset"
RGB_GROUP = "data/rgb"
QPOS_KEY = "data/qpos"
ACTION_KEY = "data/action"
OBJECT_POSE_KEY = "data/object_pose"
EPISODE_ENDS_KEY = "meta/episode_ends"
INSTRUCTION_ID_KEY = "meta/instruction_id"
IS_VAL_KEY = "meta/is_val"
NORMALIZER_DIR = "normalizer"
JOINT_NORMALIZER = "joint"


def rgb_key(agent_index: int) -> str:
    """Array path of agent `agent_index`'s images, e.g. ``data/rgb/panda-0``."""
    return f"{RGB_GROUP}/{agent_uid(agent_index)}"


def normalizer_path(store: Path, name: str) -> Path:
    """`<store>/normalizer/<name>.safetensors`; name is an agent uid or `JOINT_NORMALIZER`."""
    return Path(store) / NORMALIZER_DIR / f"{name}.safetensors"


@dataclass(frozen=True)
class EpisodeSource:
    """Where dataset episode e came from."""

    file: str
    episode_id: int
    seed: int
    num_steps: int
    instruction_id: int
    success: bool | None
    """The recorder's success flag at the last step (None if the env reports none)."""
    is_val: bool


@dataclass(frozen=True)
class DatasetMeta:
    """Everything about a store that is not an array; saved as the root group's attrs."""

    env_id: str
    num_agents: int
    control_mode: str
    image_size: int
    source_image_hw: tuple[int, int]
    instructions: dict[int, str]
    """instruction_id -> text, for the ids that occur."""
    val_ratio: float
    split_seed: int
    max_episodes: int | None
    source_files: tuple[str, ...]
    episodes: tuple[EpisodeSource, ...]
    format_version: int = FORMAT_VERSION
    object_names: tuple[str, ...] = ()
    """Objects whose poses `data/object_pose` holds, in its column order (7 columns each)."""

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d["instructions"] = {str(k): v for k, v in self.instructions.items()}  # JSON keys are strings
        return d

    @classmethod
    def from_json(cls, d: dict) -> DatasetMeta:
        if d.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"dataset format {d.get('format_version')} is not {FORMAT_VERSION}; rebuild it")
        return cls(
            **{
                **d,
                "source_image_hw": tuple(d["source_image_hw"]),
                "instructions": {int(k): v for k, v in d["instructions"].items()},
                "source_files": tuple(d["source_files"]),
                "episodes": tuple(EpisodeSource(**e) for e in d["episodes"]),
                "object_names": tuple(d.get("object_names", ())),
            }
        )


@dataclass
class DatasetStore:
    """A built dataset opened for reading. Small arrays are in memory; images stay lazy zarr arrays."""

    path: Path
    meta: DatasetMeta
    episode_ends: np.ndarray
    """(E,) int64."""
    instruction_id: np.ndarray
    """(E,) int64."""
    is_val: np.ndarray
    """(E,) bool."""
    qpos: np.ndarray
    """(ΣT, N, QPOS_DIM) float32."""
    action: np.ndarray
    """(ΣT, N, ACTION_DIM) float32."""
    _root: zarr.Group = field(repr=False)
    object_pose: np.ndarray | None = None
    """(ΣT, K * 7) float32, or None for a store built from demos without env states."""

    @classmethod
    def open(cls, path: Path | str) -> DatasetStore:
        path = Path(path)
        if not (path / ".zgroup").is_file():
            raise FileNotFoundError(f"{path}: not a dataset built by `clsdp data build`")
        root = zarr.open_group(str(path), mode="r")
        if META_ATTR not in root.attrs:
            raise ValueError(f"{path}: no {META_ATTR!r} attribute; rebuild it with `clsdp data build`")
        meta = DatasetMeta.from_json(root.attrs[META_ATTR])
        required = (EPISODE_ENDS_KEY, INSTRUCTION_ID_KEY, IS_VAL_KEY, QPOS_KEY, ACTION_KEY,
                    *(rgb_key(i) for i in range(meta.num_agents)))
        missing = [key for key in required if key not in root]
        if missing:
            raise ValueError(f"{path}: array {missing[0]} is missing; rebuild it with `clsdp data build`")
        return cls(
            path=path,
            meta=meta,
            episode_ends=root[EPISODE_ENDS_KEY][:],
            instruction_id=root[INSTRUCTION_ID_KEY][:],
            is_val=root[IS_VAL_KEY][:],
            qpos=root[QPOS_KEY][:],
            action=root[ACTION_KEY][:],
            _root=root,
            object_pose=root[OBJECT_POSE_KEY][:] if OBJECT_POSE_KEY in root else None,
        )

    def rgb(self, agent_index: int) -> zarr.Array:
        """Agent `agent_index`'s images, (ΣT, 3, h, w) uint8, read lazily by slice."""
        return self._root[rgb_key(agent_index)]
