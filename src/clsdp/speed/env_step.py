"""`clsdp bench env`: per-step cost of a task's env: fast vs stock render profile, all head cameras
vs the agents' cameras only (what evaluation renders).

The envs live in one process and are stepped in alternating blocks, so machine noise hits them
alike; the reported figure is the median over blocks of the mean ms per step, and each speed-up
is the ratio of two medians.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from pathlib import Path

import numpy as np

from clsdp.constants import agent_uid
from clsdp.envs.make import make_env
from clsdp.envs.registry import task_spec

SETUPS: dict[str, tuple[str, bool]] = {
    "fast": ("fast", True),
    "stock": ("stock", True),
    "fast, agents' cameras": ("fast", False),
}
"""Setup name -> (render profile, global camera rendered)."""


@dataclasses.dataclass
class EnvBenchArgs:
    """Benchmark env stepping with rgb observations of the head cameras."""

    task: str = "LiftBarrier"
    camera_size: int = 128
    """Square head-camera resolution."""
    blocks: int = 6
    """Alternating measurement blocks per setup."""
    steps_per_block: int = 10
    seed: int = 0
    out: Path | None = None
    """Also write the JSON here (atomically)."""
    json: bool = False
    """Print JSON only."""


def _hold_action(env) -> dict[str, np.ndarray]:
    mounts = env.unwrapped.ARM_MOUNTS
    return {agent_uid(i): np.array([*m.init_qpos, 1.0], dtype=np.float32) for i, m in enumerate(mounts)}


def _time_block(env, action: dict, steps: int) -> float:
    start = time.perf_counter()
    for _ in range(steps):
        env.step(action)
    return 1000 * (time.perf_counter() - start) / steps


def bench_env(args: EnvBenchArgs) -> dict:
    """Measure every setup; return {task, camera_size, cameras, steps, median_ms_per_step: {setup: ms},
    speedup_fast_vs_stock, speedup_agent_cameras_vs_all}."""
    spec = task_spec(args.task)
    envs = {name: make_env(spec.name, obs_mode="rgb", render_profile=profile, global_camera=global_camera,
                           camera_size=(args.camera_size,) * 2)
            for name, (profile, global_camera) in SETUPS.items()}
    try:
        actions = {}
        for name, env in envs.items():
            env.reset(seed=args.seed)
            actions[name] = _hold_action(env)
            _time_block(env, actions[name], 2)  # warm-up
        samples: dict[str, list[float]] = {name: [] for name in envs}
        for _ in range(args.blocks):
            for name, env in envs.items():
                samples[name].append(_time_block(env, actions[name], args.steps_per_block))
    finally:
        for env in envs.values():
            env.close()
    medians = {name: statistics.median(v) for name, v in samples.items()}
    return {
        "task": spec.name,
        "camera_size": args.camera_size,
        "cameras": spec.num_agents + 1,
        "steps": args.blocks * args.steps_per_block,
        "median_ms_per_step": medians,
        "speedup_fast_vs_stock": medians["stock"] / medians["fast"],
        "speedup_agent_cameras_vs_all": medians["fast"] / medians["fast, agents' cameras"],
    }
