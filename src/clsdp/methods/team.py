"""A team of policies behind one interface, and the observation views each one may read.

A *decentralized* team holds one policy per agent; the runner hands agent i only its own head
camera, its own qpos and the shared instruction (`LOCAL_OBS_KEYS`, or the keys its method's spec
allows, e.g. its own camera's depth or point cloud), and refuses a policy that asks for more. A
*centralized* team holds one policy over every agent's camera and qpos that returns the joint
action. An *all-views* team holds one policy per agent that reads every agent's observation and
returns its own action (not decentralized). Images go through the same resize as the dataset
build; depth, camera matrices and point clouds through the same `clsdp.geometry` functions.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Collection
from typing import Any

import numpy as np
import torch

from clsdp.constants import (
    ACTION_DIM,
    AGENT_ID,
    GEOMETRY_OBS_KEYS,
    INSTRUCTION,
    LOCAL_OBS_KEYS,
    OBS_CAMERA_INTRINSIC,
    OBS_CAMERA_POSE,
    OBS_DEPTH,
    OBS_GLOBAL_POINT_CLOUD,
    OBS_IMAGE,
    OBS_POINT_CLOUD,
    OBS_STATE,
    PRIV_OBJECT_POSE,
    agent_uid,
)
from clsdp.data.images import resize_frames
from clsdp.geometry import agent_clouds, global_cloud, resize_depth, scale_intrinsic
from clsdp.models.parameters import total_parameters
from clsdp.models.policy import ChunkedPolicy

OWN_CAMERA_KEYS = (OBS_DEPTH, OBS_CAMERA_INTRINSIC, OBS_CAMERA_POSE, OBS_POINT_CLOUD)
"""Geometry keys computed from one agent's own head camera (everything but the global cloud)."""


def to_policy_image(rgb: torch.Tensor, size: int) -> torch.Tensor:
    """(B, H, W, 3) uint8 camera image -> (B, 3, size, size) float32 in [0, 1] (dataset resize)."""
    frames = resize_frames(rgb.cpu().numpy(), size)
    return torch.from_numpy(frames).permute(0, 3, 1, 2).float().div_(255.0)


def _numpy(x: Any) -> np.ndarray:
    return x.cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)


def _camera(local: dict, agent_index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Depth (B, H, W) metres, K (B, 3, 3) and OpenCV cam2world (B, 4, 4) of a local observation."""
    if OBS_DEPTH not in local:
        raise ValueError(f"the observation of {agent_uid(agent_index)} has no depth: the team reads geometry keys, "
                         "so create the env with a depth obs mode (the rollout does when `team.needs_depth`)")
    depth = _numpy(local[OBS_DEPTH]).astype(np.float32)
    return depth, _numpy(local[OBS_CAMERA_INTRINSIC]), _numpy(local[OBS_CAMERA_POSE]).astype(np.float32)


def own_geometry(local: dict, agent_index: int, keys: Collection[str], size: int, workspace: np.ndarray | None
                 ) -> dict[str, torch.Tensor]:
    """The own-camera geometry keys among `keys` from agent `agent_index`'s local observation (B envs):

    OBS_DEPTH (B, 1, s, s) metres, OBS_CAMERA_INTRINSIC (B, 3, 3) for the s x s image,
    OBS_CAMERA_POSE (B, 4, 4), OBS_POINT_CLOUD (B, P, 6) inside `workspace` (2, 3). Resizing and
    clouds are the dataset build's (`clsdp.geometry`); a cloud is made at the camera's resolution.
    """
    if not set(keys) & set(OWN_CAMERA_KEYS):
        return {}
    depth, intrinsic, pose = _camera(local, agent_index)
    view = {}
    if OBS_DEPTH in keys:
        stored = resize_depth(depth, size)[:, None].astype(np.float16)  # (B, 1, s, s), rounded as the store keeps it
        view[OBS_DEPTH] = torch.from_numpy(stored.astype(np.float32))
    if OBS_CAMERA_INTRINSIC in keys:
        view[OBS_CAMERA_INTRINSIC] = torch.from_numpy(scale_intrinsic(intrinsic, depth.shape[-2:], size))
    if OBS_CAMERA_POSE in keys:
        view[OBS_CAMERA_POSE] = torch.from_numpy(pose)
    if OBS_POINT_CLOUD in keys:
        rgb = _numpy(local[OBS_IMAGE])  # (B, H, W, 3) uint8
        clouds = [agent_clouds(depth[b : b + 1], rgb[b : b + 1], intrinsic[b : b + 1], pose[b : b + 1], workspace)[0]
                  for b in range(len(depth))]
        view[OBS_POINT_CLOUD] = torch.from_numpy(np.stack(clouds))  # (B, P, 6)
    return view


def _workspace(env: Any, keys: Collection[str]) -> np.ndarray | None:
    """The env's workspace box (2, 3) when `keys` ask for a point cloud (clouds keep only its points)."""
    if OBS_POINT_CLOUD in keys or OBS_GLOBAL_POINT_CLOUD in keys:
        return np.asarray(env.unwrapped.workspace_box, np.float32)
    return None


def joint_view(env: Any, obs: dict, num_agents: int, keys: Collection[str], size: int) -> dict:
    """Every agent's observation, agent axis after the env axis, restricted to `keys`:

    OBS_IMAGE (B, N, 3, s, s), OBS_STATE (B, N, 9), INSTRUCTION list[str]; OBS_DEPTH
    (B, N, 1, s, s), OBS_CAMERA_INTRINSIC (B, N, 3, 3), OBS_CAMERA_POSE (B, N, 4, 4),
    OBS_POINT_CLOUD (B, N, P, 6); OBS_GLOBAL_POINT_CLOUD (B, P, 6) (the union of the agents' clouds).
    """
    views = [env.unwrapped.local_observation(obs, i) for i in range(num_agents)]
    view: dict[str, Any] = {}
    if OBS_IMAGE in keys:
        view[OBS_IMAGE] = torch.stack([to_policy_image(v[OBS_IMAGE], size) for v in views], dim=1)
    if OBS_STATE in keys:
        view[OBS_STATE] = torch.stack([v[OBS_STATE].float().cpu() for v in views], dim=1)
    if INSTRUCTION in keys:
        view[INSTRUCTION] = list(views[0][INSTRUCTION])
    camera_keys = {*keys, *((OBS_POINT_CLOUD,) if OBS_GLOBAL_POINT_CLOUD in keys else ())}
    workspace = _workspace(env, camera_keys)
    own = [own_geometry(v, i, camera_keys, size, workspace) for i, v in enumerate(views)]
    for key in own[0]:
        view[key] = torch.stack([g[key] for g in own], dim=1)  # (B, N, ...)
    if OBS_GLOBAL_POINT_CLOUD in keys:
        clouds = view[OBS_POINT_CLOUD].numpy()  # (B, N, P, 6)
        view[OBS_GLOBAL_POINT_CLOUD] = torch.from_numpy(np.stack([global_cloud(c) for c in clouds]))  # (B, P, 6)
    return {k: view[k] for k in keys if k in view}


class Team(ABC):
    """What the rollout runner drives: reset per episode, then one joint action per step."""

    num_agents: int

    @abstractmethod
    def reset(self) -> None: ...

    @abstractmethod
    def act(self, env: Any, obs: dict | None, generators: list[torch.Generator]) -> dict[str, np.ndarray]:
        """The env's observation -> {panda-i: (8,) action}; generators: one per agent. `obs` None: a
        step no policy reads (`reads_next_observation()` was False), whose cameras need no rendering."""

    def reads_next_observation(self) -> bool:
        """Whether a policy reads the observation of the next `act` call (see
        `ChunkedPolicy.reads_next_observation`); when none does, the env need not render it."""
        return any(self.policy_of(i).reads_next_observation for i in range(self.num_agents))

    @abstractmethod
    def parameter_count(self) -> int:
        """Parameters the whole team runs at deployment."""

    @abstractmethod
    def policy_of(self, agent_index: int) -> ChunkedPolicy:
        """The policy that reads agent `agent_index`'s camera (its own, or the one joint policy)."""

    @property
    def needs_depth(self) -> bool:
        """Whether a policy reads a geometry key (`GEOMETRY_OBS_KEYS`): the env must then render depth."""
        return any(set(self.policy_of(i).observation_keys) & set(GEOMETRY_OBS_KEYS) for i in range(self.num_agents))


class DecentralizedTeam(Team):
    """N independent policies; policy i sees only agent i's local observation (own-camera geometry included)."""

    def __init__(self, policies: list[ChunkedPolicy], allowed_keys: tuple[str, ...] = LOCAL_OBS_KEYS) -> None:
        self.allowed_keys = allowed_keys
        for i, policy in enumerate(policies):
            extra = set(policy.observation_keys) - set(allowed_keys)
            if extra:
                raise ValueError(f"policy of {agent_uid(i)} asks for non-local observation keys {sorted(extra)}")
            if OBS_GLOBAL_POINT_CLOUD in policy.observation_keys:
                raise ValueError(f"policy of {agent_uid(i)} asks for {OBS_GLOBAL_POINT_CLOUD!r}, made from every "
                                 "agent's camera: not local (deploy it with an AllViewsTeam)")
        self.policies = policies
        self.num_agents = len(policies)

    def reset(self) -> None:
        for policy in self.policies:
            policy.reset()

    def local_view(self, env: Any, obs: dict, agent_index: int) -> dict:
        """Agent `agent_index`'s observation in the policy's format, restricted to its keys."""
        policy = self.policies[agent_index]
        keys, size = policy.observation_keys, policy.dims.image_size
        local = env.unwrapped.local_observation(obs, agent_index)
        view = {
            OBS_IMAGE: to_policy_image(local[OBS_IMAGE], size),
            OBS_STATE: local[OBS_STATE].float().cpu(),
            INSTRUCTION: list(local[INSTRUCTION]),
            **own_geometry(local, agent_index, keys, size, _workspace(env, keys)),
        }
        return {k: view[k] for k in keys if k in view}

    @torch.no_grad()
    def act(self, env: Any, obs: dict | None, generators: list[torch.Generator]) -> dict[str, np.ndarray]:
        return {
            agent_uid(i): policy.select_action(None if obs is None else self.local_view(env, obs, i), generators[i])[0].numpy()
            for i, policy in enumerate(self.policies)
        }

    def parameter_count(self) -> int:
        return total_parameters(*(policy.model for policy in self.policies))

    def policy_of(self, agent_index: int) -> ChunkedPolicy:
        return self.policies[agent_index]


class PrivilegedStateTeam(DecentralizedTeam):
    """The state-only diagnostic: per-agent policies that also read every object's privileged pose.

    Not decentralized (the poses come from the simulator), so never part of a method comparison.
    """

    def local_view(self, env: Any, obs: dict, agent_index: int) -> dict:
        view = super().local_view(env, obs, agent_index)
        if PRIV_OBJECT_POSE in self.policies[agent_index].observation_keys:
            view[PRIV_OBJECT_POSE] = env.unwrapped.recorded_object_poses().float().cpu()
        return view


class CentralizedTeam(Team):
    """One policy over all agents: it reads every camera and qpos, returns the joint action."""

    def __init__(self, policy: ChunkedPolicy, num_agents: int) -> None:
        self.policy = policy
        self.num_agents = num_agents

    def reset(self) -> None:
        self.policy.reset()

    def joint_view(self, env: Any, obs: dict) -> dict:
        """Every agent's observation for the policy's keys (see `joint_view`), e.g. (B, N, 3, s, s) images."""
        return joint_view(env, obs, self.num_agents, self.policy.observation_keys, self.policy.dims.image_size)

    @torch.no_grad()
    def act(self, env: Any, obs: dict | None, generators: list[torch.Generator]) -> dict[str, np.ndarray]:
        view = None if obs is None else self.joint_view(env, obs)
        joint = self.policy.select_action(view, generators[0])[0].numpy()  # (N * 8,)
        return {agent_uid(i): joint[i * ACTION_DIM : (i + 1) * ACTION_DIM] for i in range(self.num_agents)}

    def parameter_count(self) -> int:
        return total_parameters(self.policy.model)

    def policy_of(self, agent_index: int) -> ChunkedPolicy:
        return self.policy


class AllViewsTeam(Team):
    """One policy per agent, each reading every agent's observation (the joint view, agent axis first
    like `CentralizedTeam`) and returning its own (8,) action; a policy that lists AGENT_ID is also
    handed its agent index (B,) int64, as `JointWindowedDataset(agent_index=i)` samples hold it.

    Not decentralized: policy i reads the other agents' cameras and joints at run time (full
    observation sharing), so it is a baseline of that kind, never a decentralized method.
    """

    def __init__(self, policies: list[ChunkedPolicy]) -> None:
        self.policies = policies
        self.num_agents = len(policies)

    def reset(self) -> None:
        for policy in self.policies:
            policy.reset()

    @torch.no_grad()
    def act(self, env: Any, obs: dict | None, generators: list[torch.Generator]) -> dict[str, np.ndarray]:
        if obs is None:
            return {agent_uid(i): policy.select_action(None, generators[i])[0].numpy() for i, policy in enumerate(self.policies)}
        views: dict[tuple, dict] = {}  # one joint view per distinct (keys, image size), shared by its policies
        actions = {}
        for i, policy in enumerate(self.policies):
            asked = (tuple(policy.observation_keys), policy.dims.image_size)
            if asked not in views:
                views[asked] = joint_view(env, obs, self.num_agents, *asked)
            view = views[asked]
            if AGENT_ID in policy.observation_keys:
                view = {**view, AGENT_ID: torch.full((env.unwrapped.num_envs,), i, dtype=torch.int64)}
            actions[agent_uid(i)] = policy.select_action(view, generators[i])[0].numpy()
        return actions

    def parameter_count(self) -> int:
        return total_parameters(*(policy.model for policy in self.policies))

    def policy_of(self, agent_index: int) -> ChunkedPolicy:
        return self.policies[agent_index]
