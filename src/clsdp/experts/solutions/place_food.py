"""PlaceFood: panda-1 lifts the lid by its handle and holds it up while panda-0 drops the steak in."""

from __future__ import annotations

import numpy as np

from clsdp.experts.executor import CLOSED, OPEN, MultiArmExecutor
from clsdp.experts.poses import closest_closing_axis, grasp_pose, shifted

MEAT, LID = 0, 1
PRE_GRASP_HEIGHT = 0.10
MEAT_GRASP_ABOVE_CENTER = 0.006
"""Grip the steak slightly above its centre so that the fingertips stay off the table."""
LID_LIFT = 0.30
MEAT_LIFT = 0.15
DROP_HEIGHT = 0.20
"""TCP height over the pot when the steak is released (its bottom clears the rim by 6 cm)."""
DROP_TOWARDS_AGENT = 0.03
"""Release a little short of the pot centre, towards panda-0, to stay well inside its reach."""
SETTLE_STEPS = 30
START_RISE = 0.15


def solve(ex: MultiArmExecutor) -> None:
    env = ex.env.unwrapped
    meat_rot = env.meat.pose.to_transformation_matrix()[0, :3, :3].cpu().numpy()
    meat_center = env.meat.pose.p[0].cpu().numpy() + np.array([0, 0, MEAT_GRASP_ABOVE_CENTER])
    meat_grasp = grasp_pose(meat_center, closest_closing_axis([meat_rot[:, 1]], ex.tcp_pose(MEAT).to_transformation_matrix()[:3, 1]))
    lid_rot = env.lid.pose.to_transformation_matrix()[0, :3, :3].cpu().numpy()
    handle = env.lid.pose.p[0].cpu().numpy() + np.array([0, 0, env.pot_geometry.handle_center_z + 0.005])
    lid_grasp = grasp_pose(handle, closest_closing_axis([lid_rot[:, 0]], ex.tcp_pose(LID).to_transformation_matrix()[:3, 1]))

    # Both arms start low (Q_low); rise first so that the approach does not sweep the lid.
    ex.move({i: shifted(ex.tcp_pose(i), dz=START_RISE) for i in (MEAT, LID)}, "rise")
    ex.move({MEAT: shifted(meat_grasp, dz=PRE_GRASP_HEIGHT), LID: shifted(lid_grasp, dz=PRE_GRASP_HEIGHT)}, "pre-grasp")
    ex.move({MEAT: meat_grasp, LID: lid_grasp}, "grasp")
    ex.set_gripper({MEAT: CLOSED, LID: CLOSED})
    ex.move({MEAT: shifted(meat_grasp, dz=MEAT_LIFT), LID: shifted(lid_grasp, dz=LID_LIFT)}, "lift lid and steak")
    pot = env.pot.pose.p[0].cpu().numpy()
    drop = meat_grasp.__class__(p=np.array([pot[0], pot[1] - DROP_TOWARDS_AGENT, DROP_HEIGHT]), q=meat_grasp.q)
    ex.move({MEAT: drop}, "carry steak over the pot")
    ex.set_gripper({MEAT: OPEN})
    ex.hold(SETTLE_STEPS)
