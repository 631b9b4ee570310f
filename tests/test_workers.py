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


SLEEPING_TASK = """
import os, time


def setup():
    return None


def task(state, item):
    os.write(1, f"{os.getpid()}\\n".encode())  # one write: the two workers' lines do not interleave
    time.sleep(120)
"""

SLEEPING_PARENT = """
import sleeping
from clsdp.workers import run_in_workers
list(run_in_workers(sleeping.setup, (), sleeping.task, [1, 2], 2))
"""


def _alive(pid: int) -> bool:
    """Whether `pid` runs (a zombie, dead but not yet reaped by its new parent, does not)."""
    try:
        state = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state not in ("Z", "X")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the parent-death signal is Linux's")
def test_workers_die_with_a_killed_parent(tmp_path) -> None:
    import signal
    import time

    (tmp_path / "sleeping.py").write_text(SLEEPING_TASK)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    parent = subprocess.Popen([sys.executable, "-c", SLEEPING_PARENT], stdout=subprocess.PIPE, text=True, env=env)
    try:
        workers = [int(parent.stdout.readline()) for _ in range(2)]  # both busy in their task
        assert all(_alive(pid) for pid in workers)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=30)
        deadline = time.monotonic() + 30
        while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not any(_alive(pid) for pid in workers), "a worker outlived its SIGKILLed parent"
    finally:
        parent.kill()
