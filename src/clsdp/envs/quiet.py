"""Drop the ManiSkill log messages that tell a clsdp user nothing, and only those.

ManiSkill 3.0.1 logs two warnings that every run on a CPU-only pip install repeats: the render
device falling back from CUDA to the CPU (once per env, so once per evaluation worker and video
env; clsdp renders on the CPU by design) and "not installed with git" (once per recorded demo
file, from `mani_skill.get_commit_info`). A quickstart printed about 160 of them. `quiet_simulator_logs`
adds one filter to ManiSkill's logger that drops exactly these messages: every other ManiSkill
warning, and every Python warning, still shows. `clsdp.envs.make.make_env` calls it, so every
process that builds an env, spawned workers included, has it before the first message.

Reads and writes nothing.
"""

from __future__ import annotations

import logging

MANISKILL_LOGGER = "mani_skill "
"""ManiSkill's logger (`mani_skill.utils.logging_utils.logger`); the trailing space is ManiSkill's."""

UNINFORMATIVE_MESSAGES = (
    "mani_skill is not installed with git.",
    'but CUDA device was not found. Falling back to "cpu" device.',
)
"""Fragments of the ManiSkill messages dropped (see the module docstring); nothing else is."""


class _DropUninformative(logging.Filter):
    """Drops a log record whose message holds one of `UNINFORMATIVE_MESSAGES`."""

    def filter(self, record: logging.LogRecord) -> bool:
        message = record.getMessage()
        return not any(fragment in message for fragment in UNINFORMATIVE_MESSAGES)


def quiet_simulator_logs() -> None:
    """Add the filter to ManiSkill's logger (once per process; the logger need not exist yet)."""
    logger = logging.getLogger(MANISKILL_LOGGER)
    if not any(isinstance(f, _DropUninformative) for f in logger.filters):
        logger.addFilter(_DropUninformative())
