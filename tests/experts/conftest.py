"""Fixtures for the expert tests: two LiftBarrier demos from `clsdp demos`, generated once per session."""

from __future__ import annotations

import pytest

from clsdp.experts.demos import DemoConfig, generate_demos

TASK = "LiftBarrier"


@pytest.fixture(scope="session")
def demos(tmp_path_factory: pytest.TempPathFactory) -> tuple[DemoConfig, dict]:
    """(config, manifest) of 2 expert demos (seeds 0 and 1, 32 x 32 cameras); tests must not write there."""
    out = tmp_path_factory.mktemp("demos")
    config = DemoConfig(task=TASK, num=2, out=out, workers=2, camera_height=32, camera_width=32)
    return config, generate_demos(config)
