"""TwoRobotsStackCube-rf and ThreeRobotsStackCube-rf: build a cube tower on a target, in turn."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import torch
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.actor import Actor

from clsdp.envs.base import ArmMount, HeadCamera, MultiArmTableEnv
from clsdp.envs.objects import (
    CUBE_BLUE,
    CUBE_GREEN,
    CUBE_HALF_SIZE,
    CUBE_RED,
    GOAL_DISC_Q,
    build_cube,
    build_goal_disc,
)

STACK_XY_TOLERANCE = float(np.linalg.norm([CUBE_HALF_SIZE, CUBE_HALF_SIZE])) + 0.005
STACK_Z_TOLERANCE = 0.005
LIFT_HEIGHT = 0.03
"""A grasped cube counts as lifted once its bottom is this far above the table (phase tables only)."""

CubeRange = tuple[tuple[float, float], tuple[float, float]]
"""((x_low, x_high), (y_low, y_high)) of a cube's initial centre."""


def is_stacked(top: torch.Tensor, bottom: torch.Tensor) -> torch.Tensor:
    """(B,) bool: cube centre `top` (B, 3) rests on cube centre `bottom` (B, 3)."""
    offset = top - bottom
    xy_ok = torch.linalg.norm(offset[:, :2], dim=1) <= STACK_XY_TOLERANCE
    z_ok = (offset[:, 2] - 2 * CUBE_HALF_SIZE).abs() <= STACK_Z_TOLERANCE
    return xy_ok & z_ok


class StackCubesEnv(MultiArmTableEnv):
    """Agent i carries cube i; cube 0 goes on the goal, cube i on cube i-1, in that order."""

    CUBE_COLORS: ClassVar[tuple[tuple[float, ...], ...]] = (CUBE_BLUE, CUBE_GREEN, CUBE_RED)
    CUBE_RANGES: ClassVar[tuple[CubeRange, ...]]
    GOAL_X_RANGE: ClassVar[tuple[float, float]]
    GOAL_RADIUS: ClassVar[float]

    def _build_objects(self) -> None:
        names = ("cubeA", "cubeB", "cubeC")[: self.num_agents]
        self.cubes = [build_cube(self.scene, name, color) for name, color in zip(names, self.CUBE_COLORS, strict=False)]
        self.goal = build_goal_disc(self.scene, self.GOAL_RADIUS)

    def task_actors(self) -> dict[str, Actor]:
        return {**{cube.name: cube for cube in self.cubes}, "goal_region": self.goal}

    def _initialize_objects(self, env_idx: torch.Tensor) -> None:
        b = len(env_idx)
        goal_x = self.episode_uniform(env_idx, [self.GOAL_X_RANGE[0]], [self.GOAL_X_RANGE[1]])
        goal_p = torch.cat([goal_x, torch.zeros(b, 1, device=self.device), torch.full((b, 1), 1e-3, device=self.device)], dim=1)
        self.place_actor(self.goal, goal_p, torch.tensor(GOAL_DISC_Q, device=self.device).repeat(b, 1))
        for cube, ((x0, x1), (y0, y1)) in zip(self.cubes, self.CUBE_RANGES, strict=True):
            xy = self.episode_uniform(env_idx, [x0, y0], [x1, y1])
            p = torch.cat([xy, torch.full((b, 1), CUBE_HALF_SIZE, device=self.device)], dim=1)
            self.place_actor(cube, p, self.episode_yaw_quaternions(env_idx))

    def evaluate(self) -> dict[str, torch.Tensor]:
        goal_xy = self.goal.pose.p[:, :2]
        info: dict[str, torch.Tensor] = {}
        names = [cube.name for cube in self.cubes]
        success = torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
        on_goal, released, stacked = [], [], []
        for i, cube in enumerate(self.cubes):
            on_goal.append(torch.linalg.norm(cube.pose.p[:, :2] - goal_xy, dim=1) < self.GOAL_RADIUS)
            released.append(~self.is_grasping(i, cube))
            info[f"{names[i]}_over_goal"] = on_goal[i]
            info[f"{names[i]}_released"] = released[i]
            info[f"{names[i]}_grasped"] = ~released[i]
            info[f"{names[i]}_lifted"] = ~released[i] & (cube.pose.p[:, 2] - CUBE_HALF_SIZE > LIFT_HEIGHT)
            success &= on_goal[i] & released[i]
            if i > 0:
                stacked.append(is_stacked(cube.pose.p, self.cubes[i - 1].pose.p))
                info[f"{names[i]}_on_{names[i - 1]}"] = stacked[-1]
                placed = stacked[-1]
            else:
                placed = on_goal[i] & ((cube.pose.p[:, 2] - CUBE_HALF_SIZE).abs() < STACK_Z_TOLERANCE)
            info[f"{names[i]}_placed"] = placed & released[i]
            success &= placed
        info["success"] = success
        info["success_original"] = self.original_success(on_goal, released, stacked)
        return info

    def original_success(self, on_goal: list[torch.Tensor], released: list[torch.Tensor],
                         stacked: list[torch.Tensor]) -> torch.Tensor:
        """RoboFactory's check (shared/design/robofactory-tasks.md) from the per-cube conditions:
        `on_goal[i]`, `released[i]` (by its own arm) and `stacked[i - 1]` (cube i on cube i - 1)."""
        raise NotImplementedError


@register_env("TwoRobotsStackCube-rf", max_episode_steps=500)
class TwoRobotsStackCubeEnv(StackCubesEnv):
    """
    **Task Description:** panda-0 puts the blue cube A on the target disc; panda-1 then stacks the
    green cube B on top of it.

    **Randomizations:** goal x ~ U[0.05, 0.15), y = 0; A x ~ U[-0.05, 0.05), y ~ U[-0.20, -0.10);
    B x ~ U[-0.05, 0.05), y ~ U[0.10, 0.20); both cubes get a yaw ~ U[0, 2 pi).

    **Success Conditions:** A lies on the table within 0.11 m (xy) of the goal centre; B rests
    on A (xy offset <= 0.0333 m, height offset 0.04 +- 0.005 m); neither arm still grasps its
    cube.
    """

    TASK_NAME = "TwoRobotsStackCube"
    ARM_MOUNTS = (ArmMount((0.0, -0.75), np.pi / 2), ArmMount((0.0, 0.75), -np.pi / 2))
    HEAD_CAMERAS = {
        "head_camera_agent0": HeadCamera(eye=(-0.5, 0.115, 0.4), target=(0.0, -0.235, 0.1)),
        "head_camera_agent1": HeadCamera(eye=(0.5, -0.115, 0.4), target=(0.0, 0.235, 0.1)),
        "head_camera_global": HeadCamera(p=(0.553884, 0.0884931, 0.477073), q=(0.0190398, 0.183913, 0.00350626, -0.982752)),
    }
    CUBE_RANGES = (((-0.05, 0.05), (-0.20, -0.10)), ((-0.05, 0.05), (0.10, 0.20)))
    GOAL_X_RANGE = (0.05, 0.15)
    GOAL_RADIUS = 0.11

    def original_success(self, on_goal: list[torch.Tensor], released: list[torch.Tensor],
                         stacked: list[torch.Tensor]) -> torch.Tensor:
        """B on A, A near the goal, both released; A need not lie on the table."""
        return stacked[0] & on_goal[0] & released[0] & released[1]


@register_env("ThreeRobotsStackCube-rf", max_episode_steps=800)
class ThreeRobotsStackCubeEnv(StackCubesEnv):
    """
    **Task Description:** the three arms pick up three cubes, then build the tower blue (A),
    green (B), red (C) on the target, one arm at a time.

    **Randomizations:** goal fixed at (-0.05, 0); A x ~ U[-0.025, 0.025), y ~ U[-0.165, -0.115);
    B x ~ U[-0.025, 0.025), y ~ U[0.115, 0.165); C x ~ U[0.185, 0.235), y ~ U[-0.05, 0); every
    cube gets a yaw ~ U[0, 2 pi).

    **Success Conditions:** A on the table, B on A and C on B (same tolerances as two-robot
    stacking), all three within 0.12 m (xy) of the goal centre, and no arm still grasps its cube
    (each cube checked against its own arm, fixing the original's agent-0 check for C).

    Unlike the original, where all four cameras share one pose, each agent's head camera looks
    at its own working area from behind its shoulder; the global camera keeps the original view.
    """

    TASK_NAME = "ThreeRobotsStackCube"
    ARM_MOUNTS = (
        ArmMount((0.0, -0.8), np.pi / 2),
        ArmMount((0.0, 0.8), -np.pi / 2),
        ArmMount((0.8, 0.0), np.pi),
    )
    HEAD_CAMERAS = {
        "head_camera_agent0": HeadCamera(eye=(-0.5, 0.115, 0.4), target=(0.0, -0.235, 0.1)),
        "head_camera_agent1": HeadCamera(eye=(0.5, -0.115, 0.4), target=(0.0, 0.235, 0.1)),
        "head_camera_agent2": HeadCamera(eye=(0.35, -0.55, 0.45), target=(0.05, 0.0, 0.05)),
        "head_camera_global": HeadCamera(eye=(-0.5, 0.0, 0.4), target=(0.0, 0.0, 0.1)),
    }
    CUBE_RANGES = (
        ((-0.025, 0.025), (-0.165, -0.115)),
        ((-0.025, 0.025), (0.115, 0.165)),
        ((0.185, 0.235), (-0.05, 0.0)),
    )
    GOAL_X_RANGE = (-0.05, -0.05)
    GOAL_RADIUS = 0.12

    def original_success(self, on_goal: list[torch.Tensor], released: list[torch.Tensor],
                         stacked: list[torch.Tensor]) -> torch.Tensor:
        """B on A and C on B, B and C near the goal (A unchecked), A and B released by their arms and C
        checked against panda-0 (the original's slip), so C may still be in panda-2's hand."""
        return stacked[0] & stacked[1] & on_goal[1] & on_goal[2] & released[0] & released[1] \
            & ~self.is_grasping(0, self.cubes[2])
