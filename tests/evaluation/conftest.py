"""Fixtures shared by the evaluation tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from clsdp.cli import main
from clsdp.data.build import BuildConfig, build_dataset
from helpers.demo_files import write_demo_file

FAST = ["--method", "wo_cls", "--steps", "1", "--batch-size", "2", "--warmup-steps", "0", "--checkpoint-every", "1",
        "--log-every", "1"]


@pytest.fixture(scope="session")
def run_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 1-step "w/o CLS" LiftBarrier run trained on a dataset of 12 x 16 demo cameras."""
    root = tmp_path_factory.mktemp("wo_cls_run")
    h5 = write_demo_file(root / "demos", steps=(20, 24))
    build_dataset(BuildConfig(demos=(h5,), out=root / "dataset.zarr", image_size=64, val_ratio=0.0))
    main(["train", "action-expert", *FAST, "--dataset", str(root / "dataset.zarr"), "--out", str(root / "run")])
    return root / "run"
