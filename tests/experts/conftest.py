"""Fixtures for the expert tests: the session's two LiftBarrier demos (tests/conftest.py)."""

from __future__ import annotations

import pytest

from clsdp.experts.demos import DemoConfig


@pytest.fixture()
def demos(liftbarrier_demos: tuple[DemoConfig, dict]) -> tuple[DemoConfig, dict]:
    """(config, manifest) of 2 expert demos (seeds 0 and 1, 32 x 32 cameras); tests must not write there."""
    return liftbarrier_demos
