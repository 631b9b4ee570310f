"""Noise injection into the expert's executed joint targets (DART, Laskey et al. 2017).

A policy trained on clean demos never sees a state off the expert's path, so one small error
leads it where it has no data and it drifts further (in the stacking test bed, an arm that lifts
its cube 7 cm too high and then circles). Wrapped inside the demo recorder, `JointTargetNoise`
adds a smooth random offset to every arm's 7 joint targets before the env executes them, while
the recorder keeps the expert's own targets as the actions: the recorded states leave the path
and the recorded actions lead back to it. The offset is an AR(1) process per agent and joint,
stationary standard deviation `std` (rad), correlation time `steps` control steps, drawn from a
generator seeded by the episode seed (a demo is reproducible); grippers are not perturbed.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from clsdp.constants import ARM_DOF


class JointTargetNoise(gym.Wrapper):
    """Adds AR(1) noise to each agent's arm-joint targets of a dict-action multi-agent env."""

    def __init__(self, env: gym.Env, std: float, steps: int) -> None:
        super().__init__(env)
        if std < 0 or steps < 1:
            raise ValueError(f"action noise: std must be >= 0 and steps >= 1, got {std} and {steps}")
        self.std, self.decay = std, math.exp(-1.0 / steps)
        self.rng = np.random.default_rng(0)
        self.offsets: dict[str, np.ndarray] = {}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self.rng = np.random.default_rng([0 if seed is None else seed, 7919])
        self.offsets = {}
        return self.env.reset(seed=seed, options=options)

    def step(self, action: dict[str, np.ndarray]):
        noisy = {}
        for agent, target in action.items():
            previous = self.offsets.get(agent)
            fresh = self.rng.normal(0.0, self.std, ARM_DOF)
            offset = fresh if previous is None else self.decay * previous + math.sqrt(1 - self.decay**2) * fresh
            self.offsets[agent] = offset
            executed = np.array(target, dtype=np.float32, copy=True)  # (8,) or (1, 8)
            executed[..., :ARM_DOF] += offset.astype(np.float32)
            noisy[agent] = executed
        return self.env.step(noisy)
