"""The six tasks by name, without importing the simulator (cheap to import from the CLI)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TaskSpec:
    """Static facts of one registered task."""

    name: str
    num_agents: int
    max_episode_steps: int
    handover: tuple[str, ...] = ()
    """Objects placed in turn, one arm each (the stacking tasks' cubes, bottom first): each reports
    `<object>_placed` and `<object>_over_goal`, from which the report reads every hand-over."""

    @property
    def env_id(self) -> str:
        """Gymnasium id, e.g. ``LiftBarrier-rf``."""
        return f"{self.name}-rf"


TASK_SPECS: dict[str, TaskSpec] = {
    spec.name: spec
    for spec in (
        TaskSpec("LiftBarrier", 2, 500),
        TaskSpec("PlaceFood", 2, 500),
        TaskSpec("TwoRobotsStackCube", 2, 500, handover=("cubeA", "cubeB")),
        TaskSpec("CameraAlignment", 3, 1500),
        TaskSpec("ThreeRobotsStackCube", 3, 800, handover=("cubeA", "cubeB", "cubeC")),
        TaskSpec("TakePhoto", 4, 1500),
    )
}


class UnknownTaskError(KeyError):
    """A task name that is not registered; the `clsdp` entry point turns it into one error line."""

    def __str__(self) -> str:
        return str(self.args[0])


def task_spec(task: str) -> TaskSpec:
    """Look a task up by name (``LiftBarrier``) or gym id (``LiftBarrier-rf``)."""
    name = task[:-3] if task.endswith("-rf") else task
    if name not in TASK_SPECS:
        raise UnknownTaskError(f"unknown task {task!r}; choose one of: {', '.join(TASK_SPECS)}")
    return TASK_SPECS[name]
