"""Run a task over many items in spawned worker processes, each with state it builds once.

`run_in_workers(setup, setup_args, task, items, workers)` starts `workers` spawned processes
(a `concurrent.futures.ProcessPoolExecutor`); each calls ``setup(*setup_args)`` once (to build
its env, team, ...) and then ``task(state, item)`` for every item it is handed. Results come back
as they finish (unordered).

A failing setup does not hang the run: the worker keeps the error and raises it as
`WorkerStartError` from each of its tasks, which reaches the parent. A worker that dies (a
segfault, a kill) raises `BrokenProcessPool` instead of losing its item. Stopping early (an
error, or closing the iterator) cancels the items not started and kills the workers, running
ones too. A worker dies with its parent, a SIGKILLed one included (Linux's parent-death signal,
set when the worker starts). The executor's parent side takes no lock a worker holds, so a kill cannot deadlock it
the way `multiprocessing.Pool.terminate` can (CPython issue 96995). `setup`, `task`, the
arguments and the results must be picklable (module-level functions and plain data).
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, TypeVar

from tqdm import tqdm

State = TypeVar("State")
Item = TypeVar("Item")
Result = TypeVar("Result")

_PR_SET_PDEATHSIG = 1
"""prctl(2) option: the signal the kernel sends this process when its parent dies."""

_WORKER: dict[str, Any] = {}
"""Inside a worker process: its state ("state") or the error its setup raised ("error")."""


class WorkerStartError(RuntimeError):
    """A worker process could not build its state; the message names the setup and its error."""


def _die_with_parent(parent: int) -> None:
    """Have the kernel kill this worker when its parent dies (Linux's parent-death signal), and end
    now if the parent died before it was set: a killed command leaves no worker behind."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:
        os._exit(1)


def _start(setup: Callable[..., Any], setup_args: tuple, parent: int) -> None:
    """Pool initializer: build the worker's state, or keep the error for the first task to raise."""
    _die_with_parent(parent)
    try:
        _WORKER["state"] = setup(*setup_args)
    except Exception as error:
        name = f"{getattr(setup, '__module__', '?')}.{getattr(setup, '__qualname__', repr(setup))}"
        _WORKER["error"] = WorkerStartError(f"worker setup {name} failed: {type(error).__name__}: {error}")


def _run(task: Callable[[Any, Item], Result], item: Item) -> Result:
    """Pool task: `task` on this worker's state, or raise the error its setup kept."""
    if "error" in _WORKER:
        raise _WORKER["error"]
    return task(_WORKER["state"], item)


def run_in_workers(setup: Callable[..., State], setup_args: tuple, task: Callable[[State, Item], Result],
                   items: Sequence[Item], workers: int, desc: str | None = None) -> Iterator[Result]:
    """Yield ``task(state, item)`` for every item, unordered, from `workers` spawned processes.

    Each process runs ``setup(*setup_args)`` once for its `state`; a setup that raises makes the
    iterator raise `WorkerStartError`. `desc` labels a progress bar over the items (None: no bar).
    Closing the iterator early (``break`` inside `contextlib.closing`) kills the workers.
    Even one worker is a separate process, so results do not depend on the number of workers.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    return _results(setup, setup_args, task, items, min(workers, len(items)), desc)


def _results(setup: Callable[..., State], setup_args: tuple, task: Callable[[State, Item], Result],
             items: Sequence[Item], processes: int, desc: str | None) -> Iterator[Result]:
    if not items:
        return
    executor = ProcessPoolExecutor(processes, mp_context=mp.get_context("spawn"), initializer=_start,
                                   initargs=(setup, setup_args, os.getpid()))
    try:
        futures = [executor.submit(_run, task, item) for item in items]
        for future in tqdm(as_completed(futures), total=len(futures), desc=desc, disable=desc is None):
            yield future.result()
    except BaseException:  # an error, or GeneratorExit from closing the iterator early
        _kill_workers(executor)
        raise
    finally:
        executor.shutdown(wait=True, cancel_futures=True)


def _kill_workers(executor: ProcessPoolExecutor) -> None:
    """Kill the executor's processes, busy ones too; the executor then fails what was left
    (`ProcessPoolExecutor.kill_workers` from Python 3.14 does this)."""
    for process in list((executor._processes or {}).values()):
        process.kill()
