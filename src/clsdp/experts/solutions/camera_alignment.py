"""CameraAlignment: two arms lift the camera by its tabs while the third raises the steak."""

from __future__ import annotations

from clsdp.experts.executor import MultiArmExecutor
from clsdp.experts.solutions.camera_scene import grasp_camera_and_meat, lift_camera_and_meat

MEAT_LIFT = 0.25


def solve(ex: MultiArmExecutor) -> None:
    lift_camera_and_meat(ex, grasp_camera_and_meat(ex), MEAT_LIFT)
    ex.hold(10)
