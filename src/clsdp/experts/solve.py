"""Run a task's scripted expert on one seed: `run_expert(env, seed) -> ExpertResult`."""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass

import gymnasium as gym
import torch

from clsdp.envs.episode import reset_episode
from clsdp.envs.registry import task_spec
from clsdp.experts.executor import MultiArmExecutor, PlanningError

SOLUTION_MODULES: dict[str, str] = {
    "LiftBarrier": "clsdp.experts.solutions.lift_barrier",
    "PlaceFood": "clsdp.experts.solutions.place_food",
    "TwoRobotsStackCube": "clsdp.experts.solutions.stack_cubes",
    "CameraAlignment": "clsdp.experts.solutions.camera_alignment",
    "ThreeRobotsStackCube": "clsdp.experts.solutions.stack_cubes",
    "TakePhoto": "clsdp.experts.solutions.take_photo",
}


@dataclass(frozen=True)
class ExpertResult:
    """Outcome of one expert episode."""

    seed: int
    success: bool
    """Success at the final step of the solution."""
    success_once: bool
    steps: int
    seconds: float
    failure: str = ""
    """Why it failed: the phase that could not be planned, or the unmet success conditions."""


def unmet_conditions(info: dict) -> list[str]:
    """Names of the boolean sub-conditions in an `evaluate()` dict that are False (first env)."""
    return [k for k, v in info.items() if isinstance(v, torch.Tensor) and v.dtype == torch.bool
            and k not in ("success", "fail") and not bool(v[0])]


def run_expert(env: gym.Env, seed: int) -> ExpertResult:
    """Reset `env` with `seed` and run its task's solution to the end."""
    name = env.unwrapped.TASK_NAME
    solve = importlib.import_module(SOLUTION_MODULES[task_spec(name).name]).solve
    start = time.perf_counter()
    reset_episode(env, seed)
    executor = MultiArmExecutor(env)
    failure = ""
    try:
        solve(executor)
    except PlanningError as error:
        failure = str(error)
    if not failure and not executor.success:
        failure = "unmet: " + ", ".join(unmet_conditions(executor.last_info))
    return ExpertResult(seed, executor.success and not failure, executor.success_once, executor.steps,
                        time.perf_counter() - start, failure)
