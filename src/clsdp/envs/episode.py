"""Start an episode on a reused env so that it depends on its seed alone.

ManiSkill's `env.reset(seed=s)` on an env that has already run episodes restores every pose and
velocity but keeps the PhysX scene, whose contact state carries over: on LiftBarrier, an episode
run after an expert episode that grasped the barrier differs from the same episode in a fresh env
(tests/envs/test_episode_reset.py fails without the rebuild). A worker that runs whichever
episodes the pool hands it would then give results that depend on that order.
`reset(..., options={"reconfigure": True})` rebuilds the scene, after which the episode equals
the fresh env's exactly; the renderer's shaders stay compiled, so the ~7 s start is still paid
once per env.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

FRESH_SCENE: dict[str, Any] = {"reconfigure": True}
"""The reset options that rebuild the scene (ManiSkill's `reconfigure`)."""


def reset_episode(env: gym.Env, seed: int) -> tuple[Any, dict]:
    """`env.reset(seed=seed)` on a freshly built scene: the episode does not depend on earlier ones."""
    return env.reset(seed=seed, options=dict(FRESH_SCENE))
