"""Fixtures shared by the evaluation tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from clsdp.cli import main
from helpers.cli import FAST_TRAIN
from helpers.demo_files import build_fake_store

FAST = ["--method", "wo_cls", "--steps", "1", *FAST_TRAIN]


@pytest.fixture(scope="session")
def run_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 1-step "w/o CLS" LiftBarrier run trained on a dataset of 12 x 16 demo cameras."""
    root = tmp_path_factory.mktemp("wo_cls_run")
    store = build_fake_store(root)
    main(["train", "action-expert", *FAST, "--dataset", str(store), "--out", str(root / "run")])
    return root / "run"
