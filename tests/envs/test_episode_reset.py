"""An episode on a reused env equals the same episode in a fresh env (`reset_episode`)."""

from __future__ import annotations

import numpy as np

from clsdp.constants import agent_uid
from clsdp.envs.episode import reset_episode
from clsdp.envs.make import make_env
from clsdp.envs.preview import sweep_action
from clsdp.experts.solve import run_expert

STEPS = 30


def episode_states(env, seed: int) -> np.ndarray:
    """Every step's env state over a fixed sweep of joint targets, from `reset_episode`."""
    reset_episode(env, seed)
    mounts = env.unwrapped.ARM_MOUNTS
    states = [env.unwrapped.get_state().cpu().numpy()]
    for step in range(STEPS):
        env.step({agent_uid(i): sweep_action(np.array(m.init_qpos), step, STEPS) for i, m in enumerate(mounts)})
        states.append(env.unwrapped.get_state().cpu().numpy())
    return np.concatenate(states)


def test_an_episode_does_not_depend_on_the_episodes_before_it() -> None:
    """After an expert episode that grasps and lifts the barrier (contact the scene would remember)."""
    fresh = episode_states(make_env("LiftBarrier", obs_mode="state"), 3)
    reused = make_env("LiftBarrier", obs_mode="state")
    assert run_expert(reused, 5).success
    np.testing.assert_array_equal(episode_states(reused, 3), fresh)
