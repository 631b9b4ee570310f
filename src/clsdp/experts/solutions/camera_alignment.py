"""CameraAlignment: two arms lift the camera by its tabs while the third raises the steak."""

from __future__ import annotations

from clsdp.experts.executor import MultiArmExecutor
from clsdp.experts.poses import shifted
from clsdp.experts.solutions.camera_scene import CAMERA_LEFT, CAMERA_LIFT, CAMERA_RIGHT, MEAT, grasp_camera_and_meat

MEAT_LIFT = 0.25


def solve(ex: MultiArmExecutor) -> None:
    grasps = grasp_camera_and_meat(ex)
    ex.move({
        CAMERA_LEFT: shifted(grasps[CAMERA_LEFT], dz=CAMERA_LIFT),
        CAMERA_RIGHT: shifted(grasps[CAMERA_RIGHT], dz=CAMERA_LIFT),
        MEAT: shifted(grasps[MEAT], dz=MEAT_LIFT),
    }, "lift camera and steak")
    ex.hold(10)
