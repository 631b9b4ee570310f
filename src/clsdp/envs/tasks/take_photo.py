"""TakePhoto-rf: two arms lift the camera, one holds the steak before it, one presses the shutter."""

from __future__ import annotations

import numpy as np
import torch
from mani_skill.utils.registration import register_env

from clsdp.envs.base import Q_HIGH, Q_RAISED, ArmMount, HeadCamera
from clsdp.envs.tasks.camera_scene import CameraSceneEnv

BUTTON_XY_TOLERANCE = 0.035
PRESS_DEPTH = 0.02
"""The presser's TCP must come within this height above the top of the button."""
HOLD_DISTANCE = 0.08
"""The steak centre must stay this close (3D) to panda-2's TCP: it is still held."""
SHUTTER_AGENT, MEAT_AGENT = 3, 2


@register_env("TakePhoto-rf", max_episode_steps=1500)
class TakePhotoEnv(CameraSceneEnv):
    """
    **Task Description:** panda-0 and panda-1 lift the camera by its end tabs, panda-2 holds the
    steak in front of the lens, and panda-3 presses the shutter button from above.

    The camera-lifting arms stand at y = +-0.75 (the original: +-0.85), which keeps the far
    grip tab inside the Panda's comfortable reach for every pedestal position, and start from
    `Q_RAISED` (hand 0.33 m high) so that their fingers never start inside the camera.

    **Randomizations:** pedestal (and camera) x ~ U[-0.05, 0.05), y ~ U[-0.10, 0.10); steak
    x ~ U[0.45, 0.60), y ~ U[-0.40, -0.20).

    **Success Conditions:** camera and steak above 0.20 m; panda-3's TCP within 3.5 cm (xy) of
    the button and at most 2 cm above its top (pressed); the steak within 8 cm (3D) of panda-2's
    TCP (held); the camera upright and the steak in front of the lens. `success_original` is the
    original xy-only button check plus the two heights.
    """

    TASK_NAME = "TakePhoto"
    ARM_MOUNTS = (
        ArmMount((0.0, -0.75), np.pi / 2, Q_RAISED),
        ArmMount((0.0, 0.75), -np.pi / 2, Q_RAISED),
        ArmMount((1.0, 0.0), np.pi),
        ArmMount((-0.6, 0.0), 0.0, Q_HIGH),
    )
    HEAD_CAMERAS = {
        "head_camera_agent0": HeadCamera(p=(-0.517379, -0.825534, 0.544694), q=(0.973373, -0.0263478, 0.148767, 0.172391), near=0.1, far=100),
        "head_camera_agent1": HeadCamera(p=(0.562348, 0.785704, 0.555279), q=(0.161394, 0.131976, 0.0217843, -0.977783), near=0.1, far=100),
        "head_camera_agent2": HeadCamera(p=(0.827632, -0.75711, 0.520754), q=(0.692724, -0.0746079, 0.0724179, 0.713668), near=0.1, far=100),
        "head_camera_agent3": HeadCamera(p=(-0.70417, 0.458536, 0.606336), q=(0.871062, 0.053639, 0.0976719, -0.478366), near=0.1, far=100),
        "head_camera_global": HeadCamera(p=(0.672536, -0.794409, 0.694811), q=(0.42276, -0.258701, 0.127348, 0.859145), near=0.1, far=100),
    }
    RENDER_CAMERA = HeadCamera(eye=(0.6, 0.7, 0.6), target=(0.0, 0.0, 0.35))
    MEAT_X_RANGE = (0.45, 0.60)
    MEAT_Y_RANGE = (-0.40, -0.20)

    def button_top(self) -> torch.Tensor:
        """(num_envs, 3) world position of the centre of the shutter button's top face."""
        g = self.camera_geometry
        return self.camera_point((*g.button_offset, g.button_top_z))

    def evaluate(self) -> dict[str, torch.Tensor]:
        info = self.scene_conditions()
        tcp = self.tcp_position(SHUTTER_AGENT)
        button = self.button_top()
        over_button = ((tcp[:, :2] - button[:, :2]).abs() < BUTTON_XY_TOLERANCE).all(dim=1)
        pressed = over_button & (tcp[:, 2] - button[:, 2] < PRESS_DEPTH)
        held = torch.linalg.norm(self.meat.pose.p - self.tcp_position(MEAT_AGENT), dim=1) < HOLD_DISTANCE
        lifted = info["camera_lifted"] & info["meat_lifted"]
        info.update(
            button_reached=over_button,
            button_pressed=pressed,
            meat_held=held,
            success_original=lifted & over_button,
            success=lifted & pressed & held & info["camera_upright"] & info["meat_in_front_of_lens"],
        )
        return info
