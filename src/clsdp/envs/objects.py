"""Scene objects of the six tasks, built from primitives (boxes and cylinders).

Each builder returns a ManiSkill `Actor` (batched over parallel envs) and documents its local
frame. All masses are realistic and inertias are computed by PhysX from the shapes (no locked
rotation axes, unlike the original mesh assets). Dimensions follow
shared/design/robofactory-tasks.md where it gives them and are tuned for the Panda gripper
(8 cm aperture) where it only suggests them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien
from mani_skill.envs.scene import ManiSkillScene
from mani_skill.utils.building import actors
from mani_skill.utils.structs.actor import Actor
from transforms3d.euler import euler2quat

TABLE_SIZE = (3.0225, 6.045, 0.9196)
"""Full size (x, y, z) of the table box whose top is the z = 0 working surface."""
TABLE_CENTER = (-0.12, 0.0, -0.4598)

WOOD = (0.62, 0.45, 0.29, 1.0)
STEEL = (0.55, 0.57, 0.6, 1.0)
POT_GREY = (0.42, 0.43, 0.45, 1.0)
MEAT_RED = (0.55, 0.18, 0.12, 1.0)
CAMERA_BLACK = (0.08, 0.08, 0.09, 1.0)
LENS_GREY = (0.5, 0.5, 0.52, 1.0)
BUTTON_RED = (0.85, 0.1, 0.1, 1.0)
CUBE_BLUE = (0.047, 0.165, 0.627, 1.0)
CUBE_GREEN = (0.0, 1.0, 0.0, 1.0)
CUBE_RED = (1.0, 0.0, 0.0, 1.0)
PEDESTAL_GREY = (0.5, 0.5, 0.5, 1.0)

# Rotates SAPIEN's x-axis cylinders so that their axis is world z.
_X_TO_Z = sapien.Pose(q=euler2quat(0, np.pi / 2, 0))


def _material(color: tuple[float, ...]) -> sapien.render.RenderMaterial:
    return sapien.render.RenderMaterial(base_color=list(color))


def _box(builder, center, half_size, color, density: float | None = None) -> None:
    """Add a box collider (when `density` is given) and its visual to `builder`."""
    pose = sapien.Pose(p=list(center))
    if density is not None:
        builder.add_box_collision(pose=pose, half_size=list(half_size), density=density)
    builder.add_box_visual(pose=pose, half_size=list(half_size), material=_material(color))


def _z_cylinder(builder, center, radius, height, color, density: float | None = None) -> None:
    """Add an upright cylinder (axis world z) collider and visual to `builder`."""
    pose = sapien.Pose(p=list(center)) * _X_TO_Z
    if density is not None:
        builder.add_cylinder_collision(pose=pose, radius=radius, half_length=height / 2, density=density)
    builder.add_cylinder_visual(pose=pose, radius=radius, half_length=height / 2, material=_material(color))


def build_table_and_floor(scene: ManiSkillScene) -> Actor:
    """The table (a kinematic box, top at z = 0) and a floor plane at the table's foot."""
    builder = scene.create_actor_builder()
    half = [s / 2 for s in TABLE_SIZE]
    builder.add_box_collision(pose=sapien.Pose(p=list(TABLE_CENTER)), half_size=half)
    builder.add_box_visual(pose=sapien.Pose(p=list(TABLE_CENTER)), half_size=half, material=_material(WOOD))
    builder.initial_pose = sapien.Pose()
    table = builder.build_kinematic(name="table")
    floor = scene.create_actor_builder()
    floor_pose = sapien.Pose(p=[0, 0, -TABLE_SIZE[2]], q=euler2quat(0, -np.pi / 2, 0))
    floor.add_plane_collision(pose=floor_pose)
    floor.add_box_visual(
        pose=sapien.Pose(p=[0, 0, -TABLE_SIZE[2] - 0.01]),
        half_size=[10, 10, 0.01],
        material=_material((0.35, 0.35, 0.38, 1.0)),
    )
    floor.initial_pose = sapien.Pose()
    floor.build_static(name="floor")
    return table


@dataclass(frozen=True)
class BarrierGeometry:
    """A long, light barrier; local frame: origin at the bottom centre, long axis local x."""

    rail_length: float = 0.53
    rail_half_width: float = 0.015
    rail_height: float = 0.074
    """Height of the top rail's centre above the barrier origin."""
    grasp_x: float = 0.222
    """Hand-holds on the rail at local x = +-grasp_x."""
    mass: float = 0.1


def build_barrier(scene: ManiSkillScene, geometry: BarrierGeometry = BarrierGeometry()) -> Actor:
    """Top rail + two end posts + two feet, one rigid body of `geometry.mass` kg."""
    g = geometry
    parts = [  # (centre, half size)
        ((0, 0, g.rail_height), (g.rail_length / 2, g.rail_half_width, g.rail_half_width)),
        ((0.25, 0, 0.03), (0.015, 0.015, 0.03)),
        ((-0.25, 0, 0.03), (0.015, 0.015, 0.03)),
        ((0.25, 0, 0.005), (0.02, 0.08, 0.005)),
        ((-0.25, 0, 0.005), (0.02, 0.08, 0.005)),
    ]
    volume = sum(8 * h[0] * h[1] * h[2] for _, h in parts)
    builder = scene.create_actor_builder()
    for center, half in parts:
        _box(builder, center, half, STEEL, density=g.mass / volume)
    builder.initial_pose = sapien.Pose(p=[0, 0, 0.01])
    return builder.build(name="barrier")


@dataclass(frozen=True)
class PotGeometry:
    """A pot on the table (immovable body) with a separate free lid that has a box handle.

    A flat handle (not a round knob) gives the finger pads face contact, so the hanging lid
    cannot swing about the line between the pads while it is held up.
    """

    inner_radius: float = 0.105
    rim_height: float = 0.12
    lid_radius: float = 0.125
    lid_thickness: float = 0.01
    handle_half_size: tuple[float, float, float] = (0.0125, 0.03, 0.02)
    """A box handle on top of the lid, long along local y, gripped across its 2.5 cm x width."""
    lid_mass: float = 0.06

    @property
    def lid_rest_z(self) -> float:
        """Height of the lid's origin (centre of the plate) when it rests on the rim."""
        return self.rim_height + self.lid_thickness / 2

    @property
    def handle_center_z(self) -> float:
        """Height of the handle centre above the lid origin."""
        return self.lid_thickness / 2 + self.handle_half_size[2]


def build_pot_body(scene: ManiSkillScene, geometry: PotGeometry = PotGeometry()) -> Actor:
    """Bottom disc + a ring of 16 wall boxes; kinematic, origin at the bottom centre."""
    g = geometry
    builder = scene.create_actor_builder()
    _z_cylinder(builder, (0, 0, 0.005), g.inner_radius + 0.01, 0.01, POT_GREY, density=1000)
    wall_radius = g.inner_radius + 0.005
    for k in range(16):
        angle = 2 * np.pi * k / 16
        pose = sapien.Pose(
            p=[wall_radius * np.cos(angle), wall_radius * np.sin(angle), g.rim_height / 2],
            q=euler2quat(0, 0, angle),
        )
        half = [0.005, wall_radius * np.tan(np.pi / 16) + 0.002, g.rim_height / 2]
        builder.add_box_collision(pose=pose, half_size=half)
        builder.add_box_visual(pose=pose, half_size=half, material=_material(POT_GREY))
    builder.initial_pose = sapien.Pose()
    return builder.build_kinematic(name="pot")


def build_pot_lid(scene: ManiSkillScene, geometry: PotGeometry = PotGeometry()) -> Actor:
    """Lid plate with a box handle on top; origin at the plate centre."""
    g = geometry
    builder = scene.create_actor_builder()
    plate_volume = np.pi * g.lid_radius**2 * g.lid_thickness
    density = g.lid_mass / plate_volume
    _z_cylinder(builder, (0, 0, 0), g.lid_radius, g.lid_thickness, POT_GREY, density=density)
    _box(builder, (0, 0, g.handle_center_z), g.handle_half_size, STEEL, density=200)
    builder.initial_pose = sapien.Pose(p=[0, 0, g.lid_rest_z])
    return builder.build(name="pot_lid")


@dataclass(frozen=True)
class MeatGeometry:
    """A steak: a flat box lying with its long side along local x."""

    half_size: tuple[float, float, float] = (0.055, 0.03, 0.0125)


def build_meat(scene: ManiSkillScene, mass: float, geometry: MeatGeometry = MeatGeometry()) -> Actor:
    """The steak as one box of `mass` kg; origin at its centre."""
    hx, hy, hz = geometry.half_size
    builder = scene.create_actor_builder()
    builder.add_box_collision(half_size=[hx, hy, hz], density=mass / (8 * hx * hy * hz))
    builder.add_box_visual(half_size=[hx, hy, hz], material=_material(MEAT_RED))
    builder.initial_pose = sapien.Pose(p=[0, 0, hz])
    return builder.build(name="meat")


@dataclass(frozen=True)
class CameraGeometry:
    """A photo camera; world-aligned local frame, origin at the bottom centre, lens along +x.

    Its long side is local y. Two grip tabs stick out of the top of both ends (at local
    y = +-tab_y) so that two arms can close on them; the shutter button sits on the top face.
    """

    body_half_size: tuple[float, float, float] = (0.045, 0.11, 0.06)
    tab_y: float = 0.135
    tab_z: float = 0.105
    tab_half_size: tuple[float, float, float] = (0.015, 0.025, 0.015)
    lens_x: float = 0.07
    lens_radius: float = 0.03
    button_offset: tuple[float, float] = (0.02, -0.04)
    """Shutter button centre (x, y) on the top face, relative to the origin. Nearer the middle
    than the original's (0.035, -0.09), so that the pressing hand clears the hand on the tab."""
    button_radius: float = 0.01
    button_height: float = 0.01
    mass: float = 0.2

    @property
    def top_z(self) -> float:
        return 2 * self.body_half_size[2]

    @property
    def button_top_z(self) -> float:
        return self.top_z + self.button_height


def build_camera_prop(scene: ManiSkillScene, geometry: CameraGeometry = CameraGeometry()) -> Actor:
    """Body box, lens cylinder, two grip tabs and a shutter button; `geometry.mass` kg."""
    g = geometry
    bx, by, bz = g.body_half_size
    builder = scene.create_actor_builder()
    body_density = g.mass / (8 * bx * by * bz)
    _box(builder, (0, 0, bz), g.body_half_size, CAMERA_BLACK, density=body_density)
    for sign in (1, -1):
        _box(builder, (0, sign * g.tab_y, g.tab_z), g.tab_half_size, CAMERA_BLACK, density=body_density)
    lens_pose = sapien.Pose(p=[g.lens_x, 0, bz])
    builder.add_cylinder_collision(pose=lens_pose, radius=g.lens_radius, half_length=0.025, density=100)
    builder.add_cylinder_visual(pose=lens_pose, radius=g.lens_radius, half_length=0.025, material=_material(LENS_GREY))
    button_center = (*g.button_offset, g.top_z + g.button_height / 2)
    _z_cylinder(builder, button_center, g.button_radius, g.button_height, BUTTON_RED, density=100)
    builder.initial_pose = sapien.Pose(p=[0, 0, 0.1])
    return builder.build(name="camera")


PEDESTAL_HALF_SIZE = 0.06
PEDESTAL_CENTER_Z = 0.03
"""The pedestal cube is sunk 3 cm into the table: its top is at z = 0.09."""


def build_pedestal(scene: ManiSkillScene) -> Actor:
    """A kinematic grey cube (moved per episode, so not static) that the camera stands on."""
    return actors.build_cube(
        scene,
        half_size=PEDESTAL_HALF_SIZE,
        color=list(PEDESTAL_GREY),
        name="pedestal",
        body_type="kinematic",
        initial_pose=sapien.Pose(p=[0, 0, PEDESTAL_CENTER_Z]),
    )


CUBE_HALF_SIZE = 0.02


def build_cube(scene: ManiSkillScene, name: str, color: tuple[float, ...]) -> Actor:
    """A dynamic 4 cm cube (density 1000, 64 g)."""
    return actors.build_cube(
        scene, half_size=CUBE_HALF_SIZE, color=list(color), name=name,
        initial_pose=sapien.Pose(p=[0, 0, CUBE_HALF_SIZE]),
    )


GOAL_DISC_Q = tuple(euler2quat(0, np.pi / 2, 0))
"""Lays SAPIEN's x-axis target cylinders flat on the table."""


def build_goal_disc(scene: ManiSkillScene, radius: float) -> Actor:
    """The red/white target: visual only, kinematic, flat on the table."""
    return actors.build_red_white_target(
        scene, radius=radius, thickness=1e-4, name="goal_region", body_type="kinematic",
        add_collision=False, initial_pose=sapien.Pose(p=[0, 0, 1e-3], q=list(GOAL_DISC_Q)),
    )
