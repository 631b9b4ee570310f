"""Two/ThreeRobotsStackCube: all arms pick their cubes at once, then stack them in turn.

Agent 0 lifts its cube straight up and sets it on the goal; agent i > 0 sets cube i on cube i-1.
While one arm places, the others wait lifted and pulled back towards their own base. Each arm
retreats up and back after releasing while the next one carries its cube over the tower (the
retreat is shorter than the carry, so the arms never meet over it). The grippers close and open
in `GRIPPER_STEPS` steps, the pacing of RoboFactory's planner (docs/tasks.md).
"""

from __future__ import annotations

import numpy as np
import sapien

from clsdp.envs.objects import CUBE_HALF_SIZE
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


def solve(ex: MultiArmExecutor) -> None:
    env = ex.env.unwrapped
    agents = range(env.num_agents)
    grasps = {i: _cube_grasp(ex, i) for i in agents}
    ex.move({i: shifted(g, dz=PRE_GRASP_HEIGHT) for i, g in grasps.items()}, "pre-grasp")
    ex.move(grasps, "grasp")
    ex.set_gripper({i: CLOSED for i in agents}, steps=GRIPPER_STEPS)
    lifted = {}
    for i, g in grasps.items():
        back = g.p if i == 0 else _towards_base(ex, i, g.p, PULL_BACK)
        lifted[i] = _at(g, [back[0], back[1], CARRY_HEIGHT])
    ex.move(lifted, "lift")
    retreating: dict[int, sapien.Pose] = {}
    for i in agents:
        if i == 0:
            support_xy = env.goal.pose.p[0, :2].cpu().numpy() + np.array([TOWER_SHIFT_X, 0.0])
            support_top = 0.0
        else:
            below = env.cubes[i - 1].pose.p[0].cpu().numpy()
            support_xy, support_top = below[:2], below[2] + CUBE_HALF_SIZE
        place_z = support_top + CUBE_HALF_SIZE + PLACE_CLEARANCE
        ex.move({**retreating, i: _at(lifted[i], [*support_xy, CARRY_HEIGHT])}, f"carry cube {i}")
        ex.move({i: _at(lifted[i], [*support_xy, place_z])}, f"lower cube {i}")
        ex.set_gripper({i: OPEN}, steps=GRIPPER_STEPS)
        ex.move({i: _at(lifted[i], [*support_xy, place_z + 0.06])}, f"release cube {i}")
        retreat = _towards_base(ex, i, np.array([*support_xy, CARRY_HEIGHT]), RETREAT)
        retreating = {i: _at(lifted[i], retreat)}
    ex.move(retreating, f"retreat {env.num_agents - 1}")
    ex.hold(5)
