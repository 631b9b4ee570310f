"""Build the training dataset: ManiSkill demo files (h5 + json) -> one zarr store + normalizers.

Reads demo files through `clsdp.data.demo_files` (the only module that knows their layout) and
writes the store laid out in `clsdp.data.store`: per agent the head-camera RGB resized to
`image_size` (cv2 INTER_AREA), every agent's measured qpos (the proprio input and the privileged
CVAE target; never the action, see pitfall 21), every agent's actions, episode ends, instruction
ids and texts, a fixed validation split by episode, provenance metadata, and normalizers fitted on
the training episodes only. With `geometry` also each agent camera's depth, camera parameters and
point clouds (`clsdp.data.build_geometry`), from demo files with depth (`clsdp demos depth`).

All inputs are checked before anything is written (including that no (task, seed) is recorded
twice, which would put one episode in both splits), and the store is assembled in a hidden
sibling folder that is renamed into place at the end; a failed or interrupted build leaves
nothing at the output path.

    clsdp data build --demos demos/LiftBarrier --out data/LiftBarrier.zarr --image-size 64
    clsdp data build --demos demos_depth/LiftBarrier --out data/LiftBarrier_geometry.zarr --geometry
"""

from __future__ import annotations

import dataclasses
import logging
import shutil
import uuid
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zarr

from clsdp.config.presets import preset_image_size
from clsdp.constants import ACTION, ACTION_DIM, OBS_STATE, PRIV_FUTURE_STATES, PRIV_OBJECT_POSE, QPOS_DIM, agent_uid
from clsdp.data import store as layout
from clsdp.data.build_geometry import geometry_meta, write_geometry
from clsdp.data.demo_files import (
    CONTROL_MODE,
    DemoEpisode,
    DemoFileError,
    DemoFileInfo,
    episode_rows,
    find_demo_files,
    inspect_demo_file,
    read_episodes,
)
from clsdp.data.images import resize_frames
from clsdp.normalizer import Normalizer

log = logging.getLogger(__name__)


class BuildError(Exception):
    """The build cannot proceed for a reason other than a bad demo file (e.g. the output exists)."""


@dataclass(frozen=True)
class BuildConfig:
    """`clsdp data build`: convert demo files into one zarr training dataset."""

    demos: tuple[Path, ...]
    """Demo .h5 files, or folders searched recursively for them (each needs its .json sidecar)."""
    out: Path
    """Dataset to write, a zarr directory store (e.g. data/LiftBarrier.zarr)."""
    image_size: int = dataclasses.field(default_factory=preset_image_size)
    """Side h = w of the stored square images, recorded in the store's metadata: the policy image size
    `clsdp train` trains at (default: the cpu preset's `TaskDims.image_size`)."""
    max_episodes: int | None = None
    """Keep only the first N episodes (sorted files, then json order); default keeps all."""
    val_ratio: float = 0.02
    """Fraction of episodes held out for validation (at least one when > 0)."""
    split_seed: int = 42
    """Seed of the validation split."""
    chunk_frames: int = 16
    """Frames per zarr image chunk (also the h5 read size)."""
    overwrite: bool = False
    """Replace an existing dataset at `out` (only once the new one is complete)."""
    geometry: bool = False
    """Also write depth, camera parameters and point clouds (needs demos with depth: `clsdp demos depth`)."""

    def __post_init__(self) -> None:
        if not self.demos:
            raise ValueError("give at least one demo file or folder with --demos")
        if self.image_size < 8:
            raise ValueError(f"image_size must be >= 8, got {self.image_size}")
        if self.max_episodes is not None and self.max_episodes < 1:
            raise ValueError(f"max_episodes must be >= 1, got {self.max_episodes}")
        if not 0.0 <= self.val_ratio < 1.0:
            raise ValueError(f"val_ratio must be in [0, 1), got {self.val_ratio}")
        if self.chunk_frames < 1:
            raise ValueError(f"chunk_frames must be >= 1, got {self.chunk_frames}")


def split_episodes(num_episodes: int, val_ratio: float, seed: int) -> np.ndarray:
    """(E,) bool validation mask: round(E * val_ratio) episodes (>= 1 when val_ratio > 0), seeded."""
    num_val = round(num_episodes * val_ratio)
    if val_ratio > 0:
        num_val = max(1, num_val)
    if num_val >= num_episodes:
        raise BuildError(
            f"val_ratio {val_ratio} on {num_episodes} episode(s) leaves no training episode; "
            "lower --val-ratio (0 disables validation)"
        )
    is_val = np.zeros(num_episodes, dtype=bool)
    is_val[np.random.default_rng(seed).choice(num_episodes, size=num_val, replace=False)] = True
    return is_val


def _check_same_task(infos: Sequence[DemoFileInfo]) -> None:
    first = infos[0]
    for info in infos[1:]:
        if (info.env_id, info.num_agents) != (first.env_id, first.num_agents):
            raise DemoFileError(
                info.h5_path,
                f"holds {info.env_id} with {info.num_agents} agents, but {first.h5_path} holds "
                f"{first.env_id} with {first.num_agents}; build one dataset per task",
            )


def _check_unique_seeds(env_id: str, episodes: Sequence[DemoEpisode]) -> None:
    """Refuse two episodes of one (task, seed): the same episode could land in both splits."""
    first_of: dict[int, DemoEpisode] = {}
    for e in episodes:
        first = first_of.setdefault(e.seed, e)
        if first is not e:
            raise BuildError(
                f"{env_id} seed {e.seed} is recorded twice, in {first.h5_path} ({first.traj_key}) and "
                f"{e.h5_path} ({e.traj_key}); pass each demo folder or file once"
            )


def _instruction_table(episodes: Sequence[DemoEpisode]) -> dict[int, str]:
    """instruction_id -> text; one id must mean one text in every file."""
    table: dict[int, tuple[str, Path]] = {}
    for e in episodes:
        text, where = table.setdefault(e.instruction_id, (e.instruction, e.h5_path))
        if text != e.instruction:
            raise DemoFileError(
                e.h5_path, f"instruction_id {e.instruction_id} is {e.instruction!r} here but {text!r} in {where}"
            )
    return {k: text for k, (text, _) in sorted(table.items())}


def _select_episodes(infos: Sequence[DemoFileInfo], max_episodes: int | None) -> list[DemoEpisode]:
    episodes = [e for info in infos for e in info.episodes]
    log.info("found %d episodes in %d demo file(s)", len(episodes), len(infos))
    if max_episodes is not None and max_episodes < len(episodes):
        log.warning("--max-episodes %d: keeping the first %d of %d episodes", max_episodes, max_episodes, len(episodes))
        episodes = episodes[:max_episodes]
    failed = [f"{e.h5_path.name}:{e.traj_key}" for e in episodes if e.success is False]
    if failed:
        log.warning("%d episode(s) did not succeed and are kept: %s", len(failed), ", ".join(failed))
    return episodes


def _check_output(out: Path, overwrite: bool) -> None:
    """Refuse an existing `out` unless overwriting, and never overwrite something not built here."""
    if not out.exists():
        return
    if not overwrite:
        raise BuildError(f"{out} already exists; pass --overwrite to replace it")
    if not (out / ".zgroup").is_file() or layout.META_ATTR not in zarr.open_group(str(out), mode="r").attrs:
        raise BuildError(f"{out} exists and is not a dataset built by `clsdp data build`; not overwriting it")


@contextmanager
def _staged_output(out: Path, overwrite: bool) -> Iterator[Path]:
    """Yield a hidden sibling folder to build in; rename it to `out` only if the body succeeds."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tag = uuid.uuid4().hex[:8]
    staging = out.parent / f".{out.name}.partial-{tag}"
    try:
        yield staging
        _check_output(out, overwrite)  # again: another process may have written `out` meanwhile
        if out.exists():
            old = out.parent / f".{out.name}.old-{tag}"
            out.rename(old)
            staging.rename(out)
            shutil.rmtree(old)
        else:
            staging.rename(out)
    finally:
        if staging.exists():  # also on KeyboardInterrupt
            shutil.rmtree(staging)


def _write_arrays(root: zarr.Group, cfg: BuildConfig, episodes: Sequence[DemoEpisode], num_agents: int
                  ) -> tuple[str, ...]:
    """Stream every episode into the store's data/ arrays (ΣT rows each); returns the object names."""
    total = sum(e.num_steps for e in episodes)
    size = cfg.image_size
    qpos = np.empty((total, num_agents, QPOS_DIM), np.float32)
    action = np.empty((total, num_agents, ACTION_DIM), np.float32)
    rgb = [
        root.create_dataset(
            layout.rgb_key(i), shape=(total, 3, size, size), chunks=(cfg.chunk_frames, 3, size, size), dtype=np.uint8
        )
        for i in range(num_agents)
    ]
    with read_episodes(episodes[0].h5_path) as reader:
        names = reader.object_names(episodes[0])
    poses = np.empty((total, 7 * len(names)), np.float32)
    for reader, e, offset in episode_rows(episodes, "episodes"):
        rows = slice(offset, offset + e.num_steps)
        if names and reader.object_names(e) != names:
            raise BuildError(f"{e.h5_path}: episode {e.episode_id} records objects {reader.object_names(e)}, "
                             f"not {names} like the first episode")
        poses[rows] = reader.object_poses(e, names)
        for i in range(num_agents):
            qpos[rows, i] = reader.qpos(e, i)
            action[rows, i] = reader.actions(e, i)
            lo = offset
            for frames in reader.rgb_chunks(e, i, cfg.chunk_frames):  # (n, H, W, 3)
                rgb[i][lo : lo + len(frames)] = resize_frames(frames, size).transpose(0, 3, 1, 2)
                lo += len(frames)
    root.create_dataset(layout.QPOS_KEY, data=qpos, chunks=(min(total, 4096), num_agents, QPOS_DIM))
    root.create_dataset(layout.ACTION_KEY, data=action, chunks=(min(total, 4096), num_agents, ACTION_DIM))
    if names:
        root.create_dataset(layout.OBJECT_POSE_KEY, data=poses, chunks=(min(total, 4096), poses.shape[1]))
    return names


def _write_normalizers(staging: Path, root: zarr.Group, num_agents: int) -> None:
    """Fit on the training episodes' steps: one normalizer per agent and one for joint actions.

    Agent i's: ACTION and OBS_STATE from agent i; PRIV_FUTURE_STATES from every agent's qpos pooled,
    because the privileged target holds all agents' joints. Joint: ACTION over the (N * 8,)
    concatenated actions, OBS_STATE pooled over agents (it applies to (..., N, L, 9) states).
    """
    ends = root[layout.EPISODE_ENDS_KEY][:]
    step_is_val = np.repeat(root[layout.IS_VAL_KEY][:], np.diff(ends, prepend=0))  # (ΣT,)
    qpos = root[layout.QPOS_KEY][:][~step_is_val]  # (n, N, 9)
    action = root[layout.ACTION_KEY][:][~step_is_val]  # (n, N, 8)
    pooled_qpos = qpos.reshape(-1, QPOS_DIM)  # (n * N, 9)
    (staging / layout.NORMALIZER_DIR).mkdir()
    objects = {PRIV_OBJECT_POSE: root[layout.OBJECT_POSE_KEY][:][~step_is_val]} if layout.OBJECT_POSE_KEY in root else {}
    for i in range(num_agents):
        fitted = Normalizer.fit({ACTION: action[:, i], OBS_STATE: qpos[:, i], PRIV_FUTURE_STATES: pooled_qpos, **objects})
        fitted.save(layout.normalizer_path(staging, agent_uid(i)))
    joint = Normalizer.fit({ACTION: action.reshape(len(action), -1), OBS_STATE: pooled_qpos})
    joint.save(layout.normalizer_path(staging, layout.JOINT_NORMALIZER))


def build_dataset(cfg: BuildConfig) -> layout.DatasetMeta:
    """Check all demo files, then write the dataset at `cfg.out` atomically; returns its metadata.

    Raises `DemoFileError` for an unusable input file and `BuildError` for other refusals;
    in both cases nothing is written at `cfg.out`.
    """
    _check_output(Path(cfg.out), cfg.overwrite)
    infos = [inspect_demo_file(p) for p in find_demo_files(cfg.demos)]
    _check_same_task(infos)
    episodes = _select_episodes(infos, cfg.max_episodes)
    _check_unique_seeds(infos[0].env_id, episodes)
    instructions = _instruction_table(episodes)
    is_val = split_episodes(len(episodes), cfg.val_ratio, cfg.split_seed)
    num_agents = infos[0].num_agents
    geometry = geometry_meta(infos) if cfg.geometry else None
    meta = layout.DatasetMeta(
        env_id=infos[0].env_id,
        num_agents=num_agents,
        control_mode=CONTROL_MODE,
        image_size=cfg.image_size,
        source_image_hw=infos[0].image_hw,
        instructions=instructions,
        val_ratio=cfg.val_ratio,
        split_seed=cfg.split_seed,
        max_episodes=cfg.max_episodes,
        source_files=tuple(str(info.h5_path) for info in infos),
        episodes=tuple(
            layout.EpisodeSource(
                str(e.h5_path), e.episode_id, e.seed, e.num_steps, e.instruction_id, e.success, bool(v)
            )
            for e, v in zip(episodes, is_val, strict=True)
        ),
        geometry=geometry,
    )
    with _staged_output(Path(cfg.out), cfg.overwrite) as staging:
        root = zarr.open_group(str(staging), mode="w")
        object_names = _write_arrays(root, cfg, episodes, num_agents)
        meta = dataclasses.replace(meta, object_names=object_names)
        if geometry is not None:
            write_geometry(root, episodes, num_agents, cfg.image_size, cfg.chunk_frames, geometry)
        root.create_dataset(layout.EPISODE_ENDS_KEY, data=np.cumsum([e.num_steps for e in episodes], dtype=np.int64))
        root.create_dataset(layout.INSTRUCTION_ID_KEY, data=np.array([e.instruction_id for e in episodes], np.int64))
        root.create_dataset(layout.IS_VAL_KEY, data=is_val)
        _write_normalizers(staging, root, num_agents)
        root.attrs[layout.META_ATTR] = meta.to_json()
    log.info(
        "wrote %s: %s, %d agents, %d episodes (%d val), %d steps, images %dx%d%s",
        cfg.out,
        meta.env_id,
        num_agents,
        len(episodes),
        int(is_val.sum()),
        sum(e.num_steps for e in episodes),
        cfg.image_size,
        cfg.image_size,
        f", depth and {geometry['points']}-point clouds" if geometry else "",
    )
    return meta
