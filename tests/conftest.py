"""Shared fixtures: a tiny text model on disk and a tiny experiment config (tests/helpers/tiny.py).

Also pins torch to one intra-op thread for the whole suite."""

import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from clsdp.config import ExperimentConfig  # noqa: E402
from helpers.tiny import save_tiny_bert, tiny_config  # noqa: E402

# The CPU is small and shared: one intra-op thread avoids OpenMP oversubscription (6x faster here).
torch.set_num_threads(1)


@pytest.fixture(scope="session")
def tiny_text_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return save_tiny_bert(tmp_path_factory.mktemp("tiny_bert"))


@pytest.fixture()
def tiny_cfg(tiny_text_dir: Path) -> ExperimentConfig:
    return tiny_config(tiny_text_dir)
