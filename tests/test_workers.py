"""`clsdp.workers.run_in_workers`: results as a serial map, setup once per worker, a failing setup
raises `WorkerStartError` instead of hanging."""

from __future__ import annotations

import os
import subprocess
import sys
from contextlib import closing

import pytest

from clsdp.workers import WorkerStartError, run_in_workers


def _setup(base: int) -> dict:
    return {"base": base, "pid": os.getpid()}


def _task(state: dict, item: int) -> tuple[int, int]:
    return state["base"] + item * item, state["pid"]


@pytest.mark.parametrize("workers", [1, 2])
def test_results_equal_a_serial_map_from_other_processes(workers: int) -> None:
    items = list(range(7))
    results = list(run_in_workers(_setup, (10,), _task, items, workers, desc="test"))
    assert sorted(value for value, _ in results) == [10 + i * i for i in items]
    pids = {pid for _, pid in results}
    assert os.getpid() not in pids and 1 <= len(pids) <= workers


def test_closing_early_stops_the_workers() -> None:
    with closing(run_in_workers(_setup, (0,), _task, list(range(50)), 2)) as results:
        first = next(results)
    assert first[0] in {i * i for i in range(50)}


def test_bad_worker_count_and_no_items() -> None:
    with pytest.raises(ValueError, match="workers must be >= 1, got 0"):
        run_in_workers(_setup, (0,), _task, [1], 0)
    assert list(run_in_workers(_setup, (0,), _task, [], 2)) == []


FAILING_SETUP = """
import multiprocessing, operator
from clsdp.workers import WorkerStartError, run_in_workers
try:
    list(run_in_workers(int, ("not a number",), operator.add, [1, 2, 3], 2))
except WorkerStartError as error:
    print("raised:", error)
print("children left:", len(multiprocessing.active_children()))
"""


def test_failing_setup_raises_worker_start_error_instead_of_hanging() -> None:
    # In a subprocess with a timeout: before the fix, the pool restarted the failing worker forever.
    done = subprocess.run([sys.executable, "-c", FAILING_SETUP], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.splitlines() == [
        "raised: worker setup builtins.int failed: ValueError: invalid literal for int() with base 10: 'not a number'",
        "children left: 0",
    ]


def test_worker_start_error_is_a_runtime_error() -> None:
    assert issubclass(WorkerStartError, RuntimeError)  # commands that catch RuntimeError report it in one line
