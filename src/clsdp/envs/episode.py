"""Start an episode on a reused env so that it depends on its seed alone.

ManiSkill's `env.reset(seed=s)` on an env that has already run episodes restores every pose and
velocity but keeps the PhysX scene, whose contact state carries over: on LiftBarrier, replaying
demo 3's recorded actions after demo 5 ends 0.24 (largest state difference) away from the same
replay in a fresh process, and differs from the first control step on (the barrier's contact with
the table). A worker that runs whichever episodes the pool hands it would then give results that
depend on that order. `reset(..., options={"reconfigure": True})` rebuilds the scene: the replay
then equals the fresh process's exactly, for 0.23 s per reset instead of 0.04 (128 x 128 rgb,
this CPU; the renderer's shaders stay compiled, so the ~7 s start is still paid once per env).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

FRESH_SCENE: dict[str, Any] = {"reconfigure": True}
"""The reset options that rebuild the scene (ManiSkill's `reconfigure`)."""


def reset_episode(env: gym.Env, seed: int) -> tuple[Any, dict]:
    """`env.reset(seed=seed)` on a freshly built scene: the episode does not depend on earlier ones."""
    return env.reset(seed=seed, options=dict(FRESH_SCENE))
