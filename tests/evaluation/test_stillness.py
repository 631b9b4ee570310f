"""An arm still (under `STILL_RAD` a step) for the last `STILL_MIN_STEPS` steps gets `<agent>_still_to_end`
from the step its stillness began; a later move, or a shorter stillness, records nothing."""

from __future__ import annotations

import numpy as np

from clsdp.evaluation.stillness import STILL_MIN_STEPS, STILL_RAD, StillnessTracker


def _run(moves: list[list[float]]) -> dict[str, int]:
    """Two arms; moves[t][i] is arm i's joint-1 change at step t + 1."""
    qpos = [np.zeros(9), np.zeros(9)]
    tracker = StillnessTracker(qpos)
    for step, deltas in enumerate(moves, start=1):
        for q, delta in zip(qpos, deltas, strict=True):
            q[0] += delta
        tracker.update(step, [q.copy() for q in qpos])
    return tracker.conditions(len(moves))


def test_an_arm_still_for_the_last_steps_is_recorded_from_where_it_stopped():
    moving, still = 10 * STILL_RAD, STILL_RAD / 10
    steps = [[moving, moving]] * 30 + [[still, moving]] * STILL_MIN_STEPS
    assert _run(steps) == {"panda-0_still_to_end": 31}


def test_a_shorter_stillness_or_one_ended_by_a_move_records_nothing():
    moving, still = 10 * STILL_RAD, 0.0
    assert _run([[moving, moving]] * 30 + [[still, still]] * (STILL_MIN_STEPS - 1)) == {}
    assert _run([[still, still]] * 100 + [[moving, still]]) == {"panda-1_still_to_end": 1}
