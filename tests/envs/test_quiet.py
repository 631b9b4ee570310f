"""The ManiSkill warnings that tell a user nothing are dropped once an env is built, and nothing else is.

A fresh Python process (the filter is per process, as in a spawned evaluation worker) makes each
dropped message once before `make_env` (the control: it shows) and once after it (it must not),
builds and resets an env (its CUDA fallback must not show), then logs a real ManiSkill warning and
a real Python warning, which must both show.
"""

from __future__ import annotations

import subprocess
import sys

from clsdp.envs.quiet import UNINFORMATIVE_MESSAGES

SCRIPT = """
import warnings

import mani_skill
import torch
from mani_skill.envs.utils.system.backend import parse_sim_and_render_backend
from mani_skill.utils.logging_utils import logger

def both_messages():
    mani_skill.get_commit_info()  # "not installed with git" (a pip install)
    parse_sim_and_render_backend("physx_cpu", "sapien_cuda")  # the CUDA fallback (no CUDA device)

print("cuda:", torch.cuda.is_available(), flush=True)
both_messages()  # before the filter: both show
from clsdp.envs.make import make_env

env = make_env("LiftBarrier", obs_mode="rgb", camera_size=(32, 32))
env.reset(seed=0)
both_messages()  # after: neither shows
logger.warning("a ManiSkill warning that matters")
warnings.warn("a Python warning that matters")
env.close()
"""


def test_make_env_drops_the_uninformative_maniskill_warnings_only() -> None:
    done = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    git, cuda = UNINFORMATIVE_MESSAGES
    assert done.stderr.count(git) == 1, "ManiSkill's git warning shows once: before make_env, not after"
    if "cuda: False" in done.stdout:  # only a machine without CUDA falls back
        assert done.stderr.count(cuda) == 1, "ManiSkill's CUDA fallback shows once: before make_env, not after"
    assert "WARNING - a ManiSkill warning that matters" in done.stderr
    assert "UserWarning: a Python warning that matters" in done.stderr
