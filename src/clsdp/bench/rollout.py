"""`clsdp bench rollout`: evaluation ms per control step, rendering the cameras at every step vs only
at the steps a policy reads (what `clsdp eval` does), side by side in one process.

The team is one method's, untrained (its compute per chunk does not depend on the weights; a
trained team acts differently, so its episodes differ, not its cost per step). Each repeat runs
the same seed's episode prefix once per setting, alternating, so machine noise hits both alike;
the figure per setting is the median over repeats, and the speed-up the ratio of the two medians.
Both settings must give the same episode (`same_episode`), which is why skipping is allowed.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from pathlib import Path

import gymnasium as gym
import torch

from clsdp.bench.latency import untrained_policy
from clsdp.config import PRESETS, PresetName
from clsdp.envs.make import make_env
from clsdp.envs.registry import task_spec
from clsdp.evaluation.rollout import RolloutSettings, obs_mode_for, run_episode
from clsdp.methods import DEFAULT_METHOD, MethodName, get_method
from clsdp.methods.team import Team

SETTINGS = {"every step": True, "read steps only": False}
"""Setting name -> `RolloutSettings.render_every_step`."""


@dataclasses.dataclass
class RolloutBenchArgs:
    """Evaluation ms per step, cameras rendered at every step vs at the steps a policy reads."""

    task: str = "LiftBarrier"
    method: MethodName = DEFAULT_METHOD
    preset: PresetName = "cpu"
    camera_size: int = 128
    """Square head-camera resolution (the benchmark's evaluations use 128)."""
    steps: int = 36
    """Control steps per timed episode prefix (six re-plans at the presets' 6 executed actions)."""
    repeats: int = 3
    sampler: str = "ddim"
    sampler_steps: int = 10
    seed: int = 0
    out: Path | None = None
    """Also write the JSON here (atomically)."""
    json: bool = False
    """Print JSON only."""


class RenderCount(gym.Wrapper):
    """Counts the steps whose observation holds sensor data (rendered cameras)."""

    rendered = 0

    def step(self, action):
        out = self.env.step(action)
        self.rendered += "sensor_data" in out[0]
        return out


def untrained_team(method: str, preset: str, num_agents: int, sampler: str, sampler_steps: int) -> Team:
    """`method`'s deployed team for `num_agents` arms with random weights."""
    spec = get_method(method)
    cfg = PRESETS[preset]().with_dims(num_agents=num_agents)
    policies = [untrained_policy(spec, cfg, sampler, sampler_steps) for _ in range(1 if spec.centralized else num_agents)]
    return spec.make_team(policies, num_agents)


def bench_rollout(args: RolloutBenchArgs) -> dict:
    """{task, method, steps, repeats, median_ms_per_step: {setting: ms}, rendered_steps: {setting: n},
    speedup_read_steps_only, same_episode}."""
    torch.set_num_threads(1)  # as every evaluation worker
    spec = task_spec(args.task)
    team = untrained_team(args.method, args.preset, spec.num_agents, args.sampler, args.sampler_steps)
    env = RenderCount(make_env(spec.name, obs_mode=obs_mode_for(team), camera_size=(args.camera_size,) * 2,
                               global_camera=False))
    samples: dict[str, list[float]] = {name: [] for name in SETTINGS}
    results, rendered = {}, {}
    try:
        for _ in range(args.repeats):
            for name, every_step in SETTINGS.items():
                settings = RolloutSettings(task=spec.name, make_team=lambda: team, max_steps=args.steps,
                                           camera_hw=(args.camera_size,) * 2, render_every_step=every_step)
                env.rendered = 0
                start = time.perf_counter()
                results[name] = run_episode(env, team, settings, args.seed)
                samples[name].append(1000 * (time.perf_counter() - start) / args.steps)
                rendered[name] = env.rendered
    finally:
        env.close()
    medians = {name: statistics.median(v) for name, v in samples.items()}
    return {
        "task": spec.name, "method": args.method, "preset": args.preset, "camera_size": args.camera_size,
        "steps": args.steps, "repeats": args.repeats, "sampler": f"{args.sampler} {args.sampler_steps}",
        "median_ms_per_step": medians, "rendered_steps": rendered,
        "speedup_read_steps_only": medians["every step"] / medians["read steps only"],
        "same_episode": results["every step"] == results["read steps only"],
    }
