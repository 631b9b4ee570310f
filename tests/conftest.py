"""Shared fixtures: a tiny text model on disk and a tiny experiment config (tests/helpers/tiny.py),
two LiftBarrier expert demos and a tiny real LiftBarrier store with depth and point clouds
(tests/helpers/geometry_store.py); the last two are built once per test run, whatever the number
of pytest-xdist workers (tests/helpers/shared.py).

Also pins torch to one intra-op thread for the whole suite."""

import sys
from pathlib import Path
from typing import TYPE_CHECKING

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from clsdp.config import ExperimentConfig  # noqa: E402
from helpers.shared import build_once  # noqa: E402
from helpers.tiny import save_tiny_bert, tiny_config  # noqa: E402

if TYPE_CHECKING:
    from clsdp.experts.demos import DemoConfig
    from helpers.geometry_store import GeometryStore

# The CPU is small and shared: one intra-op thread avoids OpenMP oversubscription (6x faster here).
torch.set_num_threads(1)

LONGEST_FILES = ("benchmark/test_benchmark_smoke.py", "evaluation/test_rollout.py", "evaluation/test_eval_resume.py")
"""The files that take longest (`pytest --durations=0`), collected first: pytest-xdist's worksteal
hands each worker one contiguous half of the collection, so the first worker starts on them while
the second runs the many short files, and whichever ends first steals from the other's tail."""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    tests = Path(__file__).resolve().parent

    def rank(item: pytest.Item) -> int:
        path = item.path.relative_to(tests).as_posix() if item.path.is_relative_to(tests) else ""
        return LONGEST_FILES.index(path) if path in LONGEST_FILES else len(LONGEST_FILES)

    items.sort(key=rank)  # stable: every file keeps its own order


@pytest.fixture(scope="session")
def tiny_text_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return save_tiny_bert(tmp_path_factory.mktemp("tiny_bert"))


@pytest.fixture()
def tiny_cfg(tiny_text_dir: Path) -> ExperimentConfig:
    return tiny_config(tiny_text_dir)


@pytest.fixture(scope="session")
def liftbarrier_geometry_store(tmp_path_factory: pytest.TempPathFactory) -> "GeometryStore":
    """A real LiftBarrier store built with `--geometry` (2 expert episodes, seeds 0 and 1, 64 x 64
    cameras, image size 32, one training and one validation episode); built once per test run
    (about half a minute), read-only for the tests."""
    from helpers.geometry_store import make_geometry_store  # imports ManiSkill: only when used

    return build_once(tmp_path_factory, "geometry_store", make_geometry_store)


def _two_liftbarrier_demos(folder: Path) -> "tuple[DemoConfig, dict]":
    from clsdp.experts.demos import DemoConfig, generate_demos  # imports ManiSkill: only when used

    config = DemoConfig(task="LiftBarrier", num=2, out=folder, workers=2, camera_height=32, camera_width=32)
    return config, generate_demos(config)


@pytest.fixture(scope="session")
def liftbarrier_demos(tmp_path_factory: pytest.TempPathFactory) -> "tuple[DemoConfig, dict]":
    """(config, manifest) of 2 LiftBarrier expert demos from `clsdp demos` (seeds 0 and 1, 32 x 32
    cameras); read-only for the tests."""
    return build_once(tmp_path_factory, "liftbarrier_demos", _two_liftbarrier_demos)
