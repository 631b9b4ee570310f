"""`clsdp.workers.run_in_workers`: results as a serial map, setup once per worker, a failing setup
raises `WorkerStartError` and a dying worker `BrokenProcessPool` instead of hanging."""

from __future__ import annotations

import multiprocessing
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
    assert multiprocessing.active_children() == []


def test_bad_worker_count_and_no_items() -> None:
    with pytest.raises(ValueError, match="workers must be >= 1, got 0"):
        run_in_workers(_setup, (0,), _task, [1], 0)
    assert list(run_in_workers(_setup, (0,), _task, [], 2)) == []


FAILING_SETUP = """
import multiprocessing, operator
from clsdp.workers import WorkerStartError, run_in_workers
errors = set()
for workers in [1, 2] * 8:  # repeated: stopping while a worker is still sending its error once deadlocked
    try:
        list(run_in_workers(int, ("not a number",), operator.add, [1, 2, 3], workers))
    except WorkerStartError as error:
        errors.add(str(error))
for error in errors:
    print("raised:", error)
print("children left:", len(multiprocessing.active_children()))
"""


def test_failing_setup_raises_worker_start_error_instead_of_hanging() -> None:
    # In a subprocess with a timeout: a multiprocessing.Pool restarted the failing worker forever, and
    # its terminate() could deadlock on a worker killed while sending (CPython issue 96995).
    done = subprocess.run([sys.executable, "-c", FAILING_SETUP], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.splitlines() == [
        "raised: worker setup builtins.int failed: ValueError: invalid literal for int() with base 10: 'not a number'",
        "children left: 0",
    ]


def test_worker_start_error_is_a_runtime_error() -> None:
    assert issubclass(WorkerStartError, RuntimeError)  # commands that catch RuntimeError report it in one line


DYING_WORKER = """
import multiprocessing, os, signal
from concurrent.futures.process import BrokenProcessPool
from clsdp.workers import run_in_workers
try:  # each worker's state is its pid; the third item makes its worker kill itself
    list(run_in_workers(os.getpid, (), os.kill, [0, 0, signal.SIGKILL, 0, 0], 2))
except BrokenProcessPool:
    print("raised: BrokenProcessPool")
print("children left:", len(multiprocessing.active_children()))
"""


def test_a_worker_that_dies_raises_broken_process_pool_instead_of_hanging() -> None:
    # A segfault or a kill inside a task: multiprocessing.Pool would wait for the lost item forever.
    done = subprocess.run([sys.executable, "-c", DYING_WORKER], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.splitlines() == ["raised: BrokenProcessPool", "children left: 0"]
