"""A tiny real LiftBarrier geometry store: expert demos -> depth replay -> `build --geometry`.

`make_geometry_store(folder)` runs everything in this process (no worker processes): the
scripted expert on seeds 0 and 1 with 64 x 64 cameras, recorded by `EpisodeRecorder` as
`clsdp demos` does, the depth replay of `clsdp demos depth`, then the dataset build with
`--geometry` at image size 32 (val_ratio 0.5: one training and one validation episode). Writes
under `folder` only: ``demos/``, ``demos_depth/`` and ``LiftBarrier_geometry.zarr``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from clsdp.data.build import BuildConfig, build_dataset
from clsdp.envs.make import make_env
from clsdp.experts.demos import demo_path
from clsdp.experts.depth_replay import replay_file
from clsdp.experts.record import EpisodeRecorder
from clsdp.experts.solve import run_expert

TASK = "LiftBarrier"
SEEDS = (0, 1)
CAMERA_SIZE = 64
IMAGE_SIZE = 32


@dataclass(frozen=True)
class GeometryStore:
    """Paths of the tiny store and of the demo files it was built from."""

    store: Path
    """The zarr store built with `--geometry`."""
    demos: tuple[Path, ...]
    """The recorded rgb-only demo files (one per seed)."""
    depth_demos: tuple[Path, ...]
    """The same files with depth (`clsdp demos depth`)."""
    rgb_mismatch: float
    """The depth replay's largest fraction of re-rendered RGB values that differ from the recording."""


def record_demos(folder: Path, seeds: tuple[int, ...] = SEEDS, camera_size: int = CAMERA_SIZE) -> tuple[Path, ...]:
    """Record one expert demo per seed into `folder` (rgb, like `clsdp demos`); every seed must succeed."""
    env = make_env(TASK, obs_mode="rgb", global_camera=False, camera_size=(camera_size, camera_size))
    try:
        for seed in seeds:
            recorder = EpisodeRecorder(env, folder, demo_path(folder, seed).stem, f"tests, seed {seed}")
            result = run_expert(recorder, seed)
            assert result.success, f"the {TASK} expert failed on seed {seed}: {result.failure}"
            recorder.finish(keep=True)
    finally:
        env.close()
    return tuple(demo_path(folder, seed) for seed in seeds)


def make_geometry_store(folder: Path) -> GeometryStore:
    """Record, replay with depth and build (see the module docstring)."""
    demos = record_demos(folder / "demos")
    envs: dict = {}
    try:
        outcomes = [replay_file(envs, h5, folder / "demos_depth") for h5 in demos]
    finally:
        for env in envs.values():
            env.close()
    store = folder / f"{TASK}_geometry.zarr"
    depth_demos = tuple(Path(o.output) for o in outcomes)
    build_dataset(BuildConfig(demos=depth_demos, out=store, image_size=IMAGE_SIZE, val_ratio=0.5, geometry=True))
    return GeometryStore(store, demos, depth_demos, max(o.rgb_mismatch for o in outcomes))
