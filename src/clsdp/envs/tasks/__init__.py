"""Importing this package registers the six tasks with ManiSkill/gymnasium (ids `<Task>-rf`)."""

from clsdp.envs.tasks.camera_alignment import CameraAlignmentEnv
from clsdp.envs.tasks.lift_barrier import LiftBarrierEnv
from clsdp.envs.tasks.place_food import PlaceFoodEnv
from clsdp.envs.tasks.stack_cubes import ThreeRobotsStackCubeEnv, TwoRobotsStackCubeEnv
from clsdp.envs.tasks.take_photo import TakePhotoEnv

__all__ = [
    "CameraAlignmentEnv",
    "LiftBarrierEnv",
    "PlaceFoodEnv",
    "TakePhotoEnv",
    "ThreeRobotsStackCubeEnv",
    "TwoRobotsStackCubeEnv",
]
