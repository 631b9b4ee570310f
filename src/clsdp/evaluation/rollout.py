"""Roll a team of policies out on fixed evaluation seeds, across worker processes.

Each episode: reset with its seed, reset the team, then at every control step the team acts
(a policy re-plans once its executed actions run out) and success is checked; `TeamInEnv` is
that team reset and that step, from the env's observation to its joint action, which
`clsdp.api` drives in a user's own loop too. `success_once` is success at any step
(RoboFactory's metric); an episode ends at the task's max_episode_steps
or `hold_after_success` steps after the first success, and `success_at_end` is success at that
last step. Every boolean condition the task's `evaluate()` reports (success, RoboFactory's
`success_original`, sub-conditions such as grasped or lifted) is tracked: `first_steps` holds the
first step at which each held, so a failed episode still says how far the team got, beside
`<agent>_still_to_end` for an arm that stood still for the episode's last 50 steps or more
(`clsdp.evaluation.stillness`); a task that
reports no `success_original` is refused at reset rather than read as 0 %. Each
episode starts from a rebuilt scene (`reset_episode`: a reused PhysX scene remembers earlier
episodes' contacts), diffusion noise comes from one generator per agent seeded by (seed, agent),
and each worker runs one thread, so results depend only on the seeds, not on the worker count
or on which episodes a worker ran before. A `Perturbation` (`clsdp eval --perturb`) wraps the
team so that one agent's camera or actions fail. Each
worker builds its team first and renders depth only for a team that reads geometry keys. It
renders only the agents' head cameras, all a policy reads, and only at the steps a policy reads:
those that enter the window of a re-plan (`Team.reads_next_observation`; with history L and
re-plans every n steps, L of every n), the others are stepped without sensor data. An episode
that makes a video renders every step, on a second env, built when first needed, that adds the
global camera to the video's tiles. Neither the global camera nor the skipped renders change the
physics or the agents' images, so every setting gives the same episode.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from clsdp.envs.base import camera_uids
from clsdp.envs.episode import reset_episode
from clsdp.envs.make import DEPTH_OBS_MODE
from clsdp.envs.registry import task_spec
from clsdp.envs.render_profile import RENDER_PROFILES
from clsdp.envs.video import tile_cameras, write_video
from clsdp.evaluation.perturbations import Perturbation, PerturbedTeam
from clsdp.evaluation.stillness import StillnessTracker
from clsdp.methods.team import Team
from clsdp.workers import run_in_workers


@dataclass(frozen=True)
class RolloutSettings:
    """Everything an evaluation worker needs to build its env and team."""

    task: str
    make_team: Callable[[], Team]
    """Picklable zero-argument callable that builds the team (inside each worker), e.g. a `TeamLoader`."""
    camera_hw: tuple[int, int] = (240, 320)
    instruction_split: str = "heldout"
    render_profile: str = "fast"
    hold_after_success: int = 20
    max_steps: int | None = None
    """Override the task's max_episode_steps (e.g. for quick smoke runs)."""
    video_dir: Path | None = None
    video_seeds: tuple[int, ...] = ()
    render_every_step: bool = False
    """Render the cameras at every step, also those no policy reads (the same episodes, slower:
    `clsdp bench rollout` compares the two)."""
    perturbation: Perturbation | None = None
    """One agent's fault applied to the team (`clsdp.evaluation.perturbations`); None: none."""

    def __post_init__(self) -> None:
        """Refuse a bad camera size or render profile here, before any worker builds an env."""
        if len(self.camera_hw) != 2 or min(self.camera_hw) < 1:
            raise ValueError(f"camera_hw must be two sizes >= 1 (height, width), got {self.camera_hw}")
        if self.render_profile not in RENDER_PROFILES:
            raise ValueError(f"render_profile must be one of {RENDER_PROFILES}, got {self.render_profile!r}")


@dataclass(frozen=True)
class EpisodeResult:
    seed: int
    instruction: str
    success_once: bool
    success_at_end: bool
    length: int
    success_original_once: bool
    first_steps: dict[str, int]


def obs_mode_for(team: Team) -> str:
    """The env's obs mode for `team`: `rgb+depth` when a policy reads a geometry key, else `rgb`
    (so the runs without one render exactly as before)."""
    return DEPTH_OBS_MODE if team.needs_depth else "rgb"


@dataclass
class EvalWorker:
    """A worker's team and its envs, each built once: `env` with the agents' head cameras only, and
    the one for video episodes, with the global camera too, when an episode first asks for it."""

    settings: RolloutSettings
    team: Team
    env: gym.Env = field(init=False)
    _video_env: gym.Env | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        self.env = self._make_env(global_camera=False)

    def env_for(self, seed: int) -> gym.Env:
        """The env to run `seed` on: the video env when the episode is recorded."""
        if not is_recorded(self.settings, seed):
            return self.env
        if self._video_env is None:
            self._video_env = self._make_env(global_camera=True)
        return self._video_env

    def _make_env(self, global_camera: bool) -> gym.Env:
        from clsdp.envs.make import make_env

        s = self.settings
        return make_env(s.task, obs_mode=obs_mode_for(self.team), camera_size=s.camera_hw, global_camera=global_camera,
                        instruction_split=s.instruction_split, render_profile=s.render_profile)


def is_recorded(settings: RolloutSettings, seed: int) -> bool:
    """Whether episode `seed` makes a video."""
    return settings.video_dir is not None and seed in settings.video_seeds


def _start_worker(settings: RolloutSettings) -> EvalWorker:
    """A worker's team, then its env in the obs mode the team needs; one torch thread, so results do
    not depend on the worker count."""
    torch.set_num_threads(1)
    team = settings.make_team()
    if settings.perturbation is not None:
        team = PerturbedTeam(team, settings.perturbation)
    return EvalWorker(settings, team)


def agent_generators(seed: int, num_agents: int) -> list[torch.Generator]:
    """One torch generator per agent, seeded by (episode seed, agent index)."""
    return [torch.Generator().manual_seed(seed * 16 + i) for i in range(num_agents)]


@dataclass
class TeamInEnv:
    """A team acting in one env, episode by episode: the evaluation's reset and step of the team,
    shared by `run_episode` and `clsdp.api.DeployedTeam`."""

    team: Team
    env: gym.Env
    generators: list[torch.Generator] = field(default_factory=list, init=False)

    def reset(self, seed: int) -> None:
        """Start episode `seed`: empty every policy's history and action queue, and seed its diffusion
        noise by (seed, agent) (`agent_generators`)."""
        self.team.reset()
        self.generators = agent_generators(seed, self.team.num_agents)

    def act(self, obs: dict | None) -> dict[str, np.ndarray]:
        """The env's observation (from `env.reset` / `env.step`; None: a step no policy reads) ->
        {panda-i: (8,) action}, each decentralized policy reading only its agent's local view."""
        return self.team.act(self.env, obs, self.generators)


def run_episode(env, team, settings: RolloutSettings, seed: int) -> EpisodeResult:
    """One evaluation episode on an existing env and team."""
    obs, info = reset_episode(env, seed)
    require_success_checks(info, settings.task)  # ManiSkill's reset info holds evaluate()'s keys
    acting = TeamInEnv(team, env)
    acting.reset(seed)
    limit = settings.max_steps or task_spec(settings.task).max_episode_steps
    record = is_recorded(settings, seed)
    cameras = camera_uids(team.num_agents, env.unwrapped.global_camera) if record else []
    frames = [tile_cameras(obs, cameras)] if record else []
    first_steps: dict[str, int] = {}
    success, steps = False, 0
    observed = True
    stillness = StillnessTracker(arm_qpos(env))
    while steps < limit:
        action = acting.act(obs if observed else None)
        observed = record or settings.render_every_step or team.reads_next_observation()
        if not observed:
            env.unwrapped.skip_sensor_data_once()
        obs, _, _, _, info = env.step(action)
        steps += 1
        success = bool(info["success"][0])
        if record:
            frames.append(tile_cameras(obs, cameras))
        for name, held in condition_flags(info).items():
            if held:
                first_steps.setdefault(name, steps)
        stillness.update(steps, arm_qpos(env))
        if "success" in first_steps and steps - first_steps["success"] >= settings.hold_after_success:
            break
    first_steps.update(stillness.conditions(steps))
    if record:
        write_video(settings.video_dir / f"{task_spec(settings.task).name}_seed{seed}.mp4", frames)
    return EpisodeResult(seed, env.unwrapped.instructions[0], "success" in first_steps, success, steps,
                         "success_original" in first_steps, first_steps)


REQUIRED_CHECKS: tuple[str, ...] = ("success", "success_original")
"""The checks every task's `evaluate()` reports: ours and RoboFactory's original (docs/tasks.md)."""


def require_success_checks(info: dict, task: str) -> None:
    """Refuse a task whose step info lacks one of `REQUIRED_CHECKS`, which would otherwise read as 0 %."""
    missing = [k for k in REQUIRED_CHECKS if k not in info]
    if missing:
        raise ValueError(f"task {task}: its evaluate() reports no {', '.join(missing)}; every task must report "
                         f"{' and '.join(REQUIRED_CHECKS)} (docs/tasks.md)")


def arm_qpos(env: gym.Env) -> list[np.ndarray]:
    """Every agent's measured joint positions in env 0."""
    return [a.robot.get_qpos()[0].cpu().numpy() for a in env.unwrapped.agent.agents]


def condition_flags(info: dict) -> dict[str, bool]:
    """The task's boolean conditions of env 0 from a step's info (ManiSkill puts `evaluate()` there)."""
    return {k: bool(v[0]) for k, v in info.items()
            if isinstance(v, torch.Tensor) and v.dtype == torch.bool and v.ndim == 1 and k != "fail"}


def _worker_episode(worker: EvalWorker, seed: int) -> EpisodeResult:
    """One episode on a worker's env for it and its team."""
    return run_episode(worker.env_for(seed), worker.team, worker.settings, seed)


def evaluate(settings: RolloutSettings, seeds: list[int], workers: int = 1,
             on_result: Callable[[EpisodeResult], None] | None = None) -> list[EpisodeResult]:
    """Run every seed (in `workers` spawned processes); results sorted by seed. `on_result` is called
    with each episode as it finishes (e.g. to journal it).

    Raises `clsdp.workers.WorkerStartError` if a worker cannot build its env or team.
    """
    results = []
    for result in run_in_workers(_start_worker, (settings,), _worker_episode, seeds, workers,
                                 desc=f"eval {settings.task}"):
        if on_result is not None:
            on_result(result)
        results.append(result)
    return sorted(results, key=lambda r: r.seed)
