"""Env tests: registration, seeded resets, stepping in rgb and state modes, and bad input."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import torch
from mani_skill.utils.registration import REGISTERED_ENVS

from clsdp.cli import main
from clsdp.constants import INSTRUCTION, OBS_IMAGE, OBS_STATE, QPOS_DIM, agent_uid
from clsdp.envs.base import camera_uids
from clsdp.envs.make import make_env
from clsdp.envs.registry import TASK_SPECS

TASKS = list(TASK_SPECS)
CAMERA = (32, 32)


def hold_action(env) -> dict[str, np.ndarray]:
    mounts = env.unwrapped.ARM_MOUNTS
    return {agent_uid(i): np.array([*m.init_qpos, 1.0], dtype=np.float32) for i, m in enumerate(mounts)}


def test_cli_lists_the_six_tasks():
    out = subprocess.run([sys.executable, "-m", "clsdp.cli"], capture_output=True, text=True, check=True).stdout
    for spec in TASK_SPECS.values():
        assert spec.env_id in out


@pytest.mark.parametrize("task", TASKS)
def test_rgb_reset_and_step(task):
    spec = TASK_SPECS[task]
    env = make_env(task, obs_mode="rgb", camera_size=CAMERA)
    obs, _ = env.reset(seed=3)
    assert set(obs["sensor_data"]) == set(camera_uids(spec.num_agents))
    assert set(env.action_space.spaces) == {agent_uid(i) for i in range(spec.num_agents)}
    obs, _, _, _, info = env.step(hold_action(env))
    assert info["success"].dtype == torch.bool and info["success"].shape == (1,)
    assert env._max_episode_steps == REGISTERED_ENVS[spec.env_id].max_episode_steps == spec.max_episode_steps
    for i in range(spec.num_agents):
        local = env.unwrapped.local_observation(obs, i)
        assert set(local) == {OBS_IMAGE, OBS_STATE, INSTRUCTION}
        assert local[OBS_IMAGE].shape == (1, *CAMERA, 3) and local[OBS_STATE].shape == (1, QPOS_DIM)
        assert local[INSTRUCTION] == env.unwrapped.instructions
    env.close()


@pytest.mark.parametrize("task", TASKS)
def test_state_mode_steps_and_privileged_state(task):
    spec = TASK_SPECS[task]
    env = make_env(task, obs_mode="state")
    obs, _ = env.reset(seed=1)
    obs, *_ = env.step(hold_action(env))
    assert torch.isfinite(obs).all()
    state = env.unwrapped.privileged_state()
    assert state["qpos"].shape == (1, spec.num_agents, QPOS_DIM)
    assert all(v.shape == (1, 7) for k, v in state.items() if k.startswith("pose/"))
    env.close()


@pytest.mark.parametrize("task", ["LiftBarrier", "TakePhoto"])
def test_same_seed_same_observation_images_included(task):
    env = make_env(task, obs_mode="rgb", camera_size=CAMERA)
    first, _ = env.reset(seed=7)
    first_state = env.unwrapped.privileged_state()
    first_instruction = env.unwrapped.instructions
    env.reset(seed=8)
    again, _ = env.reset(seed=7)
    for cam in first["sensor_data"]:
        assert torch.equal(first["sensor_data"][cam]["rgb"], again["sensor_data"][cam]["rgb"])
    for key, value in env.unwrapped.privileged_state().items():
        assert torch.equal(value, first_state[key])
    assert env.unwrapped.instructions == first_instruction
    env.close()


RANGES = {  # actor -> (x range, y range) of its initial centre, as documented in the task docstring
    "LiftBarrier": {"barrier": ((-0.15, 0.15), (-0.025, 0.025))},
    "PlaceFood": {"pot": ((-0.15, 0.15), (0.05, 0.05)), "meat": ((-0.15, 0.15), (-0.20, -0.20))},
    "TwoRobotsStackCube": {"cubeA": ((-0.05, 0.05), (-0.20, -0.10)), "cubeB": ((-0.05, 0.05), (0.10, 0.20)),
                           "goal_region": ((0.05, 0.15), (0.0, 0.0))},
    "CameraAlignment": {"pedestal": ((-0.05, 0.05), (-0.10, 0.10)), "meat": ((0.30, 0.40), (-0.05, 0.05))},
    "ThreeRobotsStackCube": {"cubeA": ((-0.025, 0.025), (-0.165, -0.115)), "cubeB": ((-0.025, 0.025), (0.115, 0.165)),
                             "cubeC": ((0.185, 0.235), (-0.05, 0.0))},
    "TakePhoto": {"pedestal": ((-0.05, 0.05), (-0.10, 0.10)), "meat": ((0.45, 0.60), (-0.40, -0.20))},
}


@pytest.mark.parametrize("task", TASKS)
def test_different_seeds_give_different_layouts_within_ranges(task):
    env = make_env(task, obs_mode="state")
    layouts = []
    for seed in range(6):
        env.reset(seed=seed)
        state = env.unwrapped.privileged_state()
        for actor, ((x0, x1), (y0, y1)) in RANGES[task].items():
            x, y = state[f"pose/{actor}"][0, :2].tolist()
            assert x0 - 1e-5 <= x <= x1 + 1e-5 and y0 - 1e-5 <= y <= y1 + 1e-5, (actor, x, y)
        layouts.append(torch.cat([v for k, v in sorted(state.items()) if k.startswith("pose/")], dim=1))
    assert len({tuple(layout.flatten().tolist()) for layout in layouts}) == len(layouts)
    env.close()


def test_unknown_task_is_a_clear_error():
    with pytest.raises(KeyError, match="unknown task 'LiftBarier'.*LiftBarrier"):
        make_env("LiftBarier")


@pytest.mark.parametrize("command", [["bench", "env"], ["render-compare"], ["quickstart"]])
def test_a_command_names_an_unknown_task_in_one_line(command: list[str]) -> None:
    with pytest.raises(SystemExit, match=f"^clsdp {' '.join(command)}: error: unknown task 'NoSuchTask'; choose one of: "
                                         "LiftBarrier,"):
        main([*command, "--task", "NoSuchTask"])


def test_agent_index_out_of_range_is_a_clear_error():
    env = make_env("LiftBarrier", obs_mode="rgb", camera_size=CAMERA)
    obs, _ = env.reset(seed=0)
    with pytest.raises(IndexError, match="agent index 2 out of range for LiftBarrier with 2 agents"):
        env.unwrapped.local_observation(obs, 2)
    env.close()


def test_nan_action_is_a_clear_error():
    env = make_env("LiftBarrier", obs_mode="state")
    env.reset(seed=0)
    action = hold_action(env)
    action["panda-1"][3] = np.nan
    with pytest.raises(ValueError, match=r"action\['panda-1'\] contains NaN"):
        env.step(action)
    del action["panda-1"]
    with pytest.raises(ValueError, match="do not match the agents"):
        env.step(action)
    env.close()


def test_bad_render_profile_and_split_are_clear_errors():
    with pytest.raises(ValueError, match="render_profile"):
        make_env("LiftBarrier", render_profile="ultra")
    with pytest.raises(ValueError, match="instruction split|instruction_split"):
        make_env("LiftBarrier", instruction_split="test")


def test_the_process_keeps_one_idle_render_system_after_its_envs_close():
    """Later envs reuse SAPIEN's renderer instead of starting it again (`make._IDLE_RENDER_SYSTEMS`)."""
    from clsdp.envs import make

    for task in ("LiftBarrier", "PlaceFood"):
        make_env(task, obs_mode="rgb", camera_size=CAMERA).close()
    assert len(make._IDLE_RENDER_SYSTEMS) == 1
