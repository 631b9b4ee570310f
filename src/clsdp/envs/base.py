"""MultiArmTableEnv: N Panda arms on one table, one fixed head camera per agent plus a global one.

Every task subclasses this env and declares its arm mounts, cameras, objects, randomization and
success. The env gives two views of the world, which later stages keep strictly apart:

- `local_observation(obs, i)`: agent i's own head-camera RGB, its own qpos and the shared
  instruction string (what a decentralized policy sees at deployment), plus that camera's depth
  and parameters when the obs mode has depth;
- `privileged_state()`: every agent's qpos and every object's pose (training-time only).

All episode randomness (layout and instruction) comes from ManiSkill's seeded per-env episode
RNG, so ``reset(seed=s)`` alone fixes an episode. Physics runs at 100 Hz with 20 Hz control in
every task, and shadows are off by default in demos and evaluation alike. `workspace_box` is the
region above the table that point clouds keep (the demo depth replay records it for the dataset).
``global_camera=False`` leaves the global head camera out of the sensors: no policy reads it (the
datasets hold the agents' cameras only), and rendering it is a quarter to a third of a step
(`clsdp bench env`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import sapien
import torch
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.structs.actor import Actor
from mani_skill.utils.structs.pose import Pose
from mani_skill.utils.structs.types import SimConfig
from transforms3d.euler import euler2quat

from clsdp.constants import (
    ACTION_DIM,
    GLOBAL_CAMERA,
    INSTRUCTION,
    OBS_CAMERA_INTRINSIC,
    OBS_CAMERA_POSE,
    OBS_DEPTH,
    OBS_IMAGE,
    OBS_STATE,
    agent_camera,
    agent_uid,
)
from clsdp.envs import instructions
from clsdp.envs.objects import build_table_and_floor
from clsdp.envs.render_profile import RENDER_PROFILES, RenderProfile, panda_agent_class
from clsdp.geometry import SENSOR_DEPTH_SCALE, camera_from_sensor

Q_REST = (0.0, np.pi / 8, 0.0, -5 * np.pi / 8, 0.0, 3 * np.pi / 4, np.pi / 4)
"""ManiSkill's Panda "rest" keyframe (7 arm joints)."""
Q_LOW = (0.0, np.pi / 8, 0.0, -3 * np.pi / 4, 0.0, 3 * np.pi / 4, np.pi / 4)
Q_HIGH = (0.0, np.pi / 8, 0.0, -3 * np.pi / 8, 0.0, 3 * np.pi / 4, np.pi / 4)
Q_RAISED = (0.0, -0.3, 0.0, -2.4, 0.0, 2.1, np.pi / 4)
"""TCP 0.45 m in front of the base at z = 0.33, pointing down: clear of a camera on its pedestal."""
GRIPPER_OPEN = 0.04
CAMERA_WIDTH, CAMERA_HEIGHT = 320, 240
CAMERA_FOVY = np.pi / 2
PANDA_REACH = 0.855
"""Panda's maximum reach (m) from its base: the default workspace box spans every arm's reach."""
WORKSPACE_HEIGHT = (0.01, 1.0)
"""z range (m) of the workspace box: from 1 cm above the table top (drops the table, whose depth is
quantized to 1 mm) to 1 m above it."""


@dataclass(frozen=True)
class ArmMount:
    """Where one Panda stands: base position on the table top, yaw, initial arm joints."""

    xy: tuple[float, float]
    yaw: float
    init_qpos: tuple[float, ...] = Q_REST

    @property
    def pose(self) -> sapien.Pose:
        return sapien.Pose(p=[self.xy[0], self.xy[1], 0.0], q=euler2quat(0, 0, self.yaw))


@dataclass(frozen=True)
class HeadCamera:
    """A world-fixed camera given by look-at (eye, target) or by a SAPIEN pose (p, wxyz q)."""

    eye: tuple[float, float, float] | None = None
    target: tuple[float, float, float] | None = None
    p: tuple[float, float, float] | None = None
    q: tuple[float, float, float, float] | None = None
    near: float = 0.01
    far: float = 10.0

    def pose(self) -> sapien.Pose:
        if self.eye is not None and self.target is not None:
            return sapien_utils.look_at(list(self.eye), list(self.target)).sp
        return sapien.Pose(p=list(self.p), q=list(self.q))


class MultiArmTableEnv(BaseEnv):
    """Base class of the RoboFactory-style tasks; see the module docstring."""

    TASK_NAME: ClassVar[str]
    ARM_MOUNTS: ClassVar[tuple[ArmMount, ...]]
    HEAD_CAMERAS: ClassVar[dict[str, HeadCamera]]
    """Sensor uid -> camera; must hold `head_camera_agent<i>` for every agent and the global one."""
    RENDER_CAMERA: ClassVar[HeadCamera] = HeadCamera(eye=(1.4, 0.8, 0.75), target=(0.0, 0.1, 0.1))
    WORKSPACE: ClassVar[tuple[tuple[float, float, float], tuple[float, float, float]] | None] = None
    """A task's own workspace box ((x0, y0, z0), (x1, y1, z1)); None: every arm's reach (`workspace_box`)."""

    def __init__(
        self,
        *args: Any,
        render_profile: RenderProfile = "fast",
        instruction_split: instructions.Split = "train",
        global_camera: bool = True,
        **kwargs: Any,
    ):
        if render_profile not in RENDER_PROFILES:
            raise ValueError(f"render_profile must be one of {RENDER_PROFILES}, got {render_profile!r}")
        if instruction_split not in instructions.SPLITS:
            raise ValueError(f"instruction_split must be one of {instructions.SPLITS}, got {instruction_split!r}")
        self.render_profile = render_profile
        self.instruction_split = instruction_split
        self.global_camera = global_camera
        self._skip_next_sensor_data = False
        self.phrasings = instructions.phrasings(self.TASK_NAME, instruction_split)
        kwargs.setdefault("control_mode", "pd_joint_pos")
        agent_cls = panda_agent_class(render_profile)
        super().__init__(*args, robot_uids=tuple(agent_cls for _ in self.ARM_MOUNTS), **kwargs)

    # ------------------------------------------------------------------ configuration
    @property
    def num_agents(self) -> int:
        return len(self.ARM_MOUNTS)

    @property
    def workspace_box(self) -> np.ndarray:
        """(2, 3) float32 world box (min corner, max corner) that point clouds keep.

        The task's `WORKSPACE`, or by default the arm bases' xy range widened by `PANDA_REACH`
        and `WORKSPACE_HEIGHT` above the table top (z = 0): the arms and everything they can
        touch, without the table, the floor or anything beyond.
        """
        if self.WORKSPACE is not None:
            return np.asarray(self.WORKSPACE, np.float32)
        xy = np.array([mount.xy for mount in self.ARM_MOUNTS])  # (N, 2)
        low, high = WORKSPACE_HEIGHT
        return np.array([[*(xy.min(0) - PANDA_REACH), low], [*(xy.max(0) + PANDA_REACH), high]], np.float32)

    @property
    def _default_sim_config(self) -> SimConfig:
        return SimConfig(sim_freq=100, control_freq=20)

    @property
    def _default_sensor_configs(self) -> list[CameraConfig]:
        return [
            CameraConfig(uid, cam.pose(), CAMERA_WIDTH, CAMERA_HEIGHT, CAMERA_FOVY, cam.near, cam.far)
            for uid, cam in self.HEAD_CAMERAS.items() if self.global_camera or uid != GLOBAL_CAMERA
        ]

    @property
    def _default_human_render_camera_configs(self) -> CameraConfig:
        cam = self.RENDER_CAMERA
        return CameraConfig("render_camera", cam.pose(), 512, 512, 1.0, cam.near, 100)

    def _load_agent(self, options: dict) -> None:
        super()._load_agent(options, [mount.pose for mount in self.ARM_MOUNTS])

    def _load_scene(self, options: dict) -> None:
        self.table = build_table_and_floor(self.scene)
        self._build_objects()

    def _build_objects(self) -> None:
        """Create the task's actors (subclass hook)."""
        raise NotImplementedError

    # ------------------------------------------------------------------ episodes
    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        with torch.device(self.device):
            for mount, agent in zip(self.ARM_MOUNTS, self.agent.agents, strict=True):
                qpos = torch.tensor([*mount.init_qpos, GRIPPER_OPEN, GRIPPER_OPEN], dtype=torch.float32)
                agent.reset(qpos.repeat(len(env_idx), 1))
                agent.robot.set_pose(Pose.create_from_pq(list(mount.pose.p), list(mount.pose.q)))
            self._sample_instructions(env_idx)
            self._initialize_objects(env_idx)

    def _initialize_objects(self, env_idx: torch.Tensor) -> None:
        """Place the task's actors for the envs in `env_idx` (subclass hook)."""
        raise NotImplementedError

    def _sample_instructions(self, env_idx: torch.Tensor) -> None:
        if not hasattr(self, "instruction_ids"):  # first reset runs inside BaseEnv.__init__
            self.instruction_ids = np.zeros(self.num_envs, dtype=np.int64)
        draws = self._batched_episode_rng[env_idx].randint(0, len(self.phrasings))
        self.instruction_ids[env_idx.cpu().numpy()] = np.asarray(draws).reshape(-1)

    def episode_uniform(self, env_idx: torch.Tensor, low: list[float], high: list[float]) -> torch.Tensor:
        """Draw U[low, high) per env from the seeded episode RNG. Returns (len(env_idx), len(low))."""
        draws = self._batched_episode_rng[env_idx].uniform(low=low, high=high, size=(len(low),))
        return torch.as_tensor(np.asarray(draws), dtype=torch.float32, device=self.device).reshape(len(env_idx), len(low))

    def place_actor(self, actor: Actor, p: torch.Tensor, q: torch.Tensor | None = None) -> None:
        """Set `actor`'s pose (p: (b, 3), q: (b, 4) wxyz) and, if it is dynamic, zero its velocity."""
        actor.set_pose(Pose.create_from_pq(p, q))
        if actor.px_body_type == "dynamic":
            actor.set_linear_velocity(torch.zeros_like(p))
            actor.set_angular_velocity(torch.zeros_like(p))

    def episode_yaw_quaternions(self, env_idx: torch.Tensor) -> torch.Tensor:
        """(len(env_idx), 4) wxyz quaternions of a yaw ~ U[0, 2 pi) from the seeded episode RNG."""
        half_yaw = self.episode_uniform(env_idx, [0.0], [2 * np.pi])[:, 0] / 2
        zeros = torch.zeros_like(half_yaw)
        return torch.stack([torch.cos(half_yaw), zeros, zeros, torch.sin(half_yaw)], dim=1)

    @property
    def instructions(self) -> list[str]:
        """The instruction of each parallel env's current episode, shared by all its agents."""
        return [self.phrasings[i] for i in self.instruction_ids]

    # ------------------------------------------------------------------ stepping
    def step(self, action: Any):
        _check_action(action, self.num_agents)
        return super().step(action)

    def skip_sensor_data_once(self) -> None:
        """Leave the next observation (of the next `step`) without sensor data: no camera renders, and
        its `agent` and `extra` parts are as usual. For a step no policy reads: physics and later
        images do not depend on rendering, so the episode is the same."""
        self._skip_next_sensor_data = True

    def reset(self, *args: Any, **kwargs: Any):
        self._skip_next_sensor_data = False  # a reset's observation always renders
        return super().reset(*args, **kwargs)

    def _get_obs_with_sensor_data(self, info: dict, apply_texture_transforms: bool = True) -> dict:
        if self._skip_next_sensor_data:
            self._skip_next_sensor_data = False
            return self._get_obs_state_dict(info)
        return super()._get_obs_with_sensor_data(info, apply_texture_transforms)

    # ------------------------------------------------------------------ views
    def local_observation(self, obs: dict, agent_index: int) -> dict[str, Any]:
        """Agent `agent_index`'s own view of an `rgb` or `rgb+depth` observation.

        Returns {OBS_IMAGE: (num_envs, H, W, 3) uint8 own head camera, OBS_STATE: (num_envs, 9)
        own qpos, INSTRUCTION: list[str] of length num_envs}; with depth in the obs also
        OBS_DEPTH (num_envs, H, W) float32 metres (0 = no return), OBS_CAMERA_INTRINSIC
        (num_envs, 3, 3) OpenCV K and OBS_CAMERA_POSE (num_envs, 4, 4) OpenCV camera-to-world,
        of the same camera. Nothing of other agents.
        """
        self._check_agent_index(agent_index)
        if "sensor_data" not in obs:
            raise ValueError("observation has no sensor data: its step did not render (skip_sensor_data_once), "
                             "or the env's obs_mode is not 'rgb'")
        sensors = obs["sensor_data"]
        camera = agent_camera(agent_index)
        if camera not in sensors or "rgb" not in sensors[camera]:
            raise ValueError(f"observation has no RGB for {camera}; create the env with obs_mode='rgb'")
        view = {
            OBS_IMAGE: sensors[camera]["rgb"],
            OBS_STATE: obs["agent"][agent_uid(agent_index)]["qpos"],
            INSTRUCTION: self.instructions,
        }
        if "depth" in sensors[camera]:
            depth = sensors[camera]["depth"]  # (num_envs, H, W, 1) int16 mm
            params = obs["sensor_param"][camera]
            intrinsic, pose = camera_from_sensor(params["intrinsic_cv"].cpu().numpy(), params["cam2world_gl"].cpu().numpy())
            view[OBS_DEPTH] = depth[..., 0].float() * SENSOR_DEPTH_SCALE
            view[OBS_CAMERA_INTRINSIC] = torch.as_tensor(intrinsic, device=depth.device)
            view[OBS_CAMERA_POSE] = torch.as_tensor(pose, device=depth.device)
        return view

    def privileged_state(self) -> dict[str, torch.Tensor]:
        """Training-only state: `qpos` (num_envs, N, 9) of every agent, and each object's pose.

        Object poses are (num_envs, 7) raw poses (p, wxyz q) keyed ``pose/<actor name>``.
        """
        state = {"qpos": torch.stack([a.robot.get_qpos() for a in self.agent.agents], dim=1)}
        for name, actor in self.task_actors().items():
            state[f"pose/{name}"] = actor.pose.raw_pose
        return state

    def recorded_object_poses(self) -> torch.Tensor:
        """Training-only: every recorded object's pose (p, q), (num_envs, K * 7), in the column order
        a built dataset's `data/object_pose` has (the env state's actors, sorted by name, table
        excluded), so that the state-only diagnostic policy reads at run time what it trained on."""
        actors = self.get_state_dict()["actors"]
        return torch.cat([actors[name][:, :7] for name in sorted(actors) if name != "table"], dim=-1)

    def task_actors(self) -> dict[str, Actor]:
        """The task's movable objects by name (subclass hook)."""
        raise NotImplementedError

    def _get_obs_extra(self, info: dict) -> dict:
        # Privileged object poses only in state modes, so rgb policies cannot read them.
        if "state" not in self.obs_mode:
            return {}
        return {name: actor.pose.raw_pose for name, actor in self.task_actors().items()}

    def _check_agent_index(self, agent_index: int) -> None:
        if not isinstance(agent_index, (int, np.integer)) or not 0 <= agent_index < self.num_agents:
            raise IndexError(f"agent index {agent_index!r} out of range for {self.TASK_NAME} with {self.num_agents} agents")

    def tcp_position(self, agent_index: int) -> torch.Tensor:
        """(num_envs, 3) world position of agent `agent_index`'s TCP."""
        return self.agent.agents[agent_index].tcp.pose.p

    def is_grasping(self, agent_index: int, actor: Actor) -> torch.Tensor:
        """(num_envs,) bool: agent `agent_index` holds `actor` between both fingers."""
        return self.agent.agents[agent_index].is_grasping(actor)

    def compute_dense_reward(self, obs: Any, action: Any, info: dict) -> torch.Tensor:
        return torch.zeros(self.num_envs, device=self.device)

    def compute_normalized_dense_reward(self, obs: Any, action: Any, info: dict) -> torch.Tensor:
        return self.compute_dense_reward(obs, action, info)


def _check_action(action: Any, num_agents: int) -> None:
    """Raise a clear ValueError for a malformed or non-finite multi-agent action."""
    if not isinstance(action, dict):
        raise ValueError(f"action must be a dict keyed panda-0 ... panda-{num_agents - 1}, got {type(action).__name__}")
    expected = {agent_uid(i) for i in range(num_agents)}
    if set(action) != expected:
        raise ValueError(f"action keys {sorted(action)} do not match the agents {sorted(expected)}")
    for uid, value in action.items():
        array = value.detach().cpu().numpy() if isinstance(value, torch.Tensor) else np.asarray(value, dtype=np.float64)
        if array.shape[-1] != ACTION_DIM:
            raise ValueError(f"action[{uid!r}] has shape {array.shape}; the last dim must be {ACTION_DIM}")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"action[{uid!r}] contains NaN or inf: {array.tolist()}")


def camera_uids(num_agents: int, global_camera: bool = True) -> list[str]:
    """A task's head-camera sensor uids: one per agent, then the global camera (unless `global_camera` is False)."""
    return [agent_camera(i) for i in range(num_agents)] + [GLOBAL_CAMERA] * global_camera
