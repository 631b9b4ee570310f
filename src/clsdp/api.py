"""The Python API beside the CLI: build a task's env, load a trained or shipped team and step it in
one's own loop, train a method and evaluate it (docs/usage/python.md).

    from clsdp import eval_seeds, load_team, make_env

    team = load_team("pretrained/LiftBarrier_clsdp")
    env = make_env("LiftBarrier", camera_size=team.camera_hw, instruction_split="heldout")
    seed = eval_seeds(1)[0]
    obs, info = env.reset(seed=seed)
    team.reset(env, seed)
    obs, reward, terminated, truncated, info = env.step(team.act(obs))  # and so on, to the episode's end

Every name is a thin layer over the library function the CLI runs: `make_env` is
`clsdp.envs.make.make_env`, `DeployedTeam` steps a team through the evaluation's own
`clsdp.evaluation.rollout.TeamInEnv` (each decentralized policy reads only its agent's camera,
joints and the instruction, with the evaluation's image resize, action chunks and noise seeds),
`train` is `clsdp train` (`run_training`) over a method's stages and `evaluate` is `clsdp eval`
(`run_evaluation`). Reads run folders and datasets; `train` and `evaluate` write what their
commands write.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from clsdp.constants import agent_camera
from clsdp.envs.make import make_env
from clsdp.envs.registry import task_spec
from clsdp.evaluation.evaluate import EvalArgs, run_evaluation
from clsdp.evaluation.results import EvalResults
from clsdp.evaluation.rollout import TeamInEnv, obs_mode_for
from clsdp.methods import DeploySettings, MethodName, get_method
from clsdp.methods.team import Team
from clsdp.models.action_expert import LatentFrom
from clsdp.runs.team_loader import (
    TeamLoader,
    refuse_other_camera,
    refuse_other_task,
    trained_camera_hw,
    trained_task,
)
from clsdp.seeds import eval_seeds
from clsdp.training.train import TrainJob, run_training

__all__ = ["DeployedTeam", "eval_seeds", "evaluate", "load_team", "make_env", "train"]

PathLike = str | os.PathLike[str]


class DeployedTeam:
    """A trained team, loaded from its run folder, to step in one's own loop over one env
    (`num_envs=1`): `reset(env, seed)` at each episode, then `act(obs)` at every step.

    Attributes: `path` (the run folder), `method` (its registered name), `num_agents`, `task`
    (the task it was trained on; None when its run does not record it), `camera_hw` (the
    (height, width) of the demo cameras it was trained on, the env's cameras must match; None
    when unrecorded), `obs_mode` (the env obs mode its policies need) and `team` (the
    `clsdp.methods.team.Team` that evaluation drives).
    """

    def __init__(self, loader: TeamLoader) -> None:
        self.path = Path(loader.run_dir)
        self.method = loader.method
        self.num_agents = loader.num_agents
        self.team: Team = loader()
        recorded = trained_task(self.path, loader.spec, self.num_agents)
        self.task: str | None = None if recorded is None else task_spec(recorded).name
        self.camera_hw: tuple[int, int] | None = trained_camera_hw(self.path, loader.spec, self.num_agents)
        self.obs_mode: str = obs_mode_for(self.team)
        self._acting: TeamInEnv | None = None

    def reset(self, env: gym.Env, seed: int) -> None:
        """Start an episode in `env` (call it after `env.reset(seed=seed)`): empty every policy's
        observation history and action queue, and seed each agent's diffusion noise by (seed,
        agent) as `clsdp eval` does, so the episode is the one evaluation runs on that seed (for a
        reused env, reset it with `options={"reconfigure": True}` as evaluation does).

        Refuses an env of another task, with other head-camera sizes than the demos', without the
        depth the policies read, or with more than one parallel env.
        """
        base = env.unwrapped
        if base.num_envs != 1:
            raise ValueError(f"env has num_envs={base.num_envs}: a team acts in one env (make_env(..., num_envs=1))")
        if self.task is not None:
            refuse_other_task(self.task, base.TASK_NAME, f"env {base.TASK_NAME}: the policies of {self.path}")
        camera = base.scene.sensors[agent_camera(0)].config
        refuse_other_camera(self.camera_hw, (camera.height, camera.width), self.path,
                            f"env camera {camera.height}x{camera.width} (make_env(..., camera_size=team.camera_hw))")
        if self.obs_mode != "rgb" and base.obs_mode != self.obs_mode:
            raise ValueError(f"env obs_mode {base.obs_mode!r}: the policies of {self.path} read depth, "
                             f"create it with make_env(..., obs_mode={self.obs_mode!r})")
        self._acting = TeamInEnv(self.team, env)
        self._acting.reset(seed)

    def act(self, obs: dict) -> dict[str, np.ndarray]:
        """The env's observation, straight from `env.reset` or `env.step`, -> its joint action
        {"panda-<i>": (8,) float32 array} (7 joint targets and the gripper of each agent).

        Each policy reads only what evaluation hands it (a decentralized one: its own agent's
        head camera resized to its image size, own joints and the instruction); a policy plans an
        action chunk when its queue runs out and executes it step by step in between.
        """
        if self._acting is None:
            raise RuntimeError("call team.reset(env, seed) before team.act(obs): it binds the env and seeds the noise")
        return self._acting.act(obs)


def load_team(path: PathLike, *, sampler: str | None = None, num_inference_steps: int | None = None,
              latent_from: LatentFrom = "sample") -> DeployedTeam:
    """Load the deployed policies of a run folder (`clsdp train --out`, or a shipped team such as
    `pretrained/LiftBarrier_clsdp` from `clsdp export`) with the method and team size their
    checkpoints record.

    Args:
        sampler: `ddpm` or `ddim` (default: each checkpoint's own, as `clsdp eval --sampler`).
        num_inference_steps: reverse-diffusion steps (default: the checkpoint's own).
        latent_from: CLS-DP's z: sampled from each agent's prior (the method), its mean, or zero.

    Raises FileNotFoundError naming `path` when it holds no trained run.
    """
    return DeployedTeam(TeamLoader.from_run(Path(path), DeploySettings(sampler, num_inference_steps, latent_from)))


def train(method: MethodName, dataset: PathLike | None, out: PathLike, *, stages: Sequence[str] | None = None,
          **options: Any) -> list[dict]:
    """Train every stage of `method` in order (or those in `stages`) on `dataset` (a folder from
    `clsdp data build`) into the run root `out`, as `clsdp train <stage>` does for each; returns
    one summary per trained policy (also each run's summary.json).

    `options` are the other `clsdp.training.train.TrainJob` fields, applied to every stage:
    preset ("cpu" by default), steps, batch_size, lr, resume, overwrite, override, agent, ...;
    `dataset=None` with `synthetic=True` trains on tiny synthetic data (smoke runs).
    """
    spec = get_method(method)
    summaries: list[dict] = []
    for stage in stages or spec.stages:
        job = TrainJob(stage=stage, method=spec.name, dataset=None if dataset is None else Path(dataset), out=Path(out),
                       **options)
        summaries += run_training(job)
    return summaries


def evaluate(path: PathLike, *, task: str | None = None, episodes: int = 100, workers: int = 1,
             out: PathLike | None = None, **options: Any) -> tuple[Path, EvalResults]:
    """Evaluate the team of a run folder on the held-out evaluation seeds as `clsdp eval` does and
    write its results file; returns (results path, results).

    The method, the task (unless `task` is given) and the camera size are the ones the run
    records. `out` defaults to results/<task>_<method>.json; `options` are the other
    `clsdp.evaluation.evaluate.EvalArgs` fields (seed_split, sampler, num_inference_steps,
    max_steps, video_episodes, overwrite, camera_height, camera_width, ...).
    """
    loader = TeamLoader.from_run(Path(path))
    task = task or trained_task(loader.run_dir, loader.spec, loader.num_agents)
    if task is None:
        raise ValueError(f"{path}: its checkpoints record no task; give evaluate(..., task=...)")
    hw = trained_camera_hw(loader.run_dir, loader.spec, loader.num_agents)
    cameras = {} if hw is None else {"camera_height": hw[0], "camera_width": hw[1]}
    args = EvalArgs(task=task, checkpoint=loader.run_dir, method=loader.method, episodes=episodes, workers=workers,
                    out=None if out is None else Path(out), **{**cameras, **options})
    return run_evaluation(args)
