"""CameraAlignment-rf: two arms lift a camera from its ends; a third holds a steak before it."""

from __future__ import annotations

import numpy as np
import torch
from mani_skill.utils.registration import register_env

from clsdp.envs.base import Q_RAISED, ArmMount, HeadCamera
from clsdp.envs.tasks.camera_scene import CameraSceneEnv


@register_env("CameraAlignment-rf", max_episode_steps=1500)
class CameraAlignmentEnv(CameraSceneEnv):
    """
    **Task Description:** panda-0 and panda-1 grasp the camera's end tabs and lift it off its
    pedestal; panda-2 picks up the steak and raises it in front of the lens.

    The camera-lifting arms stand at y = +-0.75 (the original: +-0.85), which keeps the far
    grip tab inside the Panda's comfortable reach for every pedestal position, and start from
    `Q_RAISED` (hand 0.33 m high) so that their fingers never start inside the camera.

    **Randomizations:** pedestal (and the camera on it) x ~ U[-0.05, 0.05), y ~ U[-0.10, 0.10);
    steak x ~ U[0.30, 0.40), y ~ U[-0.05, 0.05).

    **Success Conditions:** camera origin and steak above 0.20 m (the original check) **and** the
    camera upright (tilt < 15 degrees) **and** the steak in front of the lens (3-60 cm along
    the lens axis, within 20 cm across it).

    Unlike the original, where agents 0 and 1 share one camera pose, agent 1 gets its own view.
    """

    TASK_NAME = "CameraAlignment"
    ARM_MOUNTS = (
        ArmMount((0.0, -0.75), np.pi / 2, Q_RAISED),
        ArmMount((0.0, 0.75), -np.pi / 2, Q_RAISED),
        ArmMount((1.0, 0.0), np.pi),
    )
    HEAD_CAMERAS = {
        "head_camera_agent0": HeadCamera(eye=(-0.5, 0.0, 0.4), target=(0.0, 0.0, 0.1), near=0.1),
        "head_camera_agent1": HeadCamera(eye=(0.45, 0.45, 0.45), target=(0.0, 0.05, 0.1), near=0.1),
        "head_camera_agent2": HeadCamera(eye=(0.165, -0.5, 0.4), target=(0.485, 0.0, 0.1), near=0.1),
        "head_camera_global": HeadCamera(p=(0.418364, 0.465167, 0.492697), q=(0.435656, 0.249818, 0.127239, -0.855339), near=0.1),
    }
    RENDER_CAMERA = HeadCamera(p=(0.868396, 1.09695, 0.703708), q=(0.454605, 0.234498, 0.125406, -0.85007))
    MEAT_X_RANGE = (0.30, 0.40)
    MEAT_Y_RANGE = (-0.05, 0.05)

    def evaluate(self) -> dict[str, torch.Tensor]:
        info = self.scene_conditions()
        original = info["camera_lifted"] & info["meat_lifted"]
        info["success_original"] = original
        info["success"] = original & info["camera_upright"] & info["meat_in_front_of_lens"]
        return info
