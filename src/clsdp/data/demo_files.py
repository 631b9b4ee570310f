"""The one module that knows the on-disk layout of demo files (ManiSkill `RecordEpisode` h5 + json).

Reads `<name>.h5` and its `<name>.json` sidecar in the layout ManiSkill 3.0.1's
`mani_skill.utils.wrappers.RecordEpisode` writes for our multi-agent envs behind ManiSkill's
`FlattenActionSpaceWrapper` (obs mode `rgb`, one env per recorder, so the env axis is sliced away),
which is what ManiSkill's `replay_trajectory` replays:

    traj_<k>/obs/agent/panda-<i>/qpos                  (T+1, 9) float32   measured joints s_0 .. s_T
    traj_<k>/obs/sensor_data/head_camera_agent<i>/rgb  (T+1, H, W, 3) uint8
    traj_<k>/obs/sensor_data/head_camera_agent<i>/depth  (T+1, H, W, 1) int16 mm  (optional: obs mode
                                                                          `rgb+depth`, `clsdp demos depth`)
    traj_<k>/obs/sensor_param/head_camera_agent<i>/{intrinsic_cv (T+1, 3, 3), cam2world_gl (T+1, 4, 4)}
                                                       float32 (read only with depth)
    traj_<k>/actions                                   (T, N*8) float32   commands a_0 .. a_{T-1},
                                                                          agent i in columns [8i, 8i+8)
    traj_<k>/env_states/{actors, articulations}/...    (T+1, D) float32   (actors read for object poses)
    traj_<k>/{terminated, truncated, success}          (T,) bool          (not read)
    <name>.json: env_info {env_id, env_kwargs, max_episode_steps, workspace (with depth)},
                 episodes[] {episode_id, episode_seed, control_mode, elapsed_steps, reset_kwargs,
                             success, instruction (str), instruction_id (int)}

The number of agents N is the number of ``obs/agent/panda-<i>`` groups. `control_mode` is the dict
{panda-<i>: mode} that multi-agent envs record (a plain string is also accepted); every mode must
be `pd_joint_pos`. `instruction` and `instruction_id` are our additions to each json episode, which
the demo recorder must write, and so is env_info's `workspace` ([[x0, y0, z0], [x1, y1, z1]], the
env's box that point clouds keep), which the depth replay writes so that the dataset build needs
no env; the rest is ManiSkill's. Depth is optional: a file has it for every agent camera of every
episode or for none.

Files of the layout before (``actions`` a group of per-agent ``panda-<i>`` datasets, which
ManiSkill's replay tool cannot read) are refused with a message saying to regenerate them.

Every problem with a file (not HDF5, truncated, corrupt chunks, a missing sidecar, json and h5 that
disagree, another control mode, missing keys, wrong shapes) raises `DemoFileError` naming the file
and the fault. Nothing here writes anything.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
from tqdm import tqdm

from clsdp.constants import ACTION_DIM, QPOS_DIM, agent_camera, agent_uid
from clsdp.geometry import SENSOR_DEPTH_SCALE, camera_from_sensor

CONTROL_MODE = "pd_joint_pos"
"""The only control mode the policies are trained for (absolute joint targets)."""

_AGENT_KEY = re.compile(r"^panda-(\d+)$")


class DemoFileError(Exception):
    """A demo file cannot be used; the message names the file and what is wrong with it."""

    def __init__(self, path: Path | str, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


@dataclass(frozen=True)
class DemoEpisode:
    """One recorded episode (json entry + validated h5 group); the arrays stay on disk."""

    h5_path: Path
    traj_key: str
    """h5 group name, ``traj_<episode_id>``."""
    episode_id: int
    seed: int
    """`episode_seed` from the json."""
    num_steps: int
    """T, the number of actions (the group holds T+1 observations)."""
    instruction: str
    instruction_id: int
    success: bool | None
    """Success at the last step, as the recorder saw it (None if the env reports none)."""


@dataclass(frozen=True)
class DemoFileInfo:
    """What one demo file holds, checked against its sidecar; see `inspect_demo_file`."""

    h5_path: Path
    json_path: Path
    env_id: str
    num_agents: int
    image_hw: tuple[int, int]
    """(H, W) of the recorded agent head cameras."""
    episodes: tuple[DemoEpisode, ...]
    has_depth: bool = False
    """Every agent camera of every episode has depth and camera parameters."""
    workspace: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    """env_info's workspace box (min corner, max corner), when the sidecar records one."""


def sidecar_path(h5_path: Path) -> Path:
    """`<name>.json` next to `<name>.h5`, as `RecordEpisode` names it."""
    return h5_path.with_suffix(".json")


def find_demo_files(paths: Sequence[Path]) -> list[Path]:
    """Expand files and folders (searched recursively for ``*.h5``) into a sorted, unique list.

    Hidden files (a leading dot, e.g. a recorder's ``.seed_0000001.partial.h5``) are skipped.
    """
    found: list[Path] = []
    for path in paths:
        path = Path(path)
        if path.is_dir():
            in_dir = sorted(p for p in path.rglob("*.h5") if not p.name.startswith("."))
            if not in_dir:
                raise DemoFileError(path, "folder holds no .h5 demo files")
            found.extend(in_dir)
        elif path.is_file():
            if path.suffix != ".h5":
                raise DemoFileError(path, "a demo file must be a ManiSkill trajectory ending in .h5")
            found.append(path)
        else:
            raise DemoFileError(path, "no such file or folder")
    return sorted({p.resolve() for p in found})


def _read_sidecar(h5_path: Path) -> dict:
    json_path = sidecar_path(h5_path)
    if not json_path.is_file():
        raise DemoFileError(h5_path, f"json sidecar {json_path.name} is missing (RecordEpisode writes both)")
    try:
        with open(json_path) as f:
            data = json.load(f)
    except (OSError, json.JSONDecodeError) as err:
        raise DemoFileError(json_path, f"json sidecar is not readable JSON ({err})") from err
    if not isinstance(data, dict) or not isinstance(data.get("env_info"), dict) or "episodes" not in data:
        raise DemoFileError(json_path, "json sidecar lacks 'env_info' or 'episodes'")
    return data


@contextmanager
def open_h5(h5_path: Path) -> Iterator[h5py.File]:
    """Open a demo h5 read-only; a file HDF5 cannot open becomes a `DemoFileError`."""
    try:
        f = h5py.File(h5_path, "r")
    except OSError as err:
        raise DemoFileError(h5_path, f"not a readable HDF5 file, truncated or corrupt ({err})") from err
    with f:
        yield f


_H5_READ_ERRORS = (OSError, RuntimeError, KeyError)
"""What h5py raises when a file opens but its metadata or data chunks are damaged."""


def _episode_from_json(h5_path: Path, entry: dict) -> DemoEpisode:
    """Parse and check one json episode entry."""
    where = f"json episode {entry.get('episode_id', '?')}"
    missing = [k for k in ("episode_id", "episode_seed", "control_mode", "elapsed_steps") if k not in entry]
    if missing:
        raise DemoFileError(h5_path, f"{where} lacks {missing}")
    mode = entry["control_mode"]
    modes = set(mode.values()) if isinstance(mode, dict) else {mode}  # multi-agent envs record a dict
    if modes != {CONTROL_MODE}:
        raise DemoFileError(h5_path, f"{where} was recorded with control mode {mode!r}; need {CONTROL_MODE!r}")
    if not isinstance(entry.get("instruction"), str) or not isinstance(entry.get("instruction_id"), int):
        raise DemoFileError(h5_path, f"{where} needs 'instruction' (str) and 'instruction_id' (int)")
    return DemoEpisode(
        h5_path=h5_path,
        traj_key=f"traj_{entry['episode_id']}",
        episode_id=int(entry["episode_id"]),
        seed=int(entry["episode_seed"]),
        num_steps=int(entry["elapsed_steps"]),
        instruction=entry["instruction"],
        instruction_id=entry["instruction_id"],
        success=None if entry.get("success") is None else bool(entry["success"]),
    )


def _agent_count(h5_path: Path, group: h5py.Group) -> int:
    """N from ``obs/agent/panda-<i>``; the indices must be 0 .. N-1."""
    agents = group.get("obs/agent")
    if not isinstance(agents, h5py.Group):
        raise DemoFileError(h5_path, f"{group.name}/obs/agent is missing")
    indices = sorted(int(m.group(1)) for k in agents if (m := _AGENT_KEY.match(k)))
    if not indices or indices != list(range(len(indices))):
        raise DemoFileError(h5_path, f"{agents.name} has agents {list(agents)}; need panda-0 .. panda-(N-1)")
    return len(indices)


def _check_dataset(h5_path: Path, group: h5py.Group, key: str, shape: tuple, dtype: np.dtype) -> None:
    ds = group.get(key)
    if not isinstance(ds, h5py.Dataset):
        raise DemoFileError(h5_path, f"{group.name}/{key} is missing")
    if ds.shape != shape or ds.dtype != dtype:
        raise DemoFileError(h5_path, f"{group.name}/{key} is {ds.shape} {ds.dtype}; expected {shape} {np.dtype(dtype)}")


def _check_depth(h5_path: Path, group: h5py.Group, steps: int, num_agents: int, hw: tuple[int, int]) -> bool:
    """Whether the group records depth (judged by agent 0's camera); if so, check every agent's."""
    if f"obs/sensor_data/{agent_camera(0)}/depth" not in group:
        return False
    for i in range(num_agents):
        camera = agent_camera(i)
        _check_dataset(h5_path, group, f"obs/sensor_data/{camera}/depth", (steps + 1, *hw, 1), np.int16)
        _check_dataset(h5_path, group, f"obs/sensor_param/{camera}/intrinsic_cv", (steps + 1, 3, 3), np.float32)
        _check_dataset(h5_path, group, f"obs/sensor_param/{camera}/cam2world_gl", (steps + 1, 4, 4), np.float32)
    return True


def _workspace(json_path: Path, env_info: dict) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
    """env_info's workspace box, checked: [[x0, y0, z0], [x1, y1, z1]] with min < max."""
    if "workspace" not in env_info:
        return None
    box = np.asarray(env_info["workspace"], dtype=np.float64)
    if box.shape != (2, 3) or not np.all(box[0] < box[1]):
        raise DemoFileError(json_path, f"env_info.workspace {env_info['workspace']!r} is not [[x0, y0, z0], [x1, y1, z1]] "
                            "with min < max")
    return tuple(map(tuple, box.tolist()))


def _check_episode_group(h5_path: Path, group: h5py.Group, steps: int, num_agents: int) -> tuple[int, int]:
    """Validate shapes of one trajectory group; returns the agent cameras' (H, W)."""
    if steps < 1:
        raise DemoFileError(h5_path, f"{group.name} has no actions (elapsed_steps={steps})")
    actions = group.get("actions")
    if isinstance(actions, h5py.Group):
        raise DemoFileError(
            h5_path,
            f"{actions.name} is a group of per-agent datasets, the old layout that ManiSkill's replay tool "
            "cannot read; regenerate the file with `clsdp demos`",
        )
    if not isinstance(actions, h5py.Dataset):
        raise DemoFileError(h5_path, f"{group.name}/actions is missing")
    if actions.ndim != 2 or actions.shape[0] != steps:
        raise DemoFileError(
            h5_path, f"json and h5 disagree: json elapsed_steps={steps}, but {actions.name} is {actions.shape}"
        )
    rgb0 = group.get(f"obs/sensor_data/{agent_camera(0)}/rgb")
    if not isinstance(rgb0, h5py.Dataset) or rgb0.ndim != 4:
        raise DemoFileError(
            h5_path, f"{group.name}/obs/sensor_data/{agent_camera(0)}/rgb is missing; record obs_mode 'rgb'"
        )
    hw = (int(rgb0.shape[1]), int(rgb0.shape[2]))
    _check_dataset(h5_path, group, "actions", (steps, num_agents * ACTION_DIM), np.float32)
    for i in range(num_agents):
        _check_dataset(h5_path, group, f"obs/agent/{agent_uid(i)}/qpos", (steps + 1, QPOS_DIM), np.float32)
        _check_dataset(h5_path, group, f"obs/sensor_data/{agent_camera(i)}/rgb", (steps + 1, *hw, 3), np.uint8)
    return hw


def inspect_demo_file(h5_path: Path) -> DemoFileInfo:
    """Check one demo file against its sidecar and the layout above, reading only metadata.

    Raises `DemoFileError` on the first problem found.
    """
    h5_path = Path(h5_path)
    sidecar = _read_sidecar(h5_path)
    env_id = sidecar["env_info"].get("env_id")
    if not isinstance(env_id, str):
        raise DemoFileError(sidecar_path(h5_path), "env_info.env_id is missing")
    episodes = tuple(_episode_from_json(h5_path, entry) for entry in sidecar["episodes"])
    if not episodes:
        raise DemoFileError(h5_path, "json sidecar lists no episodes")
    with open_h5(h5_path) as f:
        try:
            json_keys = {e.traj_key for e in episodes}
            h5_keys = {k for k in f.keys() if k.startswith("traj_")}
            if json_keys != h5_keys:
                raise DemoFileError(
                    h5_path,
                    f"json and h5 disagree: only in json {sorted(json_keys - h5_keys)}, "
                    f"only in h5 {sorted(h5_keys - json_keys)}",
                )
            num_agents = _agent_count(h5_path, f[episodes[0].traj_key])
            image_hw, has_depth = None, None
            for e in episodes:
                hw = _check_episode_group(h5_path, f[e.traj_key], e.num_steps, num_agents)
                if image_hw not in (None, hw):
                    raise DemoFileError(h5_path, f"{e.traj_key} has camera size {hw}, earlier episodes {image_hw}")
                image_hw = hw
                depth = _check_depth(h5_path, f[e.traj_key], e.num_steps, num_agents, hw)
                if has_depth not in (None, depth):
                    raise DemoFileError(h5_path, f"{e.traj_key} {'has' if depth else 'lacks'} depth, unlike earlier episodes")
                has_depth = depth
        except _H5_READ_ERRORS as err:
            raise DemoFileError(h5_path, f"HDF5 metadata unreadable, the file is corrupt ({err!r})") from err
    return DemoFileInfo(
        h5_path=h5_path,
        json_path=sidecar_path(h5_path),
        env_id=env_id,
        num_agents=num_agents,
        image_hw=image_hw,
        episodes=episodes,
        has_depth=has_depth,
        workspace=_workspace(sidecar_path(h5_path), sidecar["env_info"]),
    )


class EpisodeReader:
    """Reads the arrays of episodes of one open demo file; drops the final observation s_T.

    Use through `read_episodes`. A damaged data chunk raises `DemoFileError`.
    """

    def __init__(self, h5: h5py.File) -> None:
        self._h5 = h5

    def _read(self, key: str, rows: slice, columns: slice = slice(None)) -> np.ndarray:
        try:
            return self._h5[key][rows, columns]
        except _H5_READ_ERRORS as err:
            raise DemoFileError(
                self._h5.filename, f"cannot read {key} rows {rows.start}:{rows.stop}, the file is corrupt ({err!r})"
            ) from err

    def qpos(self, episode: DemoEpisode, agent_index: int) -> np.ndarray:
        """Measured joint positions s_0 .. s_{T-1}: (T, QPOS_DIM) float32."""
        key = f"{episode.traj_key}/obs/agent/{agent_uid(agent_index)}/qpos"
        return self._read(key, slice(0, episode.num_steps))

    def actions(self, episode: DemoEpisode, agent_index: int) -> np.ndarray:
        """Commanded actions a_0 .. a_{T-1}: (T, ACTION_DIM) float32."""
        columns = slice(agent_index * ACTION_DIM, (agent_index + 1) * ACTION_DIM)
        return self._read(f"{episode.traj_key}/actions", slice(0, episode.num_steps), columns)

    def object_names(self, episode: DemoEpisode) -> tuple[str, ...]:
        """Names of the recorded task objects (env_states/actors except the table), sorted; () if none."""
        group = self._h5.get(f"{episode.traj_key}/env_states/actors")
        return tuple(sorted(k for k in group if k != "table")) if group is not None else ()

    def object_poses(self, episode: DemoEpisode, names: tuple[str, ...]) -> np.ndarray:
        """Poses (p, q) of the named objects at steps 0 .. T-1: (T, K * 7) float32 (env states' first 7)."""
        rows = slice(0, episode.num_steps)
        poses = [self._read(f"{episode.traj_key}/env_states/actors/{n}", rows)[:, :7] for n in names]
        return np.concatenate(poses, axis=1).astype(np.float32) if poses else np.zeros((episode.num_steps, 0), np.float32)

    def rgb_chunks(self, episode: DemoEpisode, agent_index: int, chunk: int) -> Iterator[np.ndarray]:
        """The agent's head-camera frames 0 .. T-1 in pieces of (<=chunk, H, W, 3) uint8."""
        key = f"{episode.traj_key}/obs/sensor_data/{agent_camera(agent_index)}/rgb"
        for lo in range(0, episode.num_steps, chunk):
            yield self._read(key, slice(lo, min(lo + chunk, episode.num_steps)))

    def depth_chunks(self, episode: DemoEpisode, agent_index: int, chunk: int) -> Iterator[np.ndarray]:
        """The agent's head-camera depth at steps 0 .. T-1 in pieces of (<=chunk, H, W) float32 metres
        (0 = no return); only for a file with `has_depth`."""
        key = f"{episode.traj_key}/obs/sensor_data/{agent_camera(agent_index)}/depth"
        for lo in range(0, episode.num_steps, chunk):
            yield self._read(key, slice(lo, min(lo + chunk, episode.num_steps)))[..., 0].astype(np.float32) * SENSOR_DEPTH_SCALE

    def camera(self, episode: DemoEpisode, agent_index: int) -> tuple[np.ndarray, np.ndarray]:
        """The agent camera's OpenCV K (T, 3, 3) at the recorded size and OpenCV camera-to-world (T, 4, 4),
        float32, at steps 0 .. T-1; only for a file with `has_depth`."""
        group = f"{episode.traj_key}/obs/sensor_param/{agent_camera(agent_index)}"
        rows = slice(0, episode.num_steps)
        return camera_from_sensor(self._read(f"{group}/intrinsic_cv", rows), self._read(f"{group}/cam2world_gl", rows))


@contextmanager
def read_episodes(h5_path: Path) -> Iterator[EpisodeReader]:
    """Context manager giving an `EpisodeReader` over a file checked by `inspect_demo_file`."""
    with open_h5(h5_path) as f:
        yield EpisodeReader(f)


def episode_rows(episodes: Sequence[DemoEpisode], desc: str) -> Iterator[tuple[EpisodeReader, DemoEpisode, int]]:
    """Every episode with a reader of its file and its first row in a store of their ΣT frames.

    Episodes are read file by file (each file opened once, episodes of one file in their given
    order), which is the row order of every array `clsdp data build` writes; a tqdm bar counts them.
    """
    by_file: dict[Path, list[DemoEpisode]] = {}
    for e in episodes:
        by_file.setdefault(e.h5_path, []).append(e)
    offset = 0
    with tqdm(total=len(episodes), desc=desc, unit="ep") as bar:
        for h5_path, file_episodes in by_file.items():
            with read_episodes(h5_path) as reader:
                for e in file_episodes:
                    yield reader, e, offset
                    offset += e.num_steps
                    bar.update()

