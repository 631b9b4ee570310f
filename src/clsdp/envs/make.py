"""Build a task env by name, with input checks that fail early and say what is wrong.

It also drops, in the process that builds the env, the ManiSkill warnings that tell a user
nothing (`clsdp.envs.quiet`).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from clsdp.envs.quiet import quiet_simulator_logs
from clsdp.envs.registry import task_spec

DEPTH_OBS_MODE = "rgb+depth"
"""The obs mode that adds every head camera's depth (int16 mm) to `rgb`, for the geometry
observations (`local_observation` then adds depth and camera parameters)."""
OBS_MODES = ("rgb", DEPTH_OBS_MODE, "state", "state_dict", "none")

_IDLE_RENDER_SYSTEMS: list[Any] = []
"""One idle SAPIEN render system per process, made beside its first env that renders. ManiSkill
builds a render system per env, and SAPIEN tears its renderer down with the last one alive: without
this one, every env made after the others were closed paid the renderer's start again (about 4.5 s
on a 2-core CPU with lavapipe; 0.3 s with it)."""


def _keep_renderer_alive(env: gym.Env) -> None:
    if _IDLE_RENDER_SYSTEMS:
        return
    import sapien

    base = env.unwrapped
    if base.scene.can_render():
        _IDLE_RENDER_SYSTEMS.append(sapien.render.RenderSystem(base.backend.render_device))


def make_env(
    task: str,
    *,
    obs_mode: str = "rgb",
    render_profile: str = "fast",
    instruction_split: str = "train",
    camera_size: tuple[int, int] | None = None,
    global_camera: bool = True,
    **kwargs: Any,
) -> gym.Env:
    """Create task `task` (``LiftBarrier`` or ``LiftBarrier-rf``).

    Args:
        obs_mode: ManiSkill observation mode; ``rgb`` gives every head camera, ``rgb+depth`` also
            its depth (`local_observation` then adds depth and camera parameters).
        render_profile: ``fast`` (decimated Panda visuals) or ``stock``.
        instruction_split: ``train`` or ``heldout`` phrasings.
        camera_size: (height, width) of every head camera; default the task's 240 x 320.
        global_camera: False leaves the global head camera out (the agents' cameras are all a policy reads).
        kwargs: passed to `gymnasium.make` (num_envs, sim_backend, max_episode_steps, ...).
    """
    spec = task_spec(task)
    if obs_mode not in OBS_MODES:
        raise ValueError(f"obs_mode must be one of {OBS_MODES}, got {obs_mode!r}")
    import clsdp.envs.tasks  # noqa: F401  (registers the gym ids)

    quiet_simulator_logs()

    if camera_size is not None:
        height, width = camera_size
        if height <= 0 or width <= 0:
            raise ValueError(f"camera_size must be positive (height, width), got {camera_size}")
        kwargs["sensor_configs"] = {"width": int(width), "height": int(height)}
    env = gym.make(
        spec.env_id,
        obs_mode=obs_mode,
        render_profile=render_profile,
        instruction_split=instruction_split,
        global_camera=global_camera,
        **kwargs,
    )
    _keep_renderer_alive(env)
    return env
