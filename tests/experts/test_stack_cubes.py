"""The stacking expert: it succeeds, the next arm sets off as the cube below is released and carries its cube
while the previous one retreats, and the phase conditions (grasped, lifted, placed) hold in order."""

from __future__ import annotations

import pytest
import torch

from clsdp.envs.episode import reset_episode
from clsdp.envs.make import make_env
from clsdp.experts import executor as executor_module
from clsdp.experts.executor import MultiArmExecutor
from clsdp.experts.solutions import stack_cubes


@pytest.mark.parametrize(("task", "most_steps"), [("TwoRobotsStackCube", 360), ("ThreeRobotsStackCube", 480)])
def test_the_stacking_expert_succeeds_and_overlaps_carry_with_retreat(task, most_steps, monkeypatch):
    moved: list[tuple[str, tuple[int, ...]]] = []
    move = executor_module.MultiArmExecutor.move

    def recording_move(self, targets, phase, **timing):
        moved.append((phase, tuple(sorted(targets))))
        move(self, targets, phase, **timing)

    held: dict[str, int] = {}  # condition -> first step it held
    step = executor_module.MultiArmExecutor.step

    def recording_step(self):
        step(self)
        for name, value in self.last_info.items():
            if name != "success" and value.dtype == torch.bool and bool(value[0]):
                held.setdefault(name, self.steps)

    monkeypatch.setattr(executor_module.MultiArmExecutor, "move", recording_move)
    monkeypatch.setattr(executor_module.MultiArmExecutor, "step", recording_step)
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
        # the next arm sets off (to its staging point) while the cube below is released
        assert (f"release cube {i - 1}", (i - 1, i)) in moved
    assert ("close", stack_cubes.GRIPPER_STEPS) in executor.phase_steps
    # The phase conditions the progress table reads come in their order, cube after cube.
    cubes = ["cubeA", "cubeB", "cubeC"][:agents]
    for cube in cubes:
        assert held[f"{cube}_grasped"] < held[f"{cube}_lifted"] < held[f"{cube}_placed"]
        assert all(bool(executor.last_info[f"{cube}_{c}"][0]) for c in ("placed", "released"))
    for below, above in zip(cubes, cubes[1:], strict=False):
        assert held[f"{below}_placed"] < held[f"{above}_placed"]


def test_a_delayed_agent_holds_while_the_others_move_and_its_gripper_ramps_from_the_start():
    """`MultiArmExecutor.move(start_after=..., grippers=...)`: the stacking expert's release phase."""
    env = make_env("TwoRobotsStackCube", obs_mode="state")
    try:
        reset_episode(env, 0)
        executor = MultiArmExecutor(env)
        held = executor.arm_targets[0].copy()
        goals = {i: executor.tcp_pose(i) for i in (0, 1)}
        raised = {i: type(p)(p=p.p + [0.0, 0.0, 0.05], q=p.q) for i, p in goals.items()}
        seen = []
        step = executor.step

        def recording_step():
            seen.append((executor.arm_targets[0].copy(), executor.arm_targets[1].copy(), executor.gripper[0]))
            step()

        executor.step = recording_step
        executor.move(raised, "raise", start_after={0: 4}, grippers={0: 0.5})
    finally:
        env.close()
    assert all((arm0 == held).all() for arm0, _, _ in seen[:4])  # agent 0 holds its first 4 steps
    assert any(not (arm0 == held).all() for arm0, _, _ in seen[4:])  # then it follows its path
    assert not (seen[3][1] == seen[0][1]).all()  # while agent 1 moved from the first step
    assert [round(g, 6) for *_, g in seen[:6]] == [0.9, 0.8, 0.7, 0.6, 0.5, 0.5]  # ramps from +1 at 0.1 a step
    assert executor.phase_steps[-1][0] == "raise" and executor.phase_steps[-1][1] == len(seen)
