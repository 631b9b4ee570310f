"""LiftBarrier-rf: two arms lift a long barrier together, keeping it level."""

from __future__ import annotations

import numpy as np
import torch
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.actor import Actor
from transforms3d.euler import euler2quat

from clsdp.envs.base import ArmMount, HeadCamera, MultiArmTableEnv
from clsdp.envs.objects import BarrierGeometry, build_barrier

BARRIER_X_RANGE = (-0.15, 0.15)
BARRIER_Y_RANGE = (-0.025, 0.025)
LIFT_HEIGHT = 0.15
"""The barrier origin and both hand-holds must be this high above the table."""
MAX_END_HEIGHT_GAP = 0.05
"""Level: the two hand-holds may differ in height by at most this much (about 6.5 degrees)."""
REACH_DISTANCE = 0.05
"""Progress only: a TCP within this distance of its hand-hold has reached it."""


@register_env("LiftBarrier-rf", max_episode_steps=500)
class LiftBarrierEnv(MultiArmTableEnv):
    """
    **Task Description:** two arms on opposite sides grasp the ends of a long, light barrier and
    lift it together.

    **Randomizations:** barrier position x ~ U[-0.15, 0.15), y ~ U[-0.025, 0.025); its long axis
    is along world y (fixed yaw).

    **Success Conditions:** the barrier origin is above 0.15 m (the original check) **and** both
    hand-holds are above 0.15 m **and** they differ in height by less than 5 cm (level). A
    one-arm lift tilts the barrier and fails.

    **Progress conditions** (reported, not part of success): `both_reached` (each TCP within 5 cm
    of its hand-hold), `both_grasped` (each gripper grasps the barrier, ManiSkill's contact test).
    """

    TASK_NAME = "LiftBarrier"
    ARM_MOUNTS = (ArmMount((0.0, -0.75), np.pi / 2), ArmMount((0.0, 0.75), -np.pi / 2))
    HEAD_CAMERAS = {
        "head_camera_agent0": HeadCamera(eye=(-0.5, 0.115, 0.4), target=(0.0, -0.235, 0.1)),
        "head_camera_agent1": HeadCamera(eye=(0.5, -0.115, 0.4), target=(0.0, 0.235, 0.1)),
        "head_camera_global": HeadCamera(p=(0.538897, 0.0328311, 0.7419), q=(0.00132558, -0.278757, 0.00042972, 0.960361)),
    }
    RENDER_CAMERA = HeadCamera(eye=(0.6, 0.7, 0.6), target=(0.0, 0.0, 0.1))
    geometry = BarrierGeometry()

    def _build_objects(self) -> None:
        self.barrier = build_barrier(self.scene, self.geometry)

    def task_actors(self) -> dict[str, Actor]:
        return {"barrier": self.barrier}

    def _initialize_objects(self, env_idx: torch.Tensor) -> None:
        b = len(env_idx)
        xy = self.episode_uniform(env_idx, [BARRIER_X_RANGE[0], BARRIER_Y_RANGE[0]], [BARRIER_X_RANGE[1], BARRIER_Y_RANGE[1]])
        p = torch.cat([xy, torch.full((b, 1), 0.0005, device=self.device)], dim=1)
        q = torch.tensor(euler2quat(0, 0, np.pi / 2), dtype=torch.float32, device=self.device).repeat(b, 1)
        self.place_actor(self.barrier, p, q)

    def grasp_points(self) -> torch.Tensor:
        """(num_envs, 2, 3) world positions of the two hand-holds (agent 0's end first)."""
        g = self.geometry
        local = torch.tensor([[-g.grasp_x, 0, g.rail_height], [g.grasp_x, 0, g.rail_height]], device=self.device)
        rot = self.barrier.pose.to_transformation_matrix()[:, :3, :3]  # (B, 3, 3)
        return self.barrier.pose.p[:, None] + torch.einsum("bij,kj->bki", rot, local)

    def evaluate(self) -> dict[str, torch.Tensor]:
        ends_z = self.grasp_points()[..., 2]  # (B, 2)
        origin_lifted = self.barrier.pose.p[:, 2] > LIFT_HEIGHT
        ends_lifted = (ends_z > LIFT_HEIGHT).all(dim=1)
        level = (ends_z[:, 0] - ends_z[:, 1]).abs() < MAX_END_HEIGHT_GAP
        holds = self.grasp_points()  # (B, 2, 3)
        reached = torch.stack([(self.tcp_position(i) - holds[:, i]).norm(dim=-1) < REACH_DISTANCE for i in range(2)], 1)
        grasped = torch.stack([self.is_grasping(i, self.barrier) for i in range(2)], dim=1)
        return {
            "both_reached": reached.all(dim=1),
            "both_grasped": grasped.all(dim=1),
            "success": origin_lifted & ends_lifted & level,
            "success_original": origin_lifted,
            "barrier_lifted": origin_lifted,
            "ends_lifted": ends_lifted,
            "barrier_level": level,
        }
