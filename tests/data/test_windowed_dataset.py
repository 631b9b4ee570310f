"""The windowed datasets over a built store: keys, shapes, dtypes, padding, split, batching."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from clsdp.constants import (
    ACTION,
    ACTION_IS_PAD,
    AGENT_ID,
    INSTRUCTION,
    INSTRUCTION_ID,
    OBS_IMAGE,
    OBS_STATE,
    PRIV_FUTURE_IS_PAD,
    PRIV_FUTURE_STATES,
    PRIV_OBJECT_POSE,
)
from clsdp.data.dataset import JointWindowedDataset, WindowedAgentDataset
from helpers.demo_files import fake_pixel, fake_value

AGENT_KEYS = {
    OBS_IMAGE, OBS_STATE, INSTRUCTION, INSTRUCTION_ID, ACTION, ACTION_IS_PAD,
    PRIV_FUTURE_STATES, PRIV_FUTURE_IS_PAD, AGENT_ID, PRIV_OBJECT_POSE,
}  # fmt: skip


def test_batch_has_the_documented_shapes_and_dtypes(build: Callable[..., Path]) -> None:
    dataset = WindowedAgentDataset(build(), agent_index=1, history=3, horizon=8)
    assert len(dataset) == 12  # one sample per step of both episodes
    batch = next(iter(DataLoader(dataset, batch_size=4, shuffle=True, generator=torch.Generator().manual_seed(0))))
    assert set(batch) == AGENT_KEYS
    expected = {
        OBS_IMAGE: ((4, 3, 3, 8, 8), torch.float32),
        OBS_STATE: ((4, 3, 9), torch.float32),
        INSTRUCTION_ID: ((4,), torch.int64),
        ACTION: ((4, 8, 8), torch.float32),
        ACTION_IS_PAD: ((4, 8), torch.bool),
        PRIV_FUTURE_STATES: ((4, 2, 8, 9), torch.float32),
        PRIV_FUTURE_IS_PAD: ((4, 8), torch.bool),
        PRIV_OBJECT_POSE: ((4, 3, 7), torch.float32),  # the fixture records one object, "barrier"
        AGENT_ID: ((4,), torch.int64),
    }
    for key, (shape, dtype) in expected.items():
        assert (tuple(batch[key].shape), batch[key].dtype) == (shape, dtype), key
    assert isinstance(batch[INSTRUCTION], list) and len(batch[INSTRUCTION]) == 4
    assert all(isinstance(text, str) for text in batch[INSTRUCTION])
    assert 0.0 <= batch[OBS_IMAGE].min() and batch[OBS_IMAGE].max() <= 1.0
    assert batch[AGENT_ID].tolist() == [1] * 4


def test_worker_processes_read_the_same_samples(build: Callable[..., Path]) -> None:
    """Forked DataLoader workers decode zarr chunks after the parent already has (blosc state)."""
    dataset = WindowedAgentDataset(build(), agent_index=0)
    expected = [dataset[k][OBS_IMAGE] for k in range(len(dataset))]
    loader = DataLoader(dataset, batch_size=len(dataset), num_workers=2)
    assert torch.equal(next(iter(loader))[OBS_IMAGE], torch.stack(expected))


def test_first_step_of_an_episode_repeats_the_first_frame(build: Callable[..., Path]) -> None:
    sample = WindowedAgentDataset(build(), agent_index=1)[5]  # step 0 of episode 1 (T = 7)
    assert sample[OBS_STATE][:, 0].tolist() == [fake_value(1, 1, 0)] * 3
    assert sample[OBS_IMAGE][:, 0, 0, 0].mul(255).round().tolist() == [fake_pixel(1, 1, 0)] * 3
    assert sample[ACTION][:, 0].tolist() == [-fake_value(1, 1, t) for t in (0, 0, 0, 1, 2, 3, 4, 5)]
    assert not sample[ACTION_IS_PAD].any()
    future = sample[PRIV_FUTURE_STATES][:, :, 0]  # (N, H)
    assert future.tolist() == [[fake_value(1, agent, t) for t in (1, 2, 3, 4, 5, 6, 6, 6)] for agent in (0, 1)]
    assert sample[PRIV_FUTURE_IS_PAD].tolist() == [False] * 6 + [True] * 2
    assert sample[INSTRUCTION] == "lift the barrier together, phrasing 1" and sample[INSTRUCTION_ID] == 1


def test_last_step_of_an_episode_pads_actions_and_futures(build: Callable[..., Path]) -> None:
    sample = WindowedAgentDataset(build(), agent_index=0)[4]  # step 4 = last of episode 0 (T = 5)
    assert sample[OBS_STATE][:, 0].tolist() == [fake_value(0, 0, t) for t in (2, 3, 4)]
    assert sample[ACTION][:, 0].tolist() == [-fake_value(0, 0, t) for t in (2, 3, 4, 4, 4, 4, 4, 4)]
    assert sample[ACTION_IS_PAD].tolist() == [False] * 3 + [True] * 5
    assert sample[PRIV_FUTURE_STATES][:, :, 0].tolist() == [[fake_value(0, a, 4)] * 8 for a in (0, 1)]
    assert sample[PRIV_FUTURE_IS_PAD].all()


def test_splits_are_disjoint_whole_episodes(build: Callable[..., Path]) -> None:
    path = build(val_ratio=0.5, split_seed=7)
    train, val = WindowedAgentDataset(path, 0, split="train"), WindowedAgentDataset(path, 0, split="val")
    assert set(train.step_episode.tolist()).isdisjoint(val.step_episode.tolist())
    assert len(train) + len(val) == 12
    val_episode = int(np.flatnonzero(val.store.is_val)[0])
    assert len(val) == (5, 7)[val_episode]
    assert np.array_equal(
        val.store.is_val, WindowedAgentDataset(build(val_ratio=0.5, split_seed=7, overwrite=True), 0).store.is_val
    )


def test_joint_dataset_stacks_agents(build: Callable[..., Path]) -> None:
    batch = next(iter(DataLoader(JointWindowedDataset(build(), history=2, horizon=4), batch_size=3)))
    assert set(batch) == {OBS_IMAGE, OBS_STATE, INSTRUCTION, INSTRUCTION_ID, ACTION, ACTION_IS_PAD}
    assert batch[OBS_IMAGE].shape == (3, 2, 2, 3, 8, 8) and batch[OBS_STATE].shape == (3, 2, 2, 9)
    assert batch[ACTION].shape == (3, 4, 16) and batch[ACTION_IS_PAD].shape == (3, 4)
    first = batch[ACTION][0, 1]  # sample 0 (step 0), chunk position L-1 = 1 -> a_0 of both agents
    assert first[[0, 8]].tolist() == [-fake_value(0, 0, 0), -fake_value(0, 1, 0)]  # agent-major
    assert batch[OBS_STATE][0, :, -1, 0].tolist() == [fake_value(0, 0, 0), fake_value(0, 1, 0)]


def test_smaller_image_size_resizes_and_cache_matches_lazy_reads(build: Callable[..., Path]) -> None:
    path = build()
    lazy, cached = (
        WindowedAgentDataset(path, 0, image_size=4),
        WindowedAgentDataset(path, 0, image_size=4, cache_images=True),
    )
    assert lazy[7][OBS_IMAGE].shape == (3, 3, 4, 4)
    assert torch.equal(lazy[7][OBS_IMAGE], cached[7][OBS_IMAGE])
    with pytest.raises(ValueError, match="exceeds the stored 8"):
        WindowedAgentDataset(path, 0, image_size=16)


@pytest.mark.parametrize(
    "kwargs, problem",
    [({"agent_index": 2}, "not all in 0..1"), ({"agent_index": 0, "split": "val"}, "no val episodes")],
)
def test_bad_arguments_are_refused(build: Callable[..., Path], kwargs: dict, problem: str) -> None:
    with pytest.raises(ValueError, match=problem):
        WindowedAgentDataset(build(), **kwargs)
