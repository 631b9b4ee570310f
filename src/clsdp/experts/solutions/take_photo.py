"""TakePhoto: lift the camera, hold the steak before the lens, press the shutter from above."""

from __future__ import annotations

import numpy as np
import sapien

from clsdp.experts.executor import CLOSED, MultiArmExecutor
from clsdp.experts.poses import grasp_pose, shifted
from clsdp.experts.solutions.camera_scene import MEAT, grasp_camera_and_meat, lift_camera_and_meat

SHUTTER = 3
MEAT_LIFT = 0.10
STEAK_BEFORE_LENS = 0.20
"""The steak is held this far in front of the lens centre, along the lens axis."""
PRESS_ABOVE = 0.05
PRESS_DEPTH = 0.006
"""Final TCP height above the button top: the closed fingertips push on the button."""


def solve(ex: MultiArmExecutor) -> None:
    env = ex.env.unwrapped
    grasps = grasp_camera_and_meat(ex)
    lift_camera_and_meat(ex, grasps, MEAT_LIFT)
    lens = env.lens_center()[0].cpu().numpy()
    lens_axis = env.camera.pose.to_transformation_matrix()[0, :3, 0].cpu().numpy()
    steak_target = lens + STEAK_BEFORE_LENS * lens_axis
    hold = sapien.Pose(p=steak_target + np.array([0, 0, 0.006]), q=grasps[MEAT].q)
    ex.move({MEAT: hold}, "steak before the lens")
    ex.set_gripper({SHUTTER: CLOSED})
    button = env.button_top()[0].cpu().numpy()
    press = grasp_pose(button + np.array([0.0, 0.0, PRESS_DEPTH]), np.array([1.0, 0.0, 0.0]))
    ex.move({SHUTTER: shifted(press, dz=PRESS_ABOVE)}, "over the button")
    ex.move({SHUTTER: press}, "press the shutter")
    ex.hold(5)
