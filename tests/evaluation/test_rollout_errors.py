"""Evaluation refuses bad rollout settings up front, and a worker that cannot start fails instead of hanging."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from clsdp.evaluation.rollout import RolloutSettings


@pytest.mark.parametrize("fields, message", [
    ({"camera_hw": (0, 32)}, r"camera_hw must be two sizes >= 1 \(height, width\), got \(0, 32\)"),
    ({"camera_hw": (32, -1)}, r"camera_hw must be two sizes >= 1 \(height, width\), got \(32, -1\)"),
    ({"render_profile": "bogus"}, r"render_profile must be one of \('fast', 'stock'\), got 'bogus'"),
])
def test_bad_settings_are_refused_naming_the_field(fields: dict, message: str) -> None:
    with pytest.raises(ValueError, match=f"^{message}$"):
        RolloutSettings(task="LiftBarrier", make_team=None, **fields)


FAILING_TEAM = """
import functools
from clsdp.evaluation.rollout import RolloutSettings, evaluate
from clsdp.seeds import eval_seeds
from clsdp.workers import WorkerStartError
settings = RolloutSettings(task="LiftBarrier", make_team=functools.partial(int, "not a team"), camera_hw=(32, 32))
try:
    evaluate(settings, eval_seeds(2), workers=1)
except WorkerStartError as error:
    print(error)
"""


def test_team_that_cannot_be_built_raises_worker_start_error_instead_of_hanging() -> None:
    done = subprocess.run([sys.executable, "-c", FAILING_TEAM], capture_output=True, text=True, timeout=180,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == ("worker setup clsdp.evaluation.rollout._start_worker failed: "
                                   "ValueError: invalid literal for int() with base 10: 'not a team'")
