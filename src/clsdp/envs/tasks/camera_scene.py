"""The scene shared by CameraAlignment and TakePhoto: a camera on a pedestal and a steak."""

from __future__ import annotations

from typing import ClassVar

import torch
from mani_skill.utils.structs.actor import Actor

from clsdp.envs.base import MultiArmTableEnv
from clsdp.envs.objects import (
    PEDESTAL_CENTER_Z,
    PEDESTAL_HALF_SIZE,
    CameraGeometry,
    MeatGeometry,
    build_camera_prop,
    build_meat,
    build_pedestal,
)

PEDESTAL_X_RANGE = (-0.05, 0.05)
PEDESTAL_Y_RANGE = (-0.10, 0.10)
LIFT_HEIGHT = 0.20
"""Camera origin and steak centre must be higher than this (the original threshold)."""
MAX_CAMERA_TILT = 0.26
"""Radians (15 degrees): how far the camera's up axis may lean from world z."""
IN_FRONT_X = (0.03, 0.6)
"""Steak distance along the lens axis from the lens centre (m)."""
IN_FRONT_YZ = 0.2
"""Largest steak offset (m) across the lens axis, sideways or vertically."""


class CameraSceneEnv(MultiArmTableEnv):
    """Adds pedestal, camera prop and steak; subclasses set the steak's range and mass."""

    MEAT_X_RANGE: ClassVar[tuple[float, float]]
    MEAT_Y_RANGE: ClassVar[tuple[float, float]]
    MEAT_MASS: ClassVar[float] = 0.1
    camera_geometry = CameraGeometry()
    meat_geometry = MeatGeometry()

    def _build_objects(self) -> None:
        self.pedestal = build_pedestal(self.scene)
        self.camera = build_camera_prop(self.scene, self.camera_geometry)
        self.meat = build_meat(self.scene, self.MEAT_MASS, self.meat_geometry)

    def task_actors(self) -> dict[str, Actor]:
        return {"pedestal": self.pedestal, "camera": self.camera, "meat": self.meat}

    def _initialize_objects(self, env_idx: torch.Tensor) -> None:
        b = len(env_idx)
        xy = self.episode_uniform(env_idx, [PEDESTAL_X_RANGE[0], PEDESTAL_Y_RANGE[0]], [PEDESTAL_X_RANGE[1], PEDESTAL_Y_RANGE[1]])
        ones = torch.ones(b, 1, device=self.device)
        self.place_actor(self.pedestal, torch.cat([xy, ones * PEDESTAL_CENTER_Z], dim=1))
        self.place_actor(self.camera, torch.cat([xy, ones * (PEDESTAL_CENTER_Z + PEDESTAL_HALF_SIZE)], dim=1))
        meat_xy = self.episode_uniform(env_idx, [self.MEAT_X_RANGE[0], self.MEAT_Y_RANGE[0]], [self.MEAT_X_RANGE[1], self.MEAT_Y_RANGE[1]])
        self.place_actor(self.meat, torch.cat([meat_xy, ones * self.meat_geometry.half_size[2]], dim=1))

    def camera_point(self, local: tuple[float, float, float]) -> torch.Tensor:
        """(num_envs, 3) world position of a point given in the camera prop's local frame."""
        rot = self.camera.pose.to_transformation_matrix()[:, :3, :3]
        return self.camera.pose.p + rot @ torch.tensor(local, device=self.device)

    def lens_center(self) -> torch.Tensor:
        g = self.camera_geometry
        return self.camera_point((g.lens_x, 0.0, g.body_half_size[2]))

    def scene_conditions(self) -> dict[str, torch.Tensor]:
        """Lifted camera and steak, camera upright, steak in front of the lens; each (B,) bool."""
        rot = self.camera.pose.to_transformation_matrix()[:, :3, :3]  # (B, 3, 3)
        meat_in_lens = torch.einsum("bji,bj->bi", rot, self.meat.pose.p - self.lens_center())  # (B, 3)
        in_front = (meat_in_lens[:, 0] > IN_FRONT_X[0]) & (meat_in_lens[:, 0] < IN_FRONT_X[1])
        centred = (meat_in_lens[:, 1:].abs() < IN_FRONT_YZ).all(dim=1)
        return {
            "camera_lifted": self.camera.pose.p[:, 2] > LIFT_HEIGHT,
            "meat_lifted": self.meat.pose.p[:, 2] > LIFT_HEIGHT,
            "camera_upright": rot[:, 2, 2] > torch.cos(torch.tensor(MAX_CAMERA_TILT)),
            "meat_in_front_of_lens": in_front & centred,
        }
