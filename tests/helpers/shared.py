"""Session fixtures built once per test run, also when pytest-xdist runs the tests in several workers.

Each xdist worker is its own process with its own session: a plain session fixture is built once in
every worker. `build_once` builds under the run's common base folder instead, the first worker
to take the folder's file lock builds (the others wait on the lock), and every worker reads the
pickled result (paths and small records; the files stay where the build wrote them).
"""

from __future__ import annotations

import os
import pickle
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import pytest
from filelock import FileLock

T = TypeVar("T")


def build_once(tmp_path_factory: pytest.TempPathFactory, name: str, build: Callable[[Path], T]) -> T:
    """`build(folder)` once per test run (read-only for the tests afterwards); its picklable result."""
    if os.environ.get("PYTEST_XDIST_WORKER") is None:  # one process: an ordinary session fixture
        return build(tmp_path_factory.mktemp(name))
    common = tmp_path_factory.getbasetemp().parent  # the folder every worker's base folder lies in
    folder, result_file = common / name, common / f"{name}.pickle"
    with FileLock(str(common / f"{name}.lock")):
        if not result_file.is_file():
            folder.mkdir()
            result = build(folder)
            result_file.with_suffix(".tmp").write_bytes(pickle.dumps(result))
            result_file.with_suffix(".tmp").rename(result_file)
        return pickle.loads(result_file.read_bytes())
