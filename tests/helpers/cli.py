"""Running `clsdp` in-process: the options of a fast `clsdp train`, and checking that a refusal is one
clear line."""

from __future__ import annotations

import pytest

from clsdp.cli import main

FAST_TRAIN = ["--batch-size", "2", "--warmup-steps", "0", "--checkpoint-every", "1", "--log-every", "1"]
"""`clsdp train` options for a test run: tiny batches, no warm-up, a checkpoint and a log line every step
(the tests add the method, agent, steps and data)."""


def train_error(argv: list[str]) -> str:
    """The one-line `clsdp train: error: ...` that `clsdp <argv>` exits with."""
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    message = str(exit_info.value.code)
    assert message.startswith("clsdp train: error: ") and "\n" not in message, message
    return message
