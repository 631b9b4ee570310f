"""The stacking expert: it succeeds, and the next arm carries its cube while the previous one retreats."""

from __future__ import annotations

import pytest

from clsdp.envs.episode import reset_episode
from clsdp.envs.make import make_env
from clsdp.experts import executor as executor_module
from clsdp.experts.executor import MultiArmExecutor
from clsdp.experts.solutions import stack_cubes


@pytest.mark.parametrize(("task", "most_steps"), [("TwoRobotsStackCube", 360), ("ThreeRobotsStackCube", 480)])
def test_the_stacking_expert_succeeds_and_overlaps_carry_with_retreat(task, most_steps, monkeypatch):
    moved: list[tuple[str, tuple[int, ...]]] = []
    move = executor_module.MultiArmExecutor.move

    def recording_move(self, targets, phase):
        moved.append((phase, tuple(sorted(targets))))
        move(self, targets, phase)

    monkeypatch.setattr(executor_module.MultiArmExecutor, "move", recording_move)
    env = make_env(task, obs_mode="state")
    try:
        reset_episode(env, 0)
        executor = MultiArmExecutor(env)
        stack_cubes.solve(executor)
    finally:
        env.close()
    assert executor.success
    # Below the expert before the pacing change (402 and 571 steps on average, docs/tasks.md).
    assert executor.steps <= most_steps
    agents = env.unwrapped.num_agents
    for i in range(1, agents):
        assert (f"carry cube {i}", (i - 1, i)) in moved
    assert ("close", stack_cubes.GRIPPER_STEPS) in executor.phase_steps
