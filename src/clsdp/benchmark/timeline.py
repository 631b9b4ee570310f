"""The benchmark's timeline: one appended line per event, the record of how long each step took.

    2026-12-20T10:00:00Z run clsdp benchmark --config cpu (commit 1a2b3c; AMD EPYC, 2 CPUs, reference 0.251s)
    2026-12-20T10:00:01Z start LiftBarrier/demos
    2026-12-20T10:05:43Z done LiftBarrier/demos 342.1s
    2026-12-20T10:05:43Z start LiftBarrier/dataset
    2026-12-20T10:06:00Z interrupted LiftBarrier/dataset 17.0s

An attempt ends `done`, `failed` or `interrupted` (Ctrl-C or SIGTERM; a SIGKILL leaves a `start`
without an end, which is not counted). A `run` line names the machine (`machine.py`); lines written
before 2026-12-24 name only the commit. The measured time of a step is the sum of its ended
attempts, so a resumed training counts every stretch it ran. The file lives in the results folder,
beside the results it timed, and is committed with them.

A step run on a Ray cluster (`clsdp.benchmark.ray_runner`) names the node it ran on, and a part of
an evaluation split across workers has the evaluation's id with `#<k>of<n>`; a part's time counts
towards its evaluation's:

    2026-12-20T10:06:00Z start LiftBarrier/clsdp/eval#1of2 node=gpu017:3f2a9c1b
    2026-12-20T10:07:12Z done LiftBarrier/clsdp/eval#1of2 72.0s node=gpu017:3f2a9c1b

Steps on several nodes append to one file (on the cluster's shared file system), each line
under an exclusive `flock`.
"""

from __future__ import annotations

import contextlib
import fcntl
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

ENDS = ("done", "failed", "interrupted")
PART = "#"
"""Separates an evaluation's id from its part (`LiftBarrier/clsdp/eval#1of2`)."""
NODE = "node="


def _stamp() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


@dataclass(frozen=True)
class Event:
    stamp: str
    event: str
    """run, start, done, failed or interrupted."""
    what: str
    """The step id (or, for `run`, the command line)."""
    seconds: float | None = None
    node: str | None = None
    """The Ray node that ran the step (None: the run's machine)."""


@dataclass
class Attempt:
    """One attempt at a step; `seconds` is set when it ends."""

    seconds: float = 0.0


class Timeline:
    """Append to and read one benchmark's timeline file."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    def append(self, event: str, what: str, seconds: float | None = None, node: str | None = None) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tail = ("" if seconds is None else f" {seconds:.1f}s") + ("" if node is None else f" {NODE}{node}")
        with open(self.path, "a") as f:
            fcntl.flock(f, fcntl.LOCK_EX)  # released when the file closes
            f.write(f"{_stamp()} {event} {what}{tail}\n")

    @contextlib.contextmanager
    def attempt(self, what: str, node: str | None = None) -> Iterator[Attempt]:
        """Record one attempt at step `what`: `start`, then `done`, `interrupted` (KeyboardInterrupt) or
        `failed` (any other exception, re-raised) with its seconds."""
        start, attempt = time.perf_counter(), Attempt()
        self.append("start", what, node=node)
        try:
            yield attempt
        except BaseException as error:
            end = "interrupted" if isinstance(error, KeyboardInterrupt) else "failed"
            self.append(end, what, time.perf_counter() - start, node)
            raise
        attempt.seconds = time.perf_counter() - start
        self.append("done", what, attempt.seconds, node)

    def events(self) -> list[Event]:
        if not self.path.is_file():
            return []
        events = []
        for line in self.path.read_text().splitlines():
            parts = line.split(" ", 2)
            if len(parts) < 3:
                continue
            stamp, event, what = parts
            seconds, node = None, None
            if event == "start" or event in ENDS:
                what, *tail = what.split(" ")
                for token in tail:
                    if token.startswith(NODE):
                        node = token.removeprefix(NODE)
                    elif event in ENDS and token.endswith("s"):
                        with contextlib.suppress(ValueError):
                            seconds = float(token[:-1])
            events.append(Event(stamp, event, what, seconds, node))
        return events

    def measured(self) -> dict[str, float]:
        """Step id -> seconds over its ended attempts (an evaluation's parts' included)."""
        totals: dict[str, float] = {}
        for e in self.events():
            if e.event in ENDS and e.seconds is not None:
                step = e.what.partition(PART)[0]
                totals[step] = totals.get(step, 0.0) + e.seconds
        return totals

    def starts(self) -> list[str]:
        """Step ids in the order they were started (one entry per attempt)."""
        return [e.what for e in self.events() if e.event == "start"]
