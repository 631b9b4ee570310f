"""One picture of the same scene with stock and fast Panda meshes.

Renders every head camera of one task at one seed with both render profiles and stacks them
(top row stock, bottom row fast), with the visual triangle counts in the file's log line.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from clsdp.envs.base import camera_uids
from clsdp.envs.make import make_env
from clsdp.envs.registry import task_spec
from clsdp.envs.video import tile_cameras, write_image


@dataclasses.dataclass
class CompareArgs:
    """Write a stock-vs-fast picture of one scene."""

    task: str = "LiftBarrier"
    seed: int = 0
    out: Path = Path("docs/render_profiles.png")
    camera_height: int = 240
    camera_width: int = 320


def compare_profiles(args: CompareArgs) -> Path:
    """Render both profiles (rows: stock, fast) and write `args.out`."""
    spec = task_spec(args.task)
    rows = []
    for profile in ("stock", "fast"):
        env = make_env(spec.name, obs_mode="rgb", render_profile=profile, camera_size=(args.camera_height, args.camera_width))
        obs, _ = env.reset(seed=args.seed)
        rows.append(tile_cameras(obs, camera_uids(spec.num_agents)))
        env.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_image(args.out, np.concatenate(rows, axis=0))
    return args.out
