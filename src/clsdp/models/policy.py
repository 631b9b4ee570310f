"""The env-facing policy interface shared by CLS-DP and the baselines.

`ChunkedPolicy` owns the observation-history and action-chunk queues (lerobot's
`select_action` pattern on diffusion_policy's timeline); a method only implements
`chunk(window, generator, noise)` (differentiable in the window, for input attribution;
`predict_action_chunk` runs it without gradients) and the `model` property (the modules it runs
at deployment, for parameter counting). `CLSDPPolicy` is the decentralized CLS-DP / "w/o CLS" agent: it reads
only `LOCAL_OBS_KEYS` (own camera, own joints, the shared instruction). `CentralizedDPPolicy`
is the DP / LargeDP baseline: one policy over every agent's camera and qpos, returning the joint
action (B, N * d_a).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque

import torch
from torch import nn

from clsdp.config.dims import TaskDims
from clsdp.constants import INSTRUCTION, LOCAL_OBS_KEYS, OBS_STATE, PRIV_OBJECT_POSE
from clsdp.models.action_expert import CLSDPAgent
from clsdp.models.centralized import JOINT_OBS_KEYS, CentralizedDP, joint_window_to_batch


class ChunkedPolicy(ABC):
    """Queues of the last L observations and of the not-yet-executed actions of the current chunk."""

    observation_keys: tuple[str, ...] = LOCAL_OBS_KEYS
    """The only observation keys the policy reads."""

    def __init__(self, dims: TaskDims) -> None:
        self.dims = dims
        self._obs: deque[dict | None] = deque(maxlen=dims.history)
        self._actions: deque[torch.Tensor] = deque()

    def reset(self) -> None:
        """Forget the history and the queued actions (call at every episode start)."""
        self._obs.clear()
        self._actions.clear()

    def observation_window(self) -> dict:
        """The queued steps stacked: tensors (B, ...) -> (B, L, ...); the instruction of the last step."""
        if any(o is None for o in self._obs):
            raise ValueError("the observation window holds steps handed over without an observation")
        window = {k: torch.stack([o[k] for o in self._obs], dim=1) for k in self.observation_keys if k != INSTRUCTION}
        if INSTRUCTION in self.observation_keys:
            window[INSTRUCTION] = self._obs[-1][INSTRUCTION]
        return window

    @property
    def reads_next_observation(self) -> bool:
        """Whether the observation of the next `select_action` call enters a window: it does when the
        next re-plan is at most `history` calls away, i.e. fewer than `history` actions are queued."""
        return len(self._actions) < self.dims.history

    def select_action(self, obs: dict | None, generator: torch.Generator | None = None) -> torch.Tensor:
        """One step: tensors (B, ...) for the tensor keys, list[str] (B) instruction -> action (B, d_a).

        At an episode start the first observation fills the whole history (as in lerobot). `obs`
        None is a step the policy never reads (`reads_next_observation` was False, e.g. the env did
        not render it): only the queued action is popped; None where it would be read is refused.
        """
        if obs is None and self.reads_next_observation:
            raise ValueError(f"no observation handed over, but this step enters the window of the re-plan "
                             f"{len(self._actions) + 1} call(s) away (history {self.dims.history})")
        step = None if obs is None else {k: obs[k] for k in self.observation_keys}
        self._obs.append(step)
        while len(self._obs) < self.dims.history:
            self._obs.appendleft(step)
        if not self._actions:
            chunk = self.predict_action_chunk(self.observation_window(), generator)  # (B, H, d_a)
            self._actions.extend(chunk[:, self.dims.executed_slice].unbind(dim=1))
        return self._actions.popleft()

    @torch.no_grad()
    def predict_action_chunk(self, window: dict, generator: torch.Generator | None = None) -> torch.Tensor:
        """Observation window (tensors (B, L, ...), instruction list[str]) -> action chunk (B, H, d_a)."""
        return self.chunk(window, generator)

    @abstractmethod
    def chunk(self, window: dict, generator: torch.Generator | None = None,
              noise: torch.Tensor | None = None) -> torch.Tensor:
        """`predict_action_chunk` with gradients; `noise` (B, H, d_a) fixes the sampler's start."""

    @property
    @abstractmethod
    def model(self) -> nn.Module:
        """Every module this policy runs at deployment (frozen ones included), for parameter counts."""


class CLSDPPolicy(ChunkedPolicy):
    """Decentralized CLS-DP agent i: z from its frozen prior, then K reverse diffusion steps."""

    def __init__(self, agent: CLSDPAgent, sampler: str | None = None, num_inference_steps: int | None = None) -> None:
        super().__init__(agent.expert.config.dims)
        self.agent = agent.eval()
        if agent.expert.config.observation == "state":  # the diagnostic: privileged poses instead of the image
            self.observation_keys = (OBS_STATE, PRIV_OBJECT_POSE)
        self.sampler_kw = {"sampler": sampler, "num_inference_steps": num_inference_steps}

    @property
    def model(self) -> CLSDPAgent:
        """Prior (None for "w/o CLS") + action-expert; the stage-1 kinematics encoder/decoder are not deployed."""
        return self.agent

    def chunk(self, window: dict, generator: torch.Generator | None = None,
              noise: torch.Tensor | None = None) -> torch.Tensor:
        local = {k: window[k] for k in self.observation_keys}
        return self.agent.generate_actions(local, generator=generator, noise=noise, **self.sampler_kw)


class CentralizedDPPolicy(ChunkedPolicy):
    """DP / LargeDP: per step OBS_IMAGE (B, N, 3, s, s), OBS_STATE (B, N, d_s) -> joint action (B, N * d_a).

    `dims` are the per-agent `TaskDims` (num_agents = N, action_dim = d_a), as for CLS-DP.
    """

    observation_keys = JOINT_OBS_KEYS

    def __init__(self, dp: CentralizedDP, sampler: str | None = None, num_inference_steps: int | None = None) -> None:
        super().__init__(dp.config.dims)
        self.dp = dp.eval()
        self.sampler_kw = {"sampler": sampler, "num_inference_steps": num_inference_steps}

    @property
    def model(self) -> CentralizedDP:
        return self.dp

    def chunk(self, window: dict, generator: torch.Generator | None = None,
              noise: torch.Tensor | None = None) -> torch.Tensor:
        """Window OBS_IMAGE (B, L, N, 3, s, s), OBS_STATE (B, L, N, d_s) -> chunk (B, H, N * d_a)."""
        return self.dp.generate_actions(joint_window_to_batch(window), generator=generator, noise=noise,
                                        **self.sampler_kw)
