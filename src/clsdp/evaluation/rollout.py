"""Roll a team of policies out on fixed evaluation seeds, across worker processes.

Each episode: reset with its seed, reset the team, then at every control step the team acts
(a policy re-plans once its executed actions run out) and success is checked. `success_once`
is success at any step (RoboFactory's metric); an episode ends at the task's max_episode_steps
or `hold_after_success` steps after the first success, and `success_at_end` is success at that
last step. Every boolean condition the task's `evaluate()` reports (success, RoboFactory's
`success_original`, sub-conditions such as grasped or lifted) is tracked: `first_steps` holds the
first step at which each held, so a failed episode still says how far the team got. Diffusion noise comes from one generator per agent seeded by (seed, agent), and each
worker runs one thread, so results depend only on the seeds, not on the worker count.
"""

from __future__ import annotations

import multiprocessing as mp
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from tqdm import tqdm

from clsdp.atomic import atomic_output
from clsdp.envs.base import camera_uids
from clsdp.envs.registry import task_spec

TeamFactory = Callable[[], "Team"]  # noqa: F821  (clsdp.evaluation.team.Team)


@dataclass(frozen=True)
class RolloutSettings:
    """Everything an evaluation worker needs to build its env and team."""

    task: str
    team_factory: TeamFactory
    """Picklable zero-argument callable that builds the team (inside each worker)."""
    camera_hw: tuple[int, int] = (240, 320)
    instruction_split: str = "heldout"
    render_profile: str = "fast"
    hold_after_success: int = 20
    max_steps: int | None = None
    """Override the task's max_episode_steps (e.g. for quick smoke runs)."""
    video_dir: Path | None = None
    video_seeds: tuple[int, ...] = ()


@dataclass(frozen=True)
class EpisodeResult:
    seed: int
    instruction: str
    success_once: bool
    success_at_end: bool
    length: int
    success_original_once: bool
    first_steps: dict[str, int]


_WORKER: dict = {}
"""The env and team of one evaluation worker process (built once by `_init_worker`)."""


def _init_worker(settings: RolloutSettings) -> None:
    from clsdp.envs.make import make_env

    torch.set_num_threads(1)
    _WORKER["env"] = make_env(settings.task, obs_mode="rgb", camera_size=settings.camera_hw,
                              instruction_split=settings.instruction_split, render_profile=settings.render_profile)
    _WORKER["team"] = settings.team_factory()
    _WORKER["settings"] = settings


def agent_generators(seed: int, num_agents: int) -> list[torch.Generator]:
    """One torch generator per agent, seeded by (episode seed, agent index)."""
    return [torch.Generator().manual_seed(seed * 16 + i) for i in range(num_agents)]


def run_episode(env, team, settings: RolloutSettings, seed: int) -> EpisodeResult:
    """One evaluation episode on an existing env and team."""
    obs, _ = env.reset(seed=seed)
    team.reset()
    generators = agent_generators(seed, team.num_agents)
    limit = settings.max_steps or task_spec(settings.task).max_episode_steps
    record = settings.video_dir is not None and seed in settings.video_seeds
    cameras = camera_uids(team.num_agents)
    frames = [_tile(obs, cameras)] if record else []
    first_steps: dict[str, int] = {}
    success, steps = False, 0
    while steps < limit:
        obs, _, _, _, info = env.step(team.act(env, obs, generators))
        steps += 1
        success = bool(info["success"][0])
        if record:
            frames.append(_tile(obs, cameras))
        for name, held in condition_flags(info).items():
            if held:
                first_steps.setdefault(name, steps)
        if "success" in first_steps and steps - first_steps["success"] >= settings.hold_after_success:
            break
    if record:
        _write_video(settings.video_dir / f"{task_spec(settings.task).name}_seed{seed}.mp4", frames)
    return EpisodeResult(seed, env.unwrapped.instructions[0], "success" in first_steps, success, steps,
                         "success_original" in first_steps, first_steps)


def condition_flags(info: dict) -> dict[str, bool]:
    """The task's boolean conditions of env 0 from a step's info (ManiSkill puts `evaluate()` there)."""
    return {k: bool(v[0]) for k, v in info.items()
            if isinstance(v, torch.Tensor) and v.dtype == torch.bool and v.ndim == 1 and k != "fail"}


def _tile(obs: dict, cameras: list[str]) -> np.ndarray:
    return np.concatenate([obs["sensor_data"][c]["rgb"][0].cpu().numpy() for c in cameras], axis=1)


def _write_video(path: Path, frames: list[np.ndarray]) -> None:
    import imageio.v2 as imageio

    with atomic_output(path) as tmp:
        imageio.mimwrite(tmp, frames, fps=20, macro_block_size=1)


def _worker_episode(seed: int) -> EpisodeResult:
    return run_episode(_WORKER["env"], _WORKER["team"], _WORKER["settings"], seed)


def evaluate(settings: RolloutSettings, seeds: list[int], workers: int = 1) -> list[EpisodeResult]:
    """Run every seed (in `workers` spawned processes); results sorted by seed."""
    if workers <= 0:
        raise ValueError(f"workers must be positive, got {workers}")
    results = []
    with mp.get_context("spawn").Pool(workers, initializer=_init_worker, initargs=(settings,)) as pool:
        for result in tqdm(pool.imap_unordered(_worker_episode, seeds), total=len(seeds), desc=f"eval {settings.task}"):
            results.append(result)
    return sorted(results, key=lambda r: r.seed)
