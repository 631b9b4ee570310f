"""The env-facing policy interface shared by CLS-DP and the later baselines.

`ChunkedPolicy` owns the observation-history and action-chunk queues (lerobot's
`select_action` pattern on diffusion_policy's timeline); a method only implements
`predict_action_chunk(window)`. `CLSDPPolicy` is the decentralized CLS-DP agent: it reads only
`LOCAL_OBS_KEYS` (own camera, own joints, the shared instruction).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque

import torch

from clsdp.constants import INSTRUCTION, LOCAL_OBS_KEYS
from clsdp.models.action_expert import CLSDPAgent
from clsdp.models.dims import TaskDims


class ChunkedPolicy(ABC):
    """Queues of the last L observations and of the not-yet-executed actions of the current chunk."""

    observation_keys: tuple[str, ...] = LOCAL_OBS_KEYS
    """The only observation keys the policy reads."""

    def __init__(self, dims: TaskDims) -> None:
        self.dims = dims
        self._obs: deque[dict] = deque(maxlen=dims.history)
        self._actions: deque[torch.Tensor] = deque()

    def reset(self) -> None:
        """Forget the history and the queued actions (call at every episode start)."""
        self._obs.clear()
        self._actions.clear()

    def _window(self) -> dict:
        """Stack the queued steps: tensors (B, ...) -> (B, L, ...); the instruction of the last step."""
        window = {k: torch.stack([o[k] for o in self._obs], dim=1) for k in self.observation_keys if k != INSTRUCTION}
        if INSTRUCTION in self.observation_keys:
            window[INSTRUCTION] = self._obs[-1][INSTRUCTION]
        return window

    def select_action(self, obs: dict, generator: torch.Generator | None = None) -> torch.Tensor:
        """One step: tensors (B, ...) for the tensor keys, list[str] (B) instruction -> action (B, d_a).

        At an episode start the first observation fills the whole history (as in lerobot).
        """
        step = {k: obs[k] for k in self.observation_keys}
        self._obs.append(step)
        while len(self._obs) < self.dims.history:
            self._obs.appendleft(step)
        if not self._actions:
            chunk = self.predict_action_chunk(self._window(), generator)  # (B, H, d_a)
            self._actions.extend(chunk[:, self.dims.executed_slice].unbind(dim=1))
        return self._actions.popleft()

    @abstractmethod
    def predict_action_chunk(self, window: dict, generator: torch.Generator | None = None) -> torch.Tensor:
        """Observation window (tensors (B, L, ...), instruction list[str]) -> action chunk (B, H, d_a)."""


class CLSDPPolicy(ChunkedPolicy):
    """Decentralized CLS-DP agent i: z from its frozen prior, then K reverse diffusion steps."""

    def __init__(self, agent: CLSDPAgent, sampler: str | None = None, num_inference_steps: int | None = None) -> None:
        super().__init__(agent.expert.config.dims)
        self.agent = agent.eval()
        self.sampler_kw = {"sampler": sampler, "num_inference_steps": num_inference_steps}

    @torch.no_grad()
    def predict_action_chunk(self, window: dict, generator: torch.Generator | None = None) -> torch.Tensor:
        local = {k: window[k] for k in self.observation_keys}
        return self.agent.generate_actions(local, generator=generator, **self.sampler_kw)
