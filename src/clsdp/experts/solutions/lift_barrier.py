"""LiftBarrier: both arms grasp the rail ends top-down, close together, and lift 0.20 m together."""

from __future__ import annotations

from clsdp.experts.executor import CLOSED, MultiArmExecutor
from clsdp.experts.poses import closest_closing_axis, grasp_pose, shifted

PRE_GRASP_HEIGHT = 0.10
LIFT = 0.20


def solve(ex: MultiArmExecutor) -> None:
    env = ex.env.unwrapped
    ends = env.grasp_points()[0].cpu().numpy()  # (2, 3), agent 0's end first
    rail_across = env.barrier.pose.to_transformation_matrix()[0, :3, 1].cpu().numpy()
    grasps = {}
    for i in range(2):
        current_closing = ex.tcp_pose(i).to_transformation_matrix()[:3, 1]
        grasps[i] = grasp_pose(ends[i], closest_closing_axis([rail_across], current_closing))
    ex.move({i: shifted(g, dz=PRE_GRASP_HEIGHT) for i, g in grasps.items()}, "pre-grasp")
    ex.move(grasps, "grasp")
    ex.set_gripper({0: CLOSED, 1: CLOSED})
    ex.move({i: shifted(g, dz=LIFT) for i, g in grasps.items()}, "lift")
    ex.hold(10)
