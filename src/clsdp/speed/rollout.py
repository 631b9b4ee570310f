"""`clsdp bench rollout`: evaluation ms per control step, rendering the cameras at every step vs only
at the steps a policy reads (what `clsdp eval` does), side by side in one process.

The team is one method's, untrained (its compute per chunk does not depend on the weights; a
trained team acts differently, so its episodes differ, not its cost per step). Each repeat runs
the same seed's episode prefix once per setting, alternating, so machine noise hits both alike;
the figure per setting is the median over repeats, and the speed-up the ratio of the two medians.
Both settings must give the same episode (`same_episode`), which is why skipping is allowed.

`phase_ms_per_step` splits the "read steps only" setting (what `clsdp eval` runs) into the team's
`act` (the policies, a chunk every few steps), the episode's reset (spread over its steps; an
evaluation episode is up to the task's horizon long, this prefix `steps`), ManiSkill's physics
(`_step_action`), its success checks (`get_info`, which calls the task's `evaluate()`), the
observation (`get_obs`: the camera renders where they are taken), the reward and the rest (the
wrappers and the loop's own bookkeeping), summed over the repeats.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch

from clsdp.config import PRESETS, PresetName
from clsdp.envs.make import make_env
from clsdp.envs.registry import task_spec
from clsdp.evaluation.rollout import RolloutSettings, obs_mode_for, run_episode
from clsdp.methods import DEFAULT_METHOD, MethodName, get_method
from clsdp.methods.team import Team
from clsdp.speed.latency import untrained_policy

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


PHASES = {"policy": None, "reset": "reset", "physics": "_step_action", "success checks": "get_info",
          "observation": "get_obs", "reward": "get_reward"}
"""Phase -> the method of the unwrapped env it times (the policy: the team's `act`)."""


@contextmanager
def phase_clock(env: gym.Env, team: Team) -> Iterator[dict[str, float]]:
    """Seconds spent in each of `PHASES` while the block runs (the instances' methods are wrapped, then
    restored); a phase called inside another (the reset's own observation) counts as the outer one."""
    seconds = dict.fromkeys(PHASES, 0.0)
    owners = {phase: env.unwrapped if name else team for phase, name in PHASES.items()}
    running: list[str] = []

    def timed(phase: str, method: Callable[..., Any]) -> Callable[..., Any]:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            if running:
                return method(*args, **kwargs)
            running.append(phase)
            start = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                seconds[phase] += time.perf_counter() - start
                running.pop()
        return wrapper

    for phase, name in PHASES.items():
        setattr(owners[phase], name or "act", timed(phase, getattr(owners[phase], name or "act")))
    try:
        yield seconds
    finally:
        for phase, name in PHASES.items():
            delattr(owners[phase], name or "act")


def untrained_team(method: str, preset: str, num_agents: int, sampler: str, sampler_steps: int) -> Team:
    """`method`'s deployed team for `num_agents` arms with random weights."""
    spec = get_method(method)
    cfg = PRESETS[preset]().with_dims(num_agents=num_agents)
    policies = [untrained_policy(spec, cfg, sampler, sampler_steps) for _ in range(1 if spec.centralized else num_agents)]
    return spec.make_team(policies, num_agents)


@contextmanager
def _no_clock() -> Iterator[dict[str, float]]:
    yield {}


def bench_rollout(args: RolloutBenchArgs) -> dict:
    """{task, method, steps, repeats, median_ms_per_step: {setting: ms}, rendered_steps: {setting: n},
    speedup_read_steps_only, phase_ms_per_step: {phase: ms}, same_episode}."""
    torch.set_num_threads(1)  # as every evaluation worker
    spec = task_spec(args.task)
    team = untrained_team(args.method, args.preset, spec.num_agents, args.sampler, args.sampler_steps)
    env = RenderCount(make_env(spec.name, obs_mode=obs_mode_for(team), camera_size=(args.camera_size,) * 2,
                               global_camera=False))
    samples: dict[str, list[float]] = {name: [] for name in SETTINGS}
    results, rendered = {}, {}
    phase_s, timed_s = dict.fromkeys(PHASES, 0.0), 0.0
    try:
        for _ in range(args.repeats):
            for name, every_step in SETTINGS.items():
                settings = RolloutSettings(task=spec.name, make_team=lambda: team, max_steps=args.steps,
                                           camera_hw=(args.camera_size,) * 2, render_every_step=every_step)
                env.rendered = 0
                with phase_clock(env, team) if not every_step else _no_clock() as phases:
                    start = time.perf_counter()
                    results[name] = run_episode(env, team, settings, args.seed)
                    elapsed = time.perf_counter() - start
                samples[name].append(1000 * elapsed / args.steps)
                rendered[name] = env.rendered
                if not every_step:
                    timed_s += elapsed
                    phase_s = {p: phase_s[p] + phases[p] for p in PHASES}
    finally:
        env.close()
    medians = {name: statistics.median(v) for name, v in samples.items()}
    per_step = 1000 / (args.steps * args.repeats)
    phase_ms = {**{p: per_step * v for p, v in phase_s.items()}, "rest": per_step * (timed_s - sum(phase_s.values()))}
    return {
        "task": spec.name, "method": args.method, "preset": args.preset, "camera_size": args.camera_size,
        "steps": args.steps, "repeats": args.repeats, "sampler": f"{args.sampler} {args.sampler_steps}",
        "median_ms_per_step": medians, "rendered_steps": rendered,
        "speedup_read_steps_only": medians["every step"] / medians["read steps only"],
        "phase_ms_per_step": phase_ms,
        "same_episode": results["every step"] == results["read steps only"],
    }
