"""`clsdp bench env`: per-step cost of a task with all head cameras, fast vs stock render profile.

Both envs live in one process and are stepped in alternating blocks, so machine noise hits both
profiles alike; the reported figure is the median over blocks of the mean ms per step, and the
speed-up is the ratio of the two medians.
"""

from __future__ import annotations

import dataclasses
import statistics
import time

import numpy as np

from clsdp.constants import agent_uid
from clsdp.envs.make import make_env
from clsdp.envs.registry import task_spec
from clsdp.envs.render_profile import RENDER_PROFILES


@dataclasses.dataclass
class EnvBenchArgs:
    """Benchmark env stepping with rgb observations of every head camera."""

    task: str = "LiftBarrier"
    camera_size: int = 128
    """Square head-camera resolution."""
    blocks: int = 6
    """Alternating measurement blocks per profile."""
    steps_per_block: int = 10
    seed: int = 0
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
    """Measure both profiles; return {task, camera_size, cameras, profiles: {name: ms}, speedup}."""
    spec = task_spec(args.task)
    envs = {p: make_env(spec.name, obs_mode="rgb", render_profile=p, camera_size=(args.camera_size,) * 2) for p in RENDER_PROFILES}
    try:
        actions = {}
        for profile, env in envs.items():
            env.reset(seed=args.seed)
            actions[profile] = _hold_action(env)
            _time_block(env, actions[profile], 2)  # warm-up
        samples: dict[str, list[float]] = {p: [] for p in envs}
        for _ in range(args.blocks):
            for profile, env in envs.items():
                samples[profile].append(_time_block(env, actions[profile], args.steps_per_block))
    finally:
        for env in envs.values():
            env.close()
    medians = {p: statistics.median(v) for p, v in samples.items()}
    return {
        "task": spec.name,
        "camera_size": args.camera_size,
        "cameras": spec.num_agents + 1,
        "steps": args.blocks * args.steps_per_block,
        "median_ms_per_step": medians,
        "speedup_fast_vs_stock": medians["stock"] / medians["fast"],
    }
