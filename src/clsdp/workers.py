"""Run a task over many items in spawned worker processes, each with state it builds once.

`run_in_workers(setup, setup_args, task, items, workers)` starts `workers` spawned processes;
each calls ``setup(*setup_args)`` once (to build its env, team, ...) and then
``task(state, item)`` for every item it is handed. Results come back as they finish (unordered).

A failing setup does not hang the pool: multiprocessing would restart a worker whose
initializer raises, forever, and never return a result. Here the worker keeps the error and
raises it as `WorkerStartError` from its first task, which reaches the parent; the pool is then
terminated and the error propagates to the caller. `setup`, `task`, the arguments and the
results must be picklable (module-level functions and plain data).
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Iterator, Sequence
from functools import partial
from typing import Any, TypeVar

from tqdm import tqdm

State = TypeVar("State")
Item = TypeVar("Item")
Result = TypeVar("Result")

_WORKER: dict[str, Any] = {}
"""Inside a worker process: its state ("state") or the error its setup raised ("error")."""


class WorkerStartError(RuntimeError):
    """A worker process could not build its state; the message names the setup and its error."""


def _start(setup: Callable[..., Any], setup_args: tuple) -> None:
    """Pool initializer: build the worker's state, or keep the error for the first task to raise."""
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
    Closing the iterator early (``break`` inside `contextlib.closing`) terminates the workers.
    Even one worker is a separate process, so results do not depend on the number of workers.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    return _results(setup, setup_args, task, items, min(workers, len(items)), desc)


def _results(setup: Callable[..., State], setup_args: tuple, task: Callable[[State, Item], Result],
             items: Sequence[Item], processes: int, desc: str | None) -> Iterator[Result]:
    if not items:
        return
    with mp.get_context("spawn").Pool(processes, initializer=_start, initargs=(setup, setup_args)) as pool:
        results = pool.imap_unordered(partial(_run, task), items)
        yield from tqdm(results, total=len(items), desc=desc, disable=desc is None)
