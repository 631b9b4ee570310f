"""Which arms stood still until the episode ended: the "stuck" failure of a closed-loop policy.

A policy that stops short of its goal and keeps predicting "stay" (its own still history is a
state the demos mostly follow with more stillness) freezes until the episode runs out. Every step
the rollout hands each arm's measured joints to `StillnessTracker`; an arm whose arm joints moved
less than `STILL_RAD` per step over the last `STILL_MIN_STEPS` or more steps of an episode gets the
condition `<agent>_still_to_end`, first held at the step its stillness began, beside the task's
conditions in `first_steps` (so the progress tables count it).
"""

from __future__ import annotations

import numpy as np

from clsdp.constants import ARM_DOF, agent_uid

STILL_RAD = 5e-4
"""Largest arm-joint change in one control step (rad) of an arm that stands still (0.01 rad/s at 20 Hz)."""
STILL_MIN_STEPS = 50
"""Shortest final stillness recorded (2.5 s at 20 Hz: longer than any gripper ramp or settling)."""
SUFFIX = "_still_to_end"


class StillnessTracker:
    """Per arm, the step since which it has not moved (None while it moves)."""

    def __init__(self, qpos: list[np.ndarray]) -> None:
        self.last = [q[:ARM_DOF].copy() for q in qpos]
        self.still_since: list[int | None] = [None] * len(qpos)

    def update(self, step: int, qpos: list[np.ndarray]) -> None:
        """The arms' measured joints after control step `step` (1-based)."""
        for i, q in enumerate(qpos):
            moved = float(np.abs(q[:ARM_DOF] - self.last[i]).max()) >= STILL_RAD
            if moved:
                self.still_since[i] = None
            elif self.still_since[i] is None:
                self.still_since[i] = step
            self.last[i] = q[:ARM_DOF].copy()

    def conditions(self, steps: int) -> dict[str, int]:
        """`<agent>_still_to_end` -> the step its final stillness began, for the arms still for the
        last `STILL_MIN_STEPS` or more of an episode of `steps` steps."""
        return {f"{agent_uid(i)}{SUFFIX}": since for i, since in enumerate(self.still_since)
                if since is not None and steps - since + 1 >= STILL_MIN_STEPS}
