"""Phases shared by CameraAlignment and TakePhoto: grasp the camera tabs and the steak, lift."""

from __future__ import annotations

import numpy as np
import sapien

from clsdp.experts.executor import CLOSED, MultiArmExecutor
from clsdp.experts.poses import closest_closing_axis, grasp_pose, shifted

CAMERA_LEFT, CAMERA_RIGHT, MEAT = 0, 1, 2
PRE_GRASP_HEIGHT = 0.10
CAMERA_LIFT = 0.15
MEAT_GRASP_ABOVE_CENTER = 0.006


def grasp_camera_and_meat(ex: MultiArmExecutor) -> dict[int, sapien.Pose]:
    """Agents 0/1 grasp the camera's -y/+y tabs and agent 2 the steak; returns the grasp poses."""
    env = ex.env.unwrapped
    g = env.camera_geometry
    camera_x = env.camera.pose.to_transformation_matrix()[0, :3, 0].cpu().numpy()
    meat_y = env.meat.pose.to_transformation_matrix()[0, :3, 1].cpu().numpy()

    def current_closing(i: int) -> np.ndarray:
        return ex.tcp_pose(i).to_transformation_matrix()[:3, 1]

    grasps = {
        agent: grasp_pose(env.camera_point((0.0, sign * g.tab_y, g.tab_z))[0].cpu().numpy(),
                          closest_closing_axis([camera_x], current_closing(agent)))
        for agent, sign in ((CAMERA_LEFT, -1.0), (CAMERA_RIGHT, 1.0))
    }
    meat_center = env.meat.pose.p[0].cpu().numpy() + np.array([0.0, 0.0, MEAT_GRASP_ABOVE_CENTER])
    grasps[MEAT] = grasp_pose(meat_center, closest_closing_axis([meat_y], current_closing(MEAT)))
    ex.move({i: shifted(p, dz=PRE_GRASP_HEIGHT) for i, p in grasps.items()}, "pre-grasp")
    ex.move(grasps, "grasp")
    ex.set_gripper({i: CLOSED for i in grasps})
    return grasps


def lift_camera_and_meat(ex: MultiArmExecutor, grasps: dict[int, sapien.Pose], meat_lift: float) -> None:
    """Agents 0/1 raise the camera by CAMERA_LIFT while agent 2 raises the steak by `meat_lift`."""
    ex.move({
        CAMERA_LEFT: shifted(grasps[CAMERA_LEFT], dz=CAMERA_LIFT),
        CAMERA_RIGHT: shifted(grasps[CAMERA_RIGHT], dz=CAMERA_LIFT),
        MEAT: shifted(grasps[MEAT], dz=meat_lift),
    }, "lift camera and steak")
