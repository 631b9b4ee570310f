"""Index arithmetic of windowed samples: which stored steps a sample at current step t reads.

Pure functions over integers, shared by every windowed dataset. The timeline is diffusion_policy's
(pad_before = L - 1, pad_after = H - L), with one sample per step t of every episode [start, end):

    obs history    t-L+1 ... t          before `start`: repeat the first frame
    action chunk   t-L+1 ... t-L+H      past `end - 1`: repeat the last action, is_pad = True
    future states  t+1   ... t+H        past `end - 1`: repeat the last state,  is_pad = True

Position L-1 of the action chunk is a_t, the action taken at the current observation, so every
step's executed actions exist (they are never padding at that position). Reads and writes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WindowSpec:
    """Window lengths of a sample."""

    history: int = 3
    """L: observations per sample, ending at the current step t."""
    horizon: int = 8
    """H: actions per chunk (starting at t-L+1) and future states (starting at t+1)."""

    def __post_init__(self) -> None:
        if self.history < 1:
            raise ValueError(f"history must be >= 1, got {self.history}")
        if self.horizon < self.history:
            raise ValueError(f"horizon {self.horizon} must be >= history {self.history}, so the chunk reaches a_t")

    @property
    def pad_before(self) -> int:
        """Steps a window may reach before the episode start (diffusion_policy's pad_before)."""
        return self.history - 1

    @property
    def pad_after(self) -> int:
        """Steps the action chunk may reach past the episode end (diffusion_policy's pad_after)."""
        return self.horizon - self.history


@dataclass(frozen=True)
class SampleWindows:
    """Absolute store indices read by one sample, and its padding masks."""

    obs: np.ndarray
    """(L,) int64."""
    action: np.ndarray
    """(H,) int64."""
    action_is_pad: np.ndarray
    """(H,) bool, True past the episode end."""
    future: np.ndarray
    """(H,) int64."""
    future_is_pad: np.ndarray
    """(H,) bool, True past the episode end."""


def episode_starts(episode_ends: np.ndarray) -> np.ndarray:
    """(E,) cumulative ends -> (E,) starts: [0, ends[0], ..., ends[E-2]]."""
    return np.concatenate([[0], episode_ends[:-1]]).astype(np.int64)


def sample_steps(episode_ends: np.ndarray, episode_mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every step of the selected episodes: (steps (S,) int64, episode index (S,) int64)."""
    starts = episode_starts(episode_ends)
    episodes = np.flatnonzero(episode_mask)
    steps = [np.arange(starts[e], episode_ends[e], dtype=np.int64) for e in episodes]
    owners = [np.full(episode_ends[e] - starts[e], e, dtype=np.int64) for e in episodes]
    if not steps:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(steps), np.concatenate(owners)


def clipped_window(first: int, length: int, start: int, end: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices first .. first+length-1 clamped to [start, end-1], and (length,) past-end mask."""
    raw = np.arange(first, first + length, dtype=np.int64)
    return np.clip(raw, start, end - 1), raw >= end


def sample_windows(t: int, start: int, end: int, spec: WindowSpec) -> SampleWindows:
    """The windows of the sample whose current step is t, inside episode [start, end)."""
    if not start <= t < end:
        raise IndexError(f"step {t} is outside episode [{start}, {end})")
    first = t - spec.history + 1
    obs, _ = clipped_window(first, spec.history, start, end)
    action, action_is_pad = clipped_window(first, spec.horizon, start, end)
    future, future_is_pad = clipped_window(t + 1, spec.horizon, start, end)
    return SampleWindows(obs, action, action_is_pad, future, future_is_pad)
