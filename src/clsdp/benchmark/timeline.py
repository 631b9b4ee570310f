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
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

ENDS = ("done", "failed", "interrupted")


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


class Timeline:
    """Append to and read one benchmark's timeline file."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    def append(self, event: str, what: str, seconds: float | None = None) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tail = "" if seconds is None else f" {seconds:.1f}s"
        with open(self.path, "a") as f:
            f.write(f"{_stamp()} {event} {what}{tail}\n")

    def events(self) -> list[Event]:
        if not self.path.is_file():
            return []
        events = []
        for line in self.path.read_text().splitlines():
            parts = line.split(" ", 2)
            if len(parts) < 3:
                continue
            stamp, event, what = parts
            seconds = None
            if event in ENDS and what.endswith("s") and " " in what:
                step, _, tail = what.rpartition(" ")
                try:
                    what, seconds = step, float(tail[:-1])
                except ValueError:
                    pass
            events.append(Event(stamp, event, what, seconds))
        return events

    def measured(self) -> dict[str, float]:
        """Step id -> seconds over its ended attempts."""
        totals: dict[str, float] = {}
        for e in self.events():
            if e.event in ENDS and e.seconds is not None:
                totals[e.what] = totals.get(e.what, 0.0) + e.seconds
        return totals

    def starts(self) -> list[str]:
        """Step ids in the order they were started (one entry per attempt)."""
        return [e.what for e in self.events() if e.event == "start"]
