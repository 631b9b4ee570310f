"""Layout of the training dataset: one zarr (v2) directory store written by `clsdp data build`.

    <store>/                               attrs["clsdp_dataset"] = DatasetMeta as JSON
      data/rgb/panda-<i>   (ΣT, 3, h, w) uint8  agent i's head camera, resized, chunked by frames
      data/qpos            (ΣT, N, 9) float32   every agent's measured qpos s_t (proprio + privileged)
      data/action          (ΣT, N, 8) float32   every agent's commanded action a_t
      data/object_pose     (ΣT, K * 7) float32  every task object's pose (privileged; when recorded)
    with `--geometry` (DatasetMeta.geometry not None; s = image size, P = points):
      data/depth/panda-<i>        (ΣT, 1, s, s) float16  agent i's head-camera depth, metres (0 = no return)
      data/camera_intrinsic       (ΣT, N, 3, 3) float32  OpenCV K of each agent camera for the s x s image
      data/camera_pose            (ΣT, N, 4, 4) float32  OpenCV camera-to-world of each agent camera
      data/point_cloud/panda-<i>  (ΣT, P, 6) float32     agent i's own cloud: world xyz + rgb in [0, 1]
      data/point_cloud/global     (ΣT, P, 6) float32     union of the agents' clouds, re-sampled to P
      meta/episode_ends    (E,) int64           cumulative step counts (diffusion_policy convention)
      meta/instruction_id  (E,) int64           per episode; text in DatasetMeta.instructions
      meta/is_val          (E,) bool            the fixed validation split, by episode
      normalizer/panda-<i>.safetensors          fitted on the training episodes (see build.py)
      normalizer/joint.safetensors              the same for the centralized (joint-action) policy

Step t of the store pairs s_t with a_t (the final observation s_T of each demo is dropped).
`DatasetStore` opens a store for reading; images, depth and clouds stay on disk and are read per slice.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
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
DEPTH_GROUP = "data/depth"
CAMERA_INTRINSIC_KEY = "data/camera_intrinsic"
CAMERA_POSE_KEY = "data/camera_pose"
POINT_CLOUD_GROUP = "data/point_cloud"
GLOBAL_POINT_CLOUD_KEY = f"{POINT_CLOUD_GROUP}/global"
EPISODE_ENDS_KEY = "meta/episode_ends"
INSTRUCTION_ID_KEY = "meta/instruction_id"
IS_VAL_KEY = "meta/is_val"
NORMALIZER_DIR = "normalizer"
JOINT_NORMALIZER = "joint"


def rgb_key(agent_index: int) -> str:
    """Array path of agent `agent_index`'s images, e.g. ``data/rgb/panda-0``."""
    return f"{RGB_GROUP}/{agent_uid(agent_index)}"


def depth_key(agent_index: int) -> str:
    """Array path of agent `agent_index`'s depth, e.g. ``data/depth/panda-0``."""
    return f"{DEPTH_GROUP}/{agent_uid(agent_index)}"


def point_cloud_key(agent_index: int) -> str:
    """Array path of agent `agent_index`'s point clouds, e.g. ``data/point_cloud/panda-0``."""
    return f"{POINT_CLOUD_GROUP}/{agent_uid(agent_index)}"


def geometry_keys(num_agents: int) -> tuple[str, ...]:
    """Every array a `--geometry` store holds beyond a plain one."""
    return (CAMERA_INTRINSIC_KEY, CAMERA_POSE_KEY, GLOBAL_POINT_CLOUD_KEY,
            *(k for i in range(num_agents) for k in (depth_key(i), point_cloud_key(i))))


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
    geometry: dict | None = None
    """{"points": P, "workspace": [[x0, y0, z0], [x1, y1, z1]]} for a store built with `--geometry`
    (the clouds keep the workspace box's points only), else None."""

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d["instructions"] = {str(k): v for k, v in self.instructions.items()}  # JSON keys are strings
        if self.geometry is None:
            del d["geometry"]  # a plain store's metadata stays as it was before geometry existed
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
                    *(rgb_key(i) for i in range(meta.num_agents)),
                    *(geometry_keys(meta.num_agents) if meta.geometry is not None else ()))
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

    @property
    def fingerprint(self) -> str:
        """A digest of which demos the store holds: its episodes' sources, split, states and actions.

        Two stores built from the same demos share it (whatever their folder, image size or geometry);
        demos recorded again give another. Training records it, so a run can be matched to its data.
        """
        digest = hashlib.sha256()
        episodes = [(Path(e.file).name, e.seed, e.num_steps, e.success) for e in self.meta.episodes]
        digest.update(json.dumps(episodes).encode())
        for array in (self.episode_ends, self.is_val, self.instruction_id, self.qpos, self.action):
            digest.update(np.ascontiguousarray(array).tobytes())
        return digest.hexdigest()[:16]

    def rgb(self, agent_index: int) -> zarr.Array:
        """Agent `agent_index`'s images, (ΣT, 3, h, w) uint8, read lazily by slice."""
        return self._root[rgb_key(agent_index)]

    @property
    def has_geometry(self) -> bool:
        """Whether the store was built with `--geometry` (depth, cameras and point clouds)."""
        return self.meta.geometry is not None

    def _geometry(self, key: str) -> zarr.Array:
        if not self.has_geometry:
            raise ValueError(f"{self.path}: built without --geometry; rebuild it with `clsdp data build --geometry` "
                             "from demos with depth (`clsdp demos depth`)")
        return self._root[key]

    def depth(self, agent_index: int) -> zarr.Array:
        """Agent `agent_index`'s depth, (ΣT, 1, s, s) float16 metres, read lazily by slice."""
        return self._geometry(depth_key(agent_index))

    def camera_intrinsic(self) -> zarr.Array:
        """Every agent camera's OpenCV K for the s x s image, (ΣT, N, 3, 3) float32."""
        return self._geometry(CAMERA_INTRINSIC_KEY)

    def camera_pose(self) -> zarr.Array:
        """Every agent camera's OpenCV camera-to-world, (ΣT, N, 4, 4) float32."""
        return self._geometry(CAMERA_POSE_KEY)

    def point_cloud(self, agent_index: int) -> zarr.Array:
        """Agent `agent_index`'s own cloud, (ΣT, P, 6) float32 world xyz + rgb in [0, 1]."""
        return self._geometry(point_cloud_key(agent_index))

    def global_point_cloud(self) -> zarr.Array:
        """The union of the agents' clouds re-sampled to P, (ΣT, P, 6) float32."""
        return self._geometry(GLOBAL_POINT_CLOUD_KEY)
