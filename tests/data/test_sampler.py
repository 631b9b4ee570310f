"""Window index arithmetic against hand-computed expectations."""

from __future__ import annotations

import numpy as np
import pytest

from clsdp.data.sampler import WindowSpec, clipped_window, episode_starts, sample_steps, sample_windows


def test_window_spec_pads_follow_diffusion_policy() -> None:
    spec = WindowSpec(history=3, horizon=8)
    assert (spec.pad_before, spec.pad_after) == (2, 5)


@pytest.mark.parametrize("history, horizon", [(0, 8), (4, 3)])
def test_window_spec_rejects_bad_lengths(history: int, horizon: int) -> None:
    with pytest.raises(ValueError):
        WindowSpec(history=history, horizon=horizon)


def test_episode_starts_and_sample_steps() -> None:
    ends = np.array([5, 12, 15])
    assert episode_starts(ends).tolist() == [0, 5, 12]
    steps, owners = sample_steps(ends, np.array([True, False, True]))
    assert steps.tolist() == [0, 1, 2, 3, 4, 12, 13, 14]
    assert owners.tolist() == [0, 0, 0, 0, 0, 2, 2, 2]
    steps, owners = sample_steps(ends, np.zeros(3, bool))
    assert steps.shape == owners.shape == (0,)


def test_clipped_window_clamps_both_edges() -> None:
    idx, past_end = clipped_window(first=8, length=6, start=10, end=12)
    assert idx.tolist() == [10, 10, 10, 11, 11, 11]
    assert past_end.tolist() == [False, False, False, False, True, True]


def test_windows_at_episode_start() -> None:
    # episode [10, 15), T = 5, L = 3, H = 8, current step t = 10
    w = sample_windows(10, 10, 15, WindowSpec(3, 8))
    assert w.obs.tolist() == [10, 10, 10]
    assert w.action.tolist() == [10, 10, 10, 11, 12, 13, 14, 14]
    assert w.action_is_pad.tolist() == [False] * 7 + [True]
    assert w.future.tolist() == [11, 12, 13, 14, 14, 14, 14, 14]
    assert w.future_is_pad.tolist() == [False] * 4 + [True] * 4


def test_windows_in_the_middle() -> None:
    w = sample_windows(12, 10, 30, WindowSpec(3, 8))
    assert w.obs.tolist() == [10, 11, 12]
    assert w.action.tolist() == list(range(10, 18))
    assert not w.action_is_pad.any()
    assert w.future.tolist() == list(range(13, 21))
    assert not w.future_is_pad.any()


def test_windows_at_episode_end() -> None:
    w = sample_windows(14, 10, 15, WindowSpec(3, 8))
    assert w.obs.tolist() == [12, 13, 14]
    assert w.action.tolist() == [12, 13, 14, 14, 14, 14, 14, 14]
    assert w.action_is_pad.tolist() == [False] * 3 + [True] * 5
    assert w.future.tolist() == [14] * 8
    assert w.future_is_pad.all()


@pytest.mark.parametrize("history, horizon", [(1, 1), (2, 4), (3, 8), (3, 16)])
def test_current_action_is_always_real(history: int, horizon: int) -> None:
    """Chunk position L-1 is a_t for every step, never padding (pad_after = H - L suffices)."""
    spec = WindowSpec(history, horizon)
    for t in range(20, 26):
        w = sample_windows(t, 20, 26, spec)
        assert w.action[history - 1] == t and not w.action_is_pad[history - 1]
        assert len(w.obs) == history and len(w.action) == len(w.future) == horizon


def test_step_outside_episode_raises() -> None:
    with pytest.raises(IndexError):
        sample_windows(15, 10, 15, WindowSpec())
