"""The `--geometry` part of the dataset build: depth, camera parameters and point clouds.

Reads demo files with depth (`clsdp demos depth` adds it) through `clsdp.data.demo_files` and
writes the store arrays of `clsdp.data.store` (``data/depth``, ``data/camera_intrinsic``,
``data/camera_pose``, ``data/point_cloud``). Clouds are made with the same `clsdp.geometry`
functions the deployment teams call, at the recorded camera resolution, from the recorded RGB
and depth, keeping the workspace box that the demo json's env_info records (the env's
`workspace_box`, written by the depth replay: the data layer does not import the envs).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import zarr

from clsdp.constants import POINT_CLOUD_POINTS
from clsdp.data import store as layout
from clsdp.data.demo_files import DemoEpisode, DemoFileError, DemoFileInfo, EpisodeReader, episode_rows
from clsdp.geometry import agent_clouds, global_cloud, resize_depth, scale_intrinsic

DEPTH_REPLAY_HINT = "add it with `clsdp demos depth --demos <demos> --out <new folder>` and build from that folder"


def geometry_meta(infos: Sequence[DemoFileInfo]) -> dict:
    """DatasetMeta.geometry for these files; `DemoFileError` for one without depth or workspace box."""
    for info in infos:
        if not info.has_depth:
            raise DemoFileError(info.h5_path, f"has no depth, which --geometry needs; {DEPTH_REPLAY_HINT}")
        if info.workspace is None:
            raise DemoFileError(info.json_path, f"env_info has no workspace box, which --geometry needs; {DEPTH_REPLAY_HINT}")
        if info.workspace != infos[0].workspace:
            raise DemoFileError(info.json_path, f"workspace box {info.workspace} differs from {infos[0].workspace} "
                                f"in {infos[0].json_path}")
    return {"points": POINT_CLOUD_POINTS, "workspace": [list(corner) for corner in infos[0].workspace]}


@dataclass
class _GeometryArrays:
    """The store's geometry arrays being written (ΣT rows each); cameras in memory until the end."""

    depth: list[zarr.Array]
    """Per agent (ΣT, 1, s, s) float16."""
    clouds: list[zarr.Array]
    """Per agent (ΣT, P, 6) float32."""
    union: zarr.Array
    """(ΣT, P, 6) float32."""
    intrinsic: np.ndarray
    """(ΣT, N, 3, 3) float32, for the s x s image."""
    pose: np.ndarray
    """(ΣT, N, 4, 4) float32."""


def _write_episode(reader: EpisodeReader, e: DemoEpisode, out: _GeometryArrays, offset: int, size: int, chunk: int,
                   geometry: dict) -> None:
    """Write episode `e`'s rows [offset, offset + T) of every geometry array."""
    num_agents = len(out.depth)
    workspace, points = np.asarray(geometry["workspace"], np.float32), geometry["points"]
    cameras = [reader.camera(e, i) for i in range(num_agents)]
    intrinsic = np.stack([k for k, _ in cameras], axis=1)  # (T, N, 3, 3) at the recorded size
    pose = np.stack([p for _, p in cameras], axis=1)  # (T, N, 4, 4)
    depth_chunks = zip(*(reader.depth_chunks(e, i, chunk) for i in range(num_agents)), strict=True)
    rgb_chunks = zip(*(reader.rgb_chunks(e, i, chunk) for i in range(num_agents)), strict=True)
    lo = 0
    for depths, rgbs in zip(depth_chunks, rgb_chunks, strict=True):  # N x (n, H, W) metres, N x (n, H, W, 3)
        n, rows = len(depths[0]), slice(offset + lo, offset + lo + len(depths[0]))
        clouds = np.stack([agent_clouds(np.stack([d[t] for d in depths]), np.stack([c[t] for c in rgbs]),
                                        intrinsic[lo + t], pose[lo + t], workspace, points)
                           for t in range(n)])  # (n, N, P, 6)
        for i in range(num_agents):
            out.depth[i][rows] = resize_depth(depths[i], size)[:, None].astype(np.float16)  # (n, 1, s, s)
            out.clouds[i][rows] = clouds[:, i]
        out.union[rows] = np.stack([global_cloud(c, points) for c in clouds])  # (n, P, 6)
        lo += n
    hw = depths[0].shape[-2:]
    out.intrinsic[offset : offset + e.num_steps] = scale_intrinsic(intrinsic, hw, size)
    out.pose[offset : offset + e.num_steps] = pose


def write_geometry(root: zarr.Group, episodes: Sequence[DemoEpisode], num_agents: int, size: int, chunk: int,
                   geometry: dict) -> None:
    """Stream every episode's geometry into the store's data/ arrays (ΣT rows each, episode order)."""
    total, points = sum(e.num_steps for e in episodes), geometry["points"]

    def frames(key: str, shape: tuple[int, ...], dtype: type) -> zarr.Array:
        return root.create_dataset(key, shape=(total, *shape), chunks=(chunk, *shape), dtype=dtype)

    out = _GeometryArrays(
        depth=[frames(layout.depth_key(i), (1, size, size), np.float16) for i in range(num_agents)],
        clouds=[frames(layout.point_cloud_key(i), (points, 6), np.float32) for i in range(num_agents)],
        union=frames(layout.GLOBAL_POINT_CLOUD_KEY, (points, 6), np.float32),
        intrinsic=np.empty((total, num_agents, 3, 3), np.float32),
        pose=np.empty((total, num_agents, 4, 4), np.float32),
    )
    for reader, e, offset in episode_rows(episodes, "geometry"):
        _write_episode(reader, e, out, offset, size, chunk, geometry)
    root.create_dataset(layout.CAMERA_INTRINSIC_KEY, data=out.intrinsic, chunks=(min(total, 4096), num_agents, 3, 3))
    root.create_dataset(layout.CAMERA_POSE_KEY, data=out.pose, chunks=(min(total, 4096), num_agents, 4, 4))
