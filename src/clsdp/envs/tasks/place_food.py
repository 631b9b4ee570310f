"""PlaceFood-rf: one arm lifts the pot lid and holds it, the other puts the steak in the pot."""

from __future__ import annotations

import numpy as np
import torch
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.actor import Actor

from clsdp.envs.base import Q_LOW, ArmMount, HeadCamera, MultiArmTableEnv
from clsdp.envs.objects import MeatGeometry, PotGeometry, build_meat, build_pot_body, build_pot_lid

POT_X_RANGE = (-0.15, 0.15)
POT_Y = 0.05
MEAT_OFFSET_Y = -0.25
"""The steak lies 25 cm in -y of the pot centre (towards agent 0)."""
MEAT_MASS = 0.2
IN_POT_RADIUS = 0.10
IN_POT_HEIGHT = 0.10
LID_LIFTED = 0.05
"""The lid counts as lifted when it is this far above its resting height."""


@register_env("PlaceFood-rf", max_episode_steps=500)
class PlaceFoodEnv(MultiArmTableEnv):
    """
    **Task Description:** panda-1 grasps the lid handle and lifts the lid off the pot; panda-0
    picks up the steak and drops it into the open pot.

    **Randomizations:** pot (and the steak with it) x ~ U[-0.15, 0.15); the steak lies 0.25 m in
    -y of the pot.

    **Success Conditions:** the steak centre is lower than 0.10 m and within 0.10 m (xy) of the
    pot centre (the original check) **and** panda-0 has released it. The lid must be off for the
    steak to get in; `lid_lifted` is reported but not required.
    """

    TASK_NAME = "PlaceFood"
    ARM_MOUNTS = (ArmMount((0.0, -0.75), np.pi / 2, Q_LOW), ArmMount((0.0, 0.75), -np.pi / 2, Q_LOW))
    HEAD_CAMERAS = {
        "head_camera_agent0": HeadCamera(eye=(-0.5, 0.115, 0.4), target=(0.0, -0.235, 0.1), near=0.1),
        "head_camera_agent1": HeadCamera(eye=(0.5, -0.115, 0.4), target=(0.0, 0.235, 0.1), near=0.1),
        "head_camera_global": HeadCamera(p=(0.538897, 0.0328311, 0.7419), q=(0.00132558, -0.278757, 0.00042972, 0.960361), near=0.1),
    }
    RENDER_CAMERA = HeadCamera(eye=(0.6, 0.7, 0.6), target=(0.0, 0.0, 0.2))
    pot_geometry = PotGeometry()
    meat_geometry = MeatGeometry()

    def _build_objects(self) -> None:
        self.pot = build_pot_body(self.scene, self.pot_geometry)
        self.lid = build_pot_lid(self.scene, self.pot_geometry)
        self.meat = build_meat(self.scene, MEAT_MASS, self.meat_geometry)

    def task_actors(self) -> dict[str, Actor]:
        return {"pot": self.pot, "pot_lid": self.lid, "meat": self.meat}

    def _initialize_objects(self, env_idx: torch.Tensor) -> None:
        b = len(env_idx)
        x = self.episode_uniform(env_idx, [POT_X_RANGE[0]], [POT_X_RANGE[1]])[:, 0]
        zeros = torch.zeros(b, device=self.device)
        self.place_actor(self.pot, torch.stack([x, zeros + POT_Y, zeros], dim=1))
        lid_z = zeros + self.pot_geometry.lid_rest_z
        self.place_actor(self.lid, torch.stack([x, zeros + POT_Y, lid_z], dim=1))
        meat_z = zeros + self.meat_geometry.half_size[2]
        self.place_actor(self.meat, torch.stack([x, zeros + POT_Y + MEAT_OFFSET_Y, meat_z], dim=1))

    def evaluate(self) -> dict[str, torch.Tensor]:
        offset = self.meat.pose.p - self.pot.pose.p
        in_pot = (offset[:, 2] < IN_POT_HEIGHT) & (torch.linalg.norm(offset[:, :2], dim=1) < IN_POT_RADIUS)
        released = ~self.is_grasping(0, self.meat)
        lid_lifted = self.lid.pose.p[:, 2] > self.pot_geometry.lid_rest_z + LID_LIFTED
        return {
            "success": in_pot & released,
            "success_original": in_pot,
            "meat_in_pot": in_pot,
            "meat_released": released,
            "meat_grasped": ~released,
            "lid_lifted": lid_lifted,
        }
