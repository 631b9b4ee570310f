"""Two/ThreeRobotsStackCube: every arm picks its cube at its own pace, then they stack in turn.

Each arm runs its own script (`clsdp.experts.concurrent`): pre-grasp, grasp, close, lift. Agent 0
lifts its cube straight up and carries it to the goal at once; agent i > 0 lifts its cube pulled
back towards its own base and waits there until agent i - 1 has released its cube and risen, then
carries cube i over the tower while agent i - 1 retreats (the retreat is shorter than the carry, so
the arms never meet over it). No arm waits for another except at that hand-over. The grippers
close and open in `GRIPPER_STEPS` steps, the pacing of RoboFactory's planner (docs/tasks.md).
"""

from __future__ import annotations

import functools

import numpy as np
import sapien

from clsdp.envs.objects import CUBE_HALF_SIZE
from clsdp.experts.concurrent import Grip, Move, Signal, Step, WaitFor, run_concurrently
from clsdp.experts.executor import CLOSED, OPEN, MultiArmExecutor
from clsdp.experts.poses import closest_closing_axis, grasp_pose, shifted

PRE_GRASP_HEIGHT = 0.10
CARRY_HEIGHT = 0.17
"""TCP height while carrying a cube (the carried cube clears a two-cube tower by 5 cm)."""
TOWER_SHIFT_X = 0.05
"""The tower stands this far in +x of the goal centre (inside the goal radius), which keeps it
within comfortable reach of the arm facing -x in ThreeRobotsStackCube."""
PULL_BACK = 0.10
"""How far a waiting arm pulls its cube back towards its own base."""
PLACE_CLEARANCE = 0.004
"""The carried cube is released this far above its support."""
GRIPPER_STEPS = 10
"""Control steps of a gripper ramp (the executor's default is 20)."""
RETREAT = 0.15
"""How far an arm withdraws towards its base after releasing."""


def _towards_base(ex: MultiArmExecutor, agent: int, point: np.ndarray, distance: float) -> np.ndarray:
    base_xy = np.asarray(ex.env.unwrapped.ARM_MOUNTS[agent].xy)
    direction = base_xy - point[:2]
    out = point.copy()
    out[:2] += distance * direction / np.linalg.norm(direction)
    return out


def _cube_grasp(ex: MultiArmExecutor, agent: int) -> sapien.Pose:
    cube = ex.env.unwrapped.cubes[agent]
    rotation = cube.pose.to_transformation_matrix()[0, :3, :3].cpu().numpy()
    current_closing = ex.tcp_pose(agent).to_transformation_matrix()[:3, 1]
    closing = closest_closing_axis([rotation[:, 0], rotation[:, 1]], current_closing)
    return grasp_pose(cube.pose.p[0].cpu().numpy(), closing)


def _at(pose: sapien.Pose, xyz) -> sapien.Pose:
    return sapien.Pose(p=np.asarray(xyz, dtype=np.float64), q=pose.q)


def _placement(ex: MultiArmExecutor, agent: int) -> tuple[np.ndarray, float]:
    """Where agent's cube goes: the support's xy and the TCP height that releases it just above."""
    env = ex.env.unwrapped
    if agent == 0:
        support_xy = env.goal.pose.p[0, :2].cpu().numpy() + np.array([TOWER_SHIFT_X, 0.0])
        support_top = 0.0
    else:
        below = env.cubes[agent - 1].pose.p[0].cpu().numpy()
        support_xy, support_top = below[:2], below[2] + CUBE_HALF_SIZE
    return support_xy, support_top + CUBE_HALF_SIZE + PLACE_CLEARANCE


def _script(ex: MultiArmExecutor, agent: int) -> list[Step]:
    grasp = _cube_grasp(ex, agent)
    back = grasp.p if agent == 0 else _towards_base(ex, agent, grasp.p, PULL_BACK)
    lifted = _at(grasp, [back[0], back[1], CARRY_HEIGHT])
    placement = functools.cache(lambda: _placement(ex, agent))  # read once, when the carry starts

    def over_support(dz: float = 0.0, height: float | None = None) -> sapien.Pose:
        xy, place_z = placement()
        return _at(lifted, [*xy, (place_z if height is None else height) + dz])

    def retreat() -> sapien.Pose:
        xy, _ = placement()
        return _at(lifted, _towards_base(ex, agent, np.array([*xy, CARRY_HEIGHT]), RETREAT))

    wait = [WaitFor(f"released cube {agent - 1}")] if agent > 0 else []
    return [
        Move(shifted(grasp, dz=PRE_GRASP_HEIGHT), "pre-grasp"),
        Move(grasp, "grasp"),
        Grip(CLOSED, GRIPPER_STEPS),
        Move(lifted, "lift"),
        *wait,
        Move(lambda: over_support(height=CARRY_HEIGHT), f"carry cube {agent}"),
        Move(over_support, f"lower cube {agent}"),
        Grip(OPEN, GRIPPER_STEPS),
        Move(lambda: over_support(dz=0.06), f"release cube {agent}"),
        Signal(f"released cube {agent}"),
        Move(retreat, f"retreat {agent}"),
    ]


def solve(ex: MultiArmExecutor) -> None:
    run_concurrently(ex, {i: _script(ex, i) for i in range(ex.env.unwrapped.num_agents)})
    ex.hold(5)
