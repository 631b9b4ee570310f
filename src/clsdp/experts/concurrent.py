"""Arms that work through their own scripts at once, meeting only where a script says so.

`MultiArmExecutor.move` is a barrier: every arm of a phase waits for the slowest before the next
phase, so the faster one stands still for a number of steps it cannot observe (it depends on the
other arm's path). Here each arm starts its next step the moment its previous one ends; an arm
waits only at a `WaitFor` until another arm's script has passed the matching `Signal`. Paths are
planned when their step starts (from the arm's last commanded pose), so a target may be a callable
read at that moment, e.g. the pose of a cube another arm has just put down.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import sapien

from clsdp.experts.executor import GRIPPER_RAMP, MultiArmExecutor


@dataclass(frozen=True)
class Move:
    """Move the TCP to `target` (a pose, or a callable read when the move starts)."""

    target: sapien.Pose | Callable[[], sapien.Pose]
    phase: str


@dataclass(frozen=True)
class Grip:
    """Ramp the gripper command towards `command` for `steps` control steps."""

    command: float
    steps: int


@dataclass(frozen=True)
class Signal:
    """Mark `event` as passed (takes no control step)."""

    event: str


@dataclass(frozen=True)
class WaitFor:
    """Hold the last commanded pose until another arm has passed `event`."""

    event: str


Step = Move | Grip | Signal | WaitFor


@dataclass
class _Cursor:
    """One arm's place in its script and the per-step commands of the step it is executing."""

    script: Sequence[Step]
    index: int = 0
    pending: deque = field(default_factory=deque)
    """(arm waypoint or None, gripper command or None) per control step still to send."""

    @property
    def done(self) -> bool:
        return self.index == len(self.script) and not self.pending

    def start_next(self, ex: MultiArmExecutor, agent: int, events: set[str]) -> None:
        """Start script steps until one needs control steps (or a wait is not over)."""
        while not self.pending and self.index < len(self.script):
            step = self.script[self.index]
            if isinstance(step, WaitFor) and step.event not in events:
                return
            self.index += 1
            if isinstance(step, Signal):
                events.add(step.event)
            elif isinstance(step, Move):
                target = step.target() if callable(step.target) else step.target
                path = ex.plan(agent, target, step.phase)
                self.pending.extend((waypoint, None) for waypoint in path)
                ex.phase_steps.append((step.phase, len(path)))
            elif isinstance(step, Grip):
                self.pending.extend((None, value) for value in _ramp(ex.gripper[agent], step.command, step.steps))
                ex.phase_steps.append(("close" if step.command < 0 else "open", step.steps))

    def send(self, ex: MultiArmExecutor, agent: int) -> None:
        if not self.pending:
            return  # waiting or finished: the arm holds its last commanded target
        waypoint, gripper = self.pending.popleft()
        if waypoint is not None:
            ex.arm_targets[agent] = waypoint
        if gripper is not None:
            ex.gripper[agent] = gripper


def _ramp(start: float, target: float, steps: int) -> list[float]:
    """The gripper commands of `steps` steps moving by at most `GRIPPER_RAMP` a step towards `target`."""
    values, value = [], start
    for _ in range(steps):
        value = float(np.round(value + np.clip(target - value, -GRIPPER_RAMP, GRIPPER_RAMP), 6))
        values.append(value)
    return values


def run_concurrently(ex: MultiArmExecutor, scripts: dict[int, Sequence[Step]]) -> None:
    """Run every agent's script at once, one control step for all arms at a time, until all end.

    Raises `PlanningError` (from the executor) when a path cannot be planned or time runs out, and
    `RuntimeError` when every unfinished arm waits for an event no script will signal.
    """
    cursors = {agent: _Cursor(script) for agent, script in scripts.items()}
    events: set[str] = set()
    while True:
        passed = -1
        while passed != len(events):  # again while a signal may end another arm's wait
            passed = len(events)
            for agent, cursor in cursors.items():
                cursor.start_next(ex, agent, events)
        if all(cursor.done for cursor in cursors.values()):
            return
        if not any(cursor.pending for cursor in cursors.values()):
            waiting = {agent: c.script[c.index].event for agent, c in cursors.items() if not c.done}
            raise RuntimeError(f"deadlock: agents wait for events nobody signals: {waiting}")
        for agent, cursor in cursors.items():
            cursor.send(ex, agent)
        ex.step()
