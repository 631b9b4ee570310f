"""DART noise: the env executes the expert's arm targets plus a smooth random offset (grippers untouched),
the same for the same episode seed, with the asked standard deviation and correlation time."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from clsdp.experts.action_noise import JointTargetNoise
from clsdp.experts.demos import DemoConfig


class ExecutedLog(gym.Env):
    """Records the actions it executes."""

    observation_space = gym.spaces.Box(-1, 1, (1,))
    action_space = gym.spaces.Dict({"panda-0": gym.spaces.Box(-9, 9, (8,)), "panda-1": gym.spaces.Box(-9, 9, (8,))})

    def __init__(self) -> None:
        self.executed: list[dict[str, np.ndarray]] = []

    def reset(self, *, seed=None, options=None):
        return np.zeros(1), {}

    def step(self, action):
        self.executed.append(action)
        return np.zeros(1), 0.0, False, False, {}


def _offsets(seed: int, std: float, steps: int, length: int = 4000) -> np.ndarray:
    env = JointTargetNoise(ExecutedLog(), std, steps)
    env.reset(seed=seed)
    target = {"panda-0": np.full((1, 8), 0.5, np.float32), "panda-1": np.zeros(8, np.float32)}
    for _ in range(length):
        env.step(target)
    log = env.env.executed
    assert all(a["panda-0"][0, 7] == 0.5 and a["panda-1"][7] == 0.0 for a in log)  # grippers untouched
    assert target["panda-0"][0, 0] == 0.5  # the caller's (recorded) action is not changed
    return np.stack([a["panda-0"][0, :7] - 0.5 for a in log])  # (T, 7)


def test_the_offset_has_the_asked_spread_and_correlation_and_follows_the_seed():
    offsets = _offsets(seed=3, std=0.02, steps=10)
    assert offsets.std() == pytest.approx(0.02, rel=0.15)
    lag = np.mean([np.corrcoef(offsets[:-10, j], offsets[10:, j])[0, 1] for j in range(7)])
    assert lag == pytest.approx(np.exp(-1), abs=0.12)  # AR(1): correlation e^-1 after `steps` steps
    assert np.array_equal(offsets, _offsets(seed=3, std=0.02, steps=10))
    assert not np.array_equal(offsets, _offsets(seed=4, std=0.02, steps=10))


def test_bad_noise_settings_are_refused_by_name():
    with pytest.raises(ValueError, match="action_noise must be >= 0"):
        DemoConfig(task="LiftBarrier", action_noise=-0.1).check()
    with pytest.raises(ValueError, match="std must be >= 0"):
        JointTargetNoise(ExecutedLog(), 0.01, 0)
