"""Concurrent arm scripts: each arm starts its next step the moment its last ends, waits only at a
`WaitFor` until another arm has passed the `Signal`, and a wait nobody can end is an error."""

from __future__ import annotations

import numpy as np
import pytest
import sapien

from clsdp.experts.concurrent import Grip, Move, Signal, WaitFor, run_concurrently
from clsdp.experts.executor import CLOSED, OPEN


class StubExecutor:
    """Plans a path of `int(target.p[0])` waypoints (each equal to that length) and logs every step."""

    def __init__(self, agents: int) -> None:
        self.arm_targets = [np.zeros(7) for _ in range(agents)]
        self.gripper = [OPEN] * agents
        self.phase_steps: list[tuple[str, int]] = []
        self.log: list[tuple[list[float], list[float]]] = []

    def plan(self, agent: int, target: sapien.Pose, phase: str) -> np.ndarray:
        length = int(target.p[0])
        return np.full((length, 7), float(length))

    def step(self) -> None:
        self.log.append(([float(t[0]) for t in self.arm_targets], list(self.gripper)))


def path(length: int) -> sapien.Pose:
    return sapien.Pose(p=[length, 0, 0])


def test_arms_do_not_wait_for_each_other_without_a_wait_step():
    ex = StubExecutor(2)
    run_concurrently(ex, {0: [Move(path(2), "a"), Move(path(3), "b")], 1: [Move(path(4), "c")]})
    arm0 = [targets[0] for targets, _ in ex.log]
    assert arm0 == [2, 2, 3, 3, 3]  # "b" starts the step after "a" ends, though arm 1 still moves
    assert [targets[1] for targets, _ in ex.log] == [4, 4, 4, 4, 4]  # then holds its last target
    assert ex.phase_steps == [("a", 2), ("c", 4), ("b", 3)]


def test_a_wait_holds_until_the_signal_and_targets_are_read_when_the_move_starts():
    ex = StubExecutor(2)
    seen: list[float] = []

    def late_target() -> sapien.Pose:
        seen.append(ex.gripper[0])
        return path(1)

    scripts = {
        0: [Move(path(3), "place"), Grip(CLOSED, 2), Signal("placed"), Move(path(2), "retreat")],
        1: [WaitFor("placed"), Move(late_target, "carry")],
    }
    run_concurrently(ex, scripts)
    arm1 = [targets[1] for targets, _ in ex.log]
    assert arm1 == [0, 0, 0, 0, 0, 1, 1]  # held through arm 0's move and grip, then set off with its retreat
    assert seen == [pytest.approx(0.8)]  # read after arm 0's two gripper steps (ramp of 0.1 a step)
    assert [grippers[0] for _, grippers in ex.log][3:5] == [pytest.approx(0.9), pytest.approx(0.8)]


def test_a_wait_no_script_can_end_is_an_error():
    with pytest.raises(RuntimeError, match="deadlock.*never"):
        run_concurrently(StubExecutor(2), {0: [Move(path(1), "a")], 1: [WaitFor("never")]})
