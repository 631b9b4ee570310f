"""A tiny synthetic multi-agent dataset with the real batch keys, for tests, the CLI and benchmarks.

Each sample draws a phase phi and one of two instructions; every agent's joints follow smooth
sinusoids of (phi, time, joint, agent, instruction) and the own head-camera image encodes phi and
the instruction as colour fields, so the image + instruction do carry information about all
agents' futures (the contextualizer has something to learn). Every 7th sample has its last two
chunk steps padded, to exercise the masks. Nothing is written to disk.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch.utils.data import Dataset

from clsdp.config.dims import TaskDims
from clsdp.constants import (
    ACTION,
    ACTION_IS_PAD,
    AGENT_ID,
    INSTRUCTION,
    OBS_IMAGE,
    OBS_STATE,
    PRIV_FUTURE_IS_PAD,
    PRIV_FUTURE_STATES,
)
from clsdp.normalizer import Normalizer

INSTRUCTIONS = ("lift the pot together", "pass the cube to the other arm")


class SyntheticAgentDataset(Dataset):
    """`num_samples` windows of agent `agent_index`, shaped by `dims` (see module docstring)."""

    def __init__(self, num_samples: int, dims: TaskDims, agent_index: int = 0, seed: int = 0) -> None:
        if not 0 <= agent_index < dims.num_agents:
            raise ValueError(f"agent_index {agent_index} out of range for {dims.num_agents} agents")
        rng = np.random.default_rng(seed)
        self.dims, self.agent_index = dims, agent_index
        self.phase = rng.uniform(0, 2 * math.pi, num_samples).astype(np.float32)
        self.instruction = rng.integers(0, len(INSTRUCTIONS), num_samples)

    def __len__(self) -> int:
        return len(self.phase)

    def _qpos(self, i: int, times: np.ndarray) -> np.ndarray:
        """All agents' joints at relative `times` (T,) -> (N, T, d_s)."""
        d = self.dims
        agent = np.arange(d.num_agents)[:, None, None]
        joint = np.arange(d.state_dim)[None, None, :]
        c = float(self.instruction[i])
        arg = self.phase[i] + 0.3 * times[None, :, None] + 0.5 * joint + agent * (1.0 + c)
        return (0.8 * np.sin(arg) + 0.2 * c).astype(np.float32)

    def _image(self, i: int, times: np.ndarray) -> np.ndarray:
        """(L, 3, s, s) in [0, 1]: phase-dependent red field, instruction-dependent green stripes."""
        s = self.dims.image_size
        x = np.linspace(0, 1, s, dtype=np.float32)
        red = 0.5 + 0.5 * np.sin(self.phase[i] + 0.3 * times)[:, None, None] * np.ones((1, s, s), np.float32)
        green = np.broadcast_to(0.5 + 0.5 * np.sin((4 + 4 * self.instruction[i]) * math.pi * x), (len(times), s, s))
        blue = np.broadcast_to(x[None, :, None], (len(times), s, s))
        return np.stack([red, green, blue], axis=1).astype(np.float32)

    def _arrays(self, i: int) -> dict[str, np.ndarray]:
        d = self.dims
        obs_t = np.arange(-d.history + 1, 1, dtype=np.float32)  # t-L+1 ... t
        act_t = np.arange(-d.history + 1, -d.history + 1 + d.horizon, dtype=np.float32)  # t-L+1 ... t-L+H
        fut_t = np.arange(1, d.horizon + 1, dtype=np.float32)  # t+1 ... t+H
        own = self.agent_index
        targets = self._qpos(i, act_t + 1)[own, :, : d.action_dim - 1]  # (H, d_a - 1)
        gripper = np.sign(np.sin(self.phase[i] + 0.3 * act_t))[:, None]  # (H, 1)
        return {
            OBS_STATE: self._qpos(i, obs_t)[own],
            ACTION: np.concatenate([targets, gripper], axis=1).astype(np.float32),
            PRIV_FUTURE_STATES: self._qpos(i, fut_t),
        }

    def __getitem__(self, i: int) -> dict:
        d = self.dims
        pad = np.zeros(d.horizon, dtype=bool)
        if i % 7 == 0:
            pad[-2:] = True
        arrays = self._arrays(i)
        item = {k: torch.from_numpy(v) for k, v in arrays.items()}
        item[OBS_IMAGE] = torch.from_numpy(self._image(i, np.arange(-d.history + 1, 1, dtype=np.float32)))
        item[INSTRUCTION] = INSTRUCTIONS[self.instruction[i]]
        item[ACTION_IS_PAD] = torch.from_numpy(pad)
        item[PRIV_FUTURE_IS_PAD] = torch.from_numpy(pad.copy())
        item[AGENT_ID] = torch.tensor(self.agent_index, dtype=torch.int64)
        return item

    def fit_normalizer(self) -> Normalizer:
        """Min-max statistics over the whole dataset (no images built), keyed like `clsdp data build`'s:
        own qpos, own actions, and all agents' qpos pooled for the privileged futures."""
        samples = [self._arrays(i) for i in range(len(self))]
        return Normalizer.fit({
            OBS_STATE: np.concatenate([s[OBS_STATE] for s in samples]),
            ACTION: np.concatenate([s[ACTION] for s in samples]),
            PRIV_FUTURE_STATES: np.concatenate([s[PRIV_FUTURE_STATES].reshape(-1, self.dims.state_dim) for s in samples]),
        })


class SyntheticJointDataset(Dataset):
    """The same synthetic episodes seen by a centralized policy, in `JointWindowedDataset`'s layout:

    OBS_IMAGE (N, L, 3, s, s), OBS_STATE (N, L, d_s), INSTRUCTION str, ACTION (H, N * d_a)
    agent-major, ACTION_IS_PAD (H,). Sample i of agent j here equals sample i of
    `SyntheticAgentDataset(..., agent_index=j)` (same seed, same phase and instruction).
    """

    def __init__(self, num_samples: int, dims: TaskDims, seed: int = 0) -> None:
        self.dims = dims
        self.agents = [SyntheticAgentDataset(num_samples, dims, j, seed) for j in range(dims.num_agents)]

    def __len__(self) -> int:
        return len(self.agents[0])

    def __getitem__(self, i: int) -> dict:
        items = [ds[i] for ds in self.agents]
        return {
            OBS_IMAGE: torch.stack([it[OBS_IMAGE] for it in items]),  # (N, L, 3, s, s)
            OBS_STATE: torch.stack([it[OBS_STATE] for it in items]),  # (N, L, d_s)
            INSTRUCTION: items[0][INSTRUCTION],
            ACTION: torch.cat([it[ACTION] for it in items], dim=-1),  # (H, N * d_a)
            ACTION_IS_PAD: items[0][ACTION_IS_PAD],
        }

    def fit_normalizer(self) -> Normalizer:
        """Like `normalizer/joint.safetensors`: concatenated (N * d_a) actions, qpos pooled over agents."""
        per_agent = [[ds._arrays(i) for i in range(len(self))] for ds in self.agents]
        actions = np.concatenate([np.concatenate([s[ACTION] for s in samples]) for samples in per_agent], axis=1)
        return Normalizer.fit({
            ACTION: actions,  # (len * H, N * d_a)
            OBS_STATE: np.concatenate([s[OBS_STATE] for samples in per_agent for s in samples]),  # pooled
        })
