"""Running `clsdp` in-process and checking that a refusal is one clear line."""

from __future__ import annotations

import pytest

from clsdp.cli import main


def train_error(argv: list[str]) -> str:
    """The one-line `clsdp train: error: ...` that `clsdp <argv>` exits with."""
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    message = str(exit_info.value.code)
    assert message.startswith("clsdp train: error: ") and "\n" not in message, message
    return message
