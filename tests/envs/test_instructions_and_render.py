"""Instruction phrasings and the fast render profile."""

from __future__ import annotations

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
    instructions._all_phrasings.cache_clear()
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
