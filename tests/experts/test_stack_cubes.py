"""The stacking expert: it succeeds, the next arm sets off with its cube as the previous one retreats, and the
phase conditions (grasped, lifted, placed) hold in order."""

from __future__ import annotations

import pytest
import torch

from clsdp.envs.episode import reset_episode
from clsdp.envs.make import make_env
from clsdp.experts import executor as executor_module
from clsdp.experts.executor import MultiArmExecutor
from clsdp.experts.solutions import stack_cubes


@pytest.mark.parametrize(("task", "most_steps"), [("TwoRobotsStackCube", 330), ("ThreeRobotsStackCube", 430)])
def test_the_stacking_expert_succeeds_and_overlaps_carry_with_retreat(task, most_steps, monkeypatch):
    held: dict[str, int] = {}  # condition -> first step it held
    step = executor_module.MultiArmExecutor.step

    def recording_step(self):
        step(self)
        for name, value in self.last_info.items():
            if name != "success" and value.dtype == torch.bool and bool(value[0]):
                held.setdefault(name, self.steps)

    monkeypatch.setattr(executor_module.MultiArmExecutor, "step", recording_step)
    env = make_env(task, obs_mode="state")
    try:
        reset_episode(env, 0)
        executor = MultiArmExecutor(env)
        stack_cubes.solve(executor)
    finally:
        env.close()
    assert executor.success
    # Below the lockstep paced expert (324 steps on average on TwoRobotsStackCube, docs/tasks.md).
    assert executor.steps <= most_steps
    agents = env.unwrapped.num_agents
    phases = [phase for phase, _ in executor.phase_steps]
    for i in range(1, agents):  # planned in the same control step: arm i sets off as arm i - 1 retreats
        assert phases.index(f"carry cube {i}") == phases.index(f"retreat {i - 1}") + 1
    assert ("close", stack_cubes.GRIPPER_STEPS) in executor.phase_steps
    # The phase conditions the progress table reads come in their order, cube after cube.
    cubes = ["cubeA", "cubeB", "cubeC"][:agents]
    for cube in cubes:
        assert held[f"{cube}_grasped"] < held[f"{cube}_lifted"] < held[f"{cube}_placed"]
        assert all(bool(executor.last_info[f"{cube}_{c}"][0]) for c in ("placed", "released"))
    for below, above in zip(cubes, cubes[1:], strict=False):
        assert held[f"{below}_placed"] < held[f"{above}_placed"]
