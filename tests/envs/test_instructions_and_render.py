"""Instruction phrasings and the fast render profile."""

from __future__ import annotations

import re

import numpy as np
import pytest

from clsdp.envs import instructions
from clsdp.envs.make import make_env
from clsdp.envs.render_profile import STOCK_URDF, count_visual_triangles, fast_panda_urdf


@pytest.mark.parametrize("task", instructions.TASK_NAMES)
def test_phrasings_are_100_per_split_disjoint_and_deterministic(task):
    train, heldout = instructions.phrasings(task, "train"), instructions.phrasings(task, "heldout")
    assert len(set(train)) == len(set(heldout)) == instructions.PHRASINGS_PER_SPLIT
    assert not set(train) & set(heldout)
    instructions._split_phrasings.cache_clear()
    assert instructions.phrasings(task, "train") == train


def test_episode_instruction_comes_from_the_chosen_split():
    env = make_env("PlaceFood", obs_mode="state", instruction_split="heldout")
    seen = set()
    for seed in range(5):
        env.reset(seed=seed)
        seen.update(env.unwrapped.instructions)
    assert seen <= set(instructions.phrasings("PlaceFood", "heldout")) and len(seen) > 1
    env.close()


def test_fast_profile_has_far_fewer_triangles():
    assert count_visual_triangles(fast_panda_urdf()) * 5 < count_visual_triangles(STOCK_URDF)


def test_fast_profile_looks_like_stock():
    images = []
    for profile in ("stock", "fast"):
        env = make_env("LiftBarrier", obs_mode="rgb", render_profile=profile, camera_size=(96, 128))
        obs, _ = env.reset(seed=0)
        images.append(obs["sensor_data"]["head_camera_agent0"]["rgb"][0].numpy().astype(np.float32))
        env.close()
    stock, fast = images
    robot_pixels = np.abs(stock - np.median(stock, axis=(0, 1))).sum(-1) > 60
    assert robot_pixels.mean() > 0.05
    assert np.abs(stock - fast).mean() < 6.0


def _three_word_runs(text: str) -> set[tuple[str, ...]]:
    words = re.findall(r"[a-z]+", text.lower())
    return {tuple(words[i:i + 3]) for i in range(len(words) - 2)}


@pytest.mark.parametrize("task", instructions.TASK_NAMES)
def test_heldout_phrasings_are_other_sentences_not_other_wrappings(task):
    """No held-out phrasing contains a training core, and none shares three consecutive words with a
    training phrasing (the held-out set tests the text encoder on unseen sentences)."""
    train, heldout = instructions.phrasings(task, "train"), instructions.phrasings(task, "heldout")
    assert len(heldout) >= len(train)
    for core in instructions.sentence_cores(task, "train"):
        assert not any(core.lower() in h.lower() for h in heldout), core
    for core in instructions.sentence_cores(task, "heldout"):
        assert not any(core.lower() in t.lower() for t in train), core
    seen = set().union(*map(_three_word_runs, train))
    shared = {h: sorted(_three_word_runs(h) & seen) for h in heldout if _three_word_runs(h) & seen}
    assert not shared, shared
