"""A team of policies behind one interface, and the observation views each one may read.

A *decentralized* team holds one policy per agent; the runner hands agent i only its own head
camera, its own qpos and the shared instruction (`LOCAL_OBS_KEYS`, or the keys its method's spec
allows), and refuses a policy that asks for more. A *centralized* team holds one policy over every agent's camera and qpos that
returns the joint action. Images go through the same resize as the dataset build.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
import torch

from clsdp.constants import ACTION_DIM, INSTRUCTION, LOCAL_OBS_KEYS, OBS_IMAGE, OBS_STATE, PRIV_OBJECT_POSE, agent_uid
from clsdp.data.images import resize_frames
from clsdp.models.parameters import total_parameters
from clsdp.models.policy import ChunkedPolicy


def to_policy_image(rgb: torch.Tensor, size: int) -> torch.Tensor:
    """(B, H, W, 3) uint8 camera image -> (B, 3, size, size) float32 in [0, 1] (dataset resize)."""
    frames = resize_frames(rgb.cpu().numpy(), size)
    return torch.from_numpy(frames).permute(0, 3, 1, 2).float().div_(255.0)


class Team(ABC):
    """What the rollout runner drives: reset per episode, then one joint action per step."""

    num_agents: int

    @abstractmethod
    def reset(self) -> None: ...

    @abstractmethod
    def act(self, env: Any, obs: dict, generators: list[torch.Generator]) -> dict[str, np.ndarray]:
        """The env's observation -> {panda-i: (8,) action}; generators: one per agent."""

    @abstractmethod
    def parameter_count(self) -> int:
        """Parameters the whole team runs at deployment."""

    @abstractmethod
    def policy_of(self, agent_index: int) -> ChunkedPolicy:
        """The policy that reads agent `agent_index`'s camera (its own, or the one joint policy)."""


class DecentralizedTeam(Team):
    """N independent policies; policy i sees only agent i's local observation."""

    def __init__(self, policies: list[ChunkedPolicy], allowed_keys: tuple[str, ...] = LOCAL_OBS_KEYS) -> None:
        self.allowed_keys = allowed_keys
        for i, policy in enumerate(policies):
            extra = set(policy.observation_keys) - set(allowed_keys)
            if extra:
                raise ValueError(f"policy of {agent_uid(i)} asks for non-local observation keys {sorted(extra)}")
        self.policies = policies
        self.num_agents = len(policies)

    def reset(self) -> None:
        for policy in self.policies:
            policy.reset()

    def local_view(self, env: Any, obs: dict, agent_index: int) -> dict:
        """Agent `agent_index`'s observation in the policy's format, restricted to its keys."""
        policy = self.policies[agent_index]
        local = env.unwrapped.local_observation(obs, agent_index)
        view = {
            OBS_IMAGE: to_policy_image(local[OBS_IMAGE], policy.dims.image_size),
            OBS_STATE: local[OBS_STATE].float().cpu(),
            INSTRUCTION: list(local[INSTRUCTION]),
        }
        return {k: view[k] for k in policy.observation_keys if k in view}

    @torch.no_grad()
    def act(self, env: Any, obs: dict, generators: list[torch.Generator]) -> dict[str, np.ndarray]:
        return {
            agent_uid(i): policy.select_action(self.local_view(env, obs, i), generators[i])[0].numpy()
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
        """(B, N, 3, s, s) images, (B, N, 9) qpos and the instruction of every agent."""
        views = [env.unwrapped.local_observation(obs, i) for i in range(self.num_agents)]
        size = self.policy.dims.image_size
        return {
            OBS_IMAGE: torch.stack([to_policy_image(v[OBS_IMAGE], size) for v in views], dim=1),
            OBS_STATE: torch.stack([v[OBS_STATE].float().cpu() for v in views], dim=1),
            INSTRUCTION: list(views[0][INSTRUCTION]),
        }

    @torch.no_grad()
    def act(self, env: Any, obs: dict, generators: list[torch.Generator]) -> dict[str, np.ndarray]:
        joint = self.policy.select_action(self.joint_view(env, obs), generators[0])[0].numpy()  # (N * 8,)
        return {agent_uid(i): joint[i * ACTION_DIM : (i + 1) * ACTION_DIM] for i in range(self.num_agents)}

    def parameter_count(self) -> int:
        return total_parameters(self.policy.model)

    def policy_of(self, agent_index: int) -> ChunkedPolicy:
        return self.policy
