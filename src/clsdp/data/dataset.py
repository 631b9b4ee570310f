"""Windowed torch datasets over a store built by `clsdp data build` (see `clsdp.data.store`).

`WindowedAgentDataset` gives one agent's view (its own camera and joints, its own action chunk)
plus the privileged future joints of all agents, for the decentralized CLS-DP stages.
`JointWindowedDataset` gives every agent's observations and the concatenated joint action, for
the centralized DP baseline, or one agent's own action, for a per-agent policy that reads every
agent's view. Both follow the timeline of `clsdp.data.sampler` (one sample per episode step),
read images lazily from the zarr store (or from an optional in-memory copy of the split's own
frames), and batch with torch's default collate (INSTRUCTION becomes a list[str]). Nothing is
written.

A sample holds the keys listed in each class's docstring; the geometry keys (`GEOMETRY_OBS_KEYS`:
depth, camera matrices, point clouds) are added only when named in `observation_keys`, and only
a store built with `clsdp data build --geometry` has them. Depth and K follow the image resize.
"""

from __future__ import annotations

import hashlib
from collections.abc import Collection
from pathlib import Path
from typing import Literal

import numpy as np
import torch
import zarr
from torch.utils.data import Dataset

from clsdp.constants import (
    ACTION,
    ACTION_IS_PAD,
    AGENT_ID,
    GEOMETRY_OBS_KEYS,
    INSTRUCTION,
    INSTRUCTION_ID,
    OBS_CAMERA_INTRINSIC,
    OBS_CAMERA_POSE,
    OBS_DEPTH,
    OBS_GLOBAL_POINT_CLOUD,
    OBS_IMAGE,
    OBS_POINT_CLOUD,
    OBS_STATE,
    PRIV_FUTURE_IS_PAD,
    PRIV_FUTURE_STATES,
    PRIV_OBJECT_POSE,
)
from clsdp.data.images import resize_frames
from clsdp.data.sampler import SampleWindows, WindowSpec, episode_starts, sample_steps, sample_windows
from clsdp.data.store import DatasetStore
from clsdp.geometry import resize_depth, scale_intrinsic

Split = Literal["train", "val"]


class _WindowedStoreDataset(Dataset):
    """The store, the split's sample index and the shared per-sample reads."""

    def __init__(
        self,
        path: Path | str,
        agents: list[int] | None,
        history: int,
        horizon: int,
        image_size: int | None,
        split: Split,
        cache_images: bool,
        observation_keys: Collection[str] | None,
    ) -> None:
        self.store = DatasetStore.open(path)
        meta = self.store.meta
        self.spec = WindowSpec(history=history, horizon=horizon)
        self.agents = list(range(meta.num_agents)) if agents is None else agents
        if not all(0 <= i < meta.num_agents for i in self.agents):
            raise ValueError(f"agents {self.agents} are not all in 0..{meta.num_agents - 1}")
        if image_size is not None and image_size > meta.image_size:
            raise ValueError(f"image_size {image_size} exceeds the stored {meta.image_size}; rebuild with --image-size")
        self.image_size = meta.image_size if image_size is None else image_size
        if split not in ("train", "val"):
            raise ValueError(f"split must be 'train' or 'val', got {split!r}")
        mask = self.store.is_val if split == "val" else ~self.store.is_val
        if not mask.any():
            raise ValueError(f"{self.store.path} has no {split} episodes (val_ratio={meta.val_ratio})")
        self.steps, self.step_episode = sample_steps(self.store.episode_ends, mask)  # (S,), (S,)
        self._starts = episode_starts(self.store.episode_ends)
        self._rgb = {i: self.store.rgb(i) for i in self.agents}
        if cache_images:
            self._rgb = {i: _SplitCopy(arr, self.steps) for i, arr in self._rgb.items()}
        self.geometry_keys = tuple(k for k in GEOMETRY_OBS_KEYS if k in (observation_keys or ()))
        self._open_geometry(cache_images)

    def _open_geometry(self, cache: bool) -> None:
        """The geometry arrays the asked keys read: per-frame ones lazily (or the split's frames cached),
        cameras in memory."""
        keys = self.geometry_keys
        if keys and self.store.meta.geometry is None:
            raise ValueError(f"{self.store.path} was built without --geometry, so it has no {', '.join(keys)}; "
                             "rebuild it with `clsdp data build --geometry`")
        stored = self.store.meta.image_size
        load = (lambda arr: _SplitCopy(arr, self.steps)) if cache else (lambda arr: arr)
        self._depth = {i: load(self.store.depth(i)) for i in self.agents} if OBS_DEPTH in keys else {}
        self._clouds = {i: load(self.store.point_cloud(i)) for i in self.agents} if OBS_POINT_CLOUD in keys else {}
        self._global = load(self.store.global_point_cloud()) if OBS_GLOBAL_POINT_CLOUD in keys else None
        intrinsic = self.store.camera_intrinsic()[:] if OBS_CAMERA_INTRINSIC in keys else None  # (ΣT, N, 3, 3)
        self._intrinsic = None if intrinsic is None else scale_intrinsic(intrinsic, (stored, stored), self.image_size)
        self._pose = self.store.camera_pose()[:] if OBS_CAMERA_POSE in keys else None  # (ΣT, N, 4, 4) float32

    @property
    def cached_image_bytes(self) -> int:
        """Bytes of the images held in RAM (`cache_images`: the split's frames only); 0 when they are
        read from the store."""
        return sum(arr.nbytes for arr in self._rgb.values() if isinstance(arr, _SplitCopy))

    def __len__(self) -> int:
        return len(self.steps)

    @property
    def episodes(self) -> list[int]:
        """Store indices of this split's episodes, ascending."""
        return np.unique(self.step_episode).tolist()

    @property
    def sample_episode_starts(self) -> np.ndarray:
        """(S,) store step at which each sample's episode starts (t - start = step within the episode)."""
        return self._starts[self.step_episode]

    def _windows(self, index: int) -> tuple[int, SampleWindows]:
        t, episode = int(self.steps[index]), int(self.step_episode[index])
        start, end = int(self._starts[episode]), int(self.store.episode_ends[episode])
        return episode, sample_windows(t, start, end, self.spec)

    def _images(self, agent_index: int, indices: np.ndarray) -> torch.Tensor:
        """Frames at `indices` (L,) -> (L, 3, h, w) float32 in [0, 1]; one contiguous read."""
        frames = _read(self._rgb[agent_index], indices)  # (L, 3, h, w) uint8
        if frames.shape[-1] != self.image_size:
            frames = resize_frames(frames.transpose(0, 2, 3, 1), self.image_size).transpose(0, 3, 1, 2)
        return torch.from_numpy(np.ascontiguousarray(frames)).float().div_(255.0)

    def _own_geometry(self, agent_index: int, w: SampleWindows) -> dict:
        """Agent `agent_index`'s own-camera geometry keys asked for: OBS_DEPTH (L, 1, h, w) metres,
        OBS_POINT_CLOUD (L, P, 6), and the current step's OBS_CAMERA_INTRINSIC (3, 3), OBS_CAMERA_POSE (4, 4)."""
        i, t = agent_index, int(w.obs[-1])
        out = {}
        if self._depth:
            depth = _read(self._depth[i], w.obs).astype(np.float32)  # (L, 1, s, s), stored float16
            out[OBS_DEPTH] = torch.from_numpy(np.ascontiguousarray(resize_depth(depth, self.image_size)))
        if self._clouds:
            out[OBS_POINT_CLOUD] = torch.from_numpy(_read(self._clouds[i], w.obs))
        if self._intrinsic is not None:
            out[OBS_CAMERA_INTRINSIC] = torch.from_numpy(self._intrinsic[t, i].copy())
        if self._pose is not None:
            out[OBS_CAMERA_POSE] = torch.from_numpy(self._pose[t, i].copy())
        return out

    def _global_geometry(self, w: SampleWindows) -> dict:
        """OBS_GLOBAL_POINT_CLOUD (L, P, 6) when asked for (every agent camera's cloud, merged)."""
        return {} if self._global is None else {OBS_GLOBAL_POINT_CLOUD: torch.from_numpy(_read(self._global, w.obs))}

    def _instruction(self, episode: int) -> dict:
        instruction_id = int(self.store.instruction_id[episode])
        return {
            INSTRUCTION: self.store.meta.instructions[instruction_id],
            INSTRUCTION_ID: torch.tensor(instruction_id, dtype=torch.int64),
        }


class _SplitCopy:
    """The rows `rows` (ascending store steps, one split's frames) of a per-frame array, held in RAM
    and read by store step."""

    def __init__(self, array: zarr.Array, rows: np.ndarray) -> None:
        runs = np.split(rows, np.flatnonzero(np.diff(rows) != 1) + 1)  # contiguous runs: one read each
        self.data = np.concatenate([np.asarray(array[int(run[0]) : int(run[-1]) + 1]) for run in runs])
        self._position = np.full(array.shape[0], -1, dtype=np.int64)
        self._position[rows] = np.arange(len(rows))

    @property
    def nbytes(self) -> int:
        return int(self.data.nbytes)

    def rows(self, indices: np.ndarray) -> np.ndarray:
        """Rows at store steps `indices`, which must be the split's."""
        position = self._position[indices]
        if (position < 0).any():
            raise IndexError(f"store steps {indices[position < 0].tolist()} are not in this split's copy")
        return self.data[position]


def _read(array: zarr.Array | _SplitCopy, indices: np.ndarray) -> np.ndarray:
    """Rows `indices` (L,) of a lazy zarr array (one contiguous read) or of the split's in-RAM copy."""
    if isinstance(array, _SplitCopy):
        return array.rows(indices)
    lo, hi = int(indices.min()), int(indices.max())
    return np.asarray(array[lo : hi + 1])[indices - lo]


class WindowedAgentDataset(_WindowedStoreDataset):
    """Samples of agent `agent_index`; keys from `clsdp.constants` (L = history, H = horizon):

    OBS_IMAGE           (L, 3, h, w) float32 in [0, 1]  own head camera, t-L+1 .. t
    OBS_STATE           (L, 9) float32                  own measured qpos, t-L+1 .. t
    INSTRUCTION         str
    INSTRUCTION_ID      () int64
    ACTION              (H, 8) float32                  own actions, t-L+1 .. t-L+H
    ACTION_IS_PAD       (H,) bool
    PRIV_FUTURE_STATES  (N_agents, H, 9) float32        all agents' qpos, t+1 .. t+H
    PRIV_FUTURE_IS_PAD  (H,) bool
    AGENT_ID            () int64
    PRIV_OBJECT_POSE    (L, K * 7) float32              every object's pose, t-L+1 .. t (if recorded)

    and, when named in `observation_keys` (a store built with `--geometry`):

    OBS_DEPTH               (L, 1, h, w) float32   own head-camera depth, metres (0 = no return)
    OBS_CAMERA_INTRINSIC    (3, 3) float32         its K for the h x w image, at step t
    OBS_CAMERA_POSE         (4, 4) float32         its OpenCV camera-to-world pose, at step t
    OBS_POINT_CLOUD         (L, P, 6) float32      own camera's cloud, world xyz + rgb in [0, 1]
    OBS_GLOBAL_POINT_CLOUD  (L, P, 6) float32      every agent camera's cloud, merged
    """

    def __init__(
        self,
        path: Path | str,
        agent_index: int,
        history: int = 3,
        horizon: int = 8,
        image_size: int | None = None,
        split: Split = "train",
        cache_images: bool = False,
        observation_keys: Collection[str] | None = None,
    ) -> None:
        """`image_size` None keeps the stored size (a smaller one resizes on the fly);
        `cache_images` copies this agent's images (and asked depth or clouds) into RAM (for small
        datasets); `observation_keys` names the geometry keys to add (None: none)."""
        super().__init__(path, [agent_index], history, horizon, image_size, split, cache_images, observation_keys)
        self.agent_index = agent_index

    def frames_fingerprint(self) -> str:
        """Names the frames `current_frame` reads: the store's fingerprint (its demos), the camera and
        stored image sizes, the agent, the image size read and a hash of this split's sample steps."""
        steps = hashlib.sha256(np.ascontiguousarray(self.steps, dtype=np.int64).tobytes()).hexdigest()[:16]
        camera = "x".join(map(str, self.store.meta.source_image_hw))
        return (f"{self.store.fingerprint}/camera{camera}/stored{self.store.meta.image_size}px/"
                f"agent{self.agent_index}/{self.image_size}px/steps-{steps}")

    def current_frame(self, index: int) -> tuple[torch.Tensor, str]:
        """Sample `index`'s current image (3, h, w) in [0, 1] and its instruction (no other reads)."""
        episode = int(self.step_episode[index])
        image = self._images(self.agent_index, np.array([int(self.steps[index])]))[0]
        return image, self.store.meta.instructions[int(self.store.instruction_id[episode])]

    def __getitem__(self, index: int) -> dict:
        episode, w = self._windows(index)
        i = self.agent_index
        return {
            OBS_IMAGE: self._images(i, w.obs),
            OBS_STATE: torch.from_numpy(self.store.qpos[w.obs, i]),
            **self._instruction(episode),
            ACTION: torch.from_numpy(self.store.action[w.action, i]),
            ACTION_IS_PAD: torch.from_numpy(w.action_is_pad),
            PRIV_FUTURE_STATES: torch.from_numpy(self.store.qpos[w.future].transpose(1, 0, 2).copy()),  # (N, H, 9)
            PRIV_FUTURE_IS_PAD: torch.from_numpy(w.future_is_pad),
            AGENT_ID: torch.tensor(i, dtype=torch.int64),
            **({} if self.store.object_pose is None else {PRIV_OBJECT_POSE: torch.from_numpy(self.store.object_pose[w.obs])}),
            **self._own_geometry(i, w),
            **self._global_geometry(w),
        }


class JointWindowedDataset(_WindowedStoreDataset):
    """Samples of all N agents together, for a centralized policy (same timeline):

    OBS_IMAGE       (N, L, 3, h, w) float32 in [0, 1]
    OBS_STATE       (N, L, 9) float32
    INSTRUCTION     str
    INSTRUCTION_ID  () int64
    ACTION          (H, N * 8) float32   agent-major: [a^0_k, a^1_k, ...] at chunk step k
    ACTION_IS_PAD   (H,) bool

    With `agent_index` i (a per-agent policy that reads every agent's view): ACTION (H, 8) is
    agent i's own, and AGENT_ID () int64 is i. When named in `observation_keys` (agent axis first):
    OBS_DEPTH (N, L, 1, h, w), OBS_CAMERA_INTRINSIC (N, 3, 3), OBS_CAMERA_POSE (N, 4, 4),
    OBS_POINT_CLOUD (N, L, P, 6), and OBS_GLOBAL_POINT_CLOUD (L, P, 6) (no agent axis).
    """

    def __init__(
        self,
        path: Path | str,
        history: int = 3,
        horizon: int = 8,
        image_size: int | None = None,
        split: Split = "train",
        cache_images: bool = False,
        observation_keys: Collection[str] | None = None,
        agent_index: int | None = None,
    ) -> None:
        super().__init__(path, None, history, horizon, image_size, split, cache_images, observation_keys)
        if agent_index is not None and agent_index not in self.agents:
            raise ValueError(f"agent_index {agent_index} is not in 0..{len(self.agents) - 1}")
        self.agent_index = agent_index

    def _action(self, w: SampleWindows) -> dict:
        """The joint action (H, N * 8), or agent `agent_index`'s own (H, 8) and its AGENT_ID."""
        if self.agent_index is not None:
            i = self.agent_index
            return {ACTION: torch.from_numpy(self.store.action[w.action, i]), AGENT_ID: torch.tensor(i, dtype=torch.int64)}
        action = self.store.action[w.action]  # (H, N, 8)
        return {ACTION: torch.from_numpy(action.reshape(len(action), -1))}  # (H, N * 8)

    def __getitem__(self, index: int) -> dict:
        episode, w = self._windows(index)
        own = [self._own_geometry(i, w) for i in self.agents]
        return {
            OBS_IMAGE: torch.stack([self._images(i, w.obs) for i in self.agents]),  # (N, L, 3, h, w)
            OBS_STATE: torch.from_numpy(self.store.qpos[w.obs].transpose(1, 0, 2).copy()),  # (N, L, 9)
            **self._instruction(episode),
            **self._action(w),
            ACTION_IS_PAD: torch.from_numpy(w.action_is_pad),
            **{k: torch.stack([g[k] for g in own]) for k in own[0]},  # (N, ...)
            **self._global_geometry(w),
        }
