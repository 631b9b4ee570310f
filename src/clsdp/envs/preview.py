"""A short preview rollout of one task (`clsdp rollout`) that writes a video and every agent's camera.

The arms follow a deterministic joint-space sweep around their initial pose (no policy), which
is enough to check the scene, the cameras and the render profile. Writes, under `--out`:
``<task>_seed<seed>.mp4`` (all head cameras side by side) and ``<task>_seed<seed>_<camera>.png``
(the first frame of every head camera).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from tqdm import trange

from clsdp.constants import agent_uid
from clsdp.envs.base import camera_uids
from clsdp.envs.make import make_env
from clsdp.envs.registry import task_spec
from clsdp.envs.video import tile_cameras, write_image, write_video


@dataclasses.dataclass
class PreviewArgs:
    """Run a short scripted rollout and save its camera images."""

    task: str = "LiftBarrier"
    """Task name, e.g. LiftBarrier (see `clsdp tasks`)."""
    seed: int = 0
    steps: int = 60
    """Control steps (20 Hz)."""
    out: Path = Path("outputs/rollout")
    render_profile: str = "fast"
    camera_height: int = 240
    camera_width: int = 320


def sweep_action(init_qpos: np.ndarray, step: int, num_steps: int) -> np.ndarray:
    """Joint targets of a smooth sweep: shoulder and elbow swing by up to 0.3 rad, gripper cycles."""
    phase = np.sin(2 * np.pi * step / max(num_steps, 1))
    arm = init_qpos.copy()
    arm[0] += 0.3 * phase
    arm[3] += 0.2 * phase
    return np.concatenate([arm, [np.cos(2 * np.pi * step / max(num_steps, 1))]]).astype(np.float32)


def preview(args: PreviewArgs) -> dict[str, Path]:
    """Run the rollout; return the written files by kind (``video`` and one per camera)."""
    spec = task_spec(args.task)
    env = make_env(spec.name, obs_mode="rgb", render_profile=args.render_profile,
                   camera_size=(args.camera_height, args.camera_width))
    cameras = camera_uids(spec.num_agents)
    args.out.mkdir(parents=True, exist_ok=True)
    stem = f"{spec.name}_seed{args.seed}"
    written: dict[str, Path] = {}
    try:
        obs, _ = env.reset(seed=args.seed)
        for cam in cameras:
            written[cam] = args.out / f"{stem}_{cam}.png"
            write_image(written[cam], obs["sensor_data"][cam]["rgb"][0].cpu().numpy())
        mounts = env.unwrapped.ARM_MOUNTS
        frames = [tile_cameras(obs, cameras)]
        for step in trange(args.steps, desc=f"{spec.name} rollout"):
            action = {agent_uid(i): sweep_action(np.array(m.init_qpos), step, args.steps) for i, m in enumerate(mounts)}
            obs, *_ = env.step(action)
            frames.append(tile_cameras(obs, cameras))
    finally:
        env.close()
    written["video"] = args.out / f"{stem}.mp4"
    write_video(written["video"], frames)
    return written
