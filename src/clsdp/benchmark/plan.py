"""The benchmark as a plan: every step (`clsdp.benchmark.steps`) with its status, from its output's
check (`clsdp.benchmark.checks`).

A step is only needed for an output someone still needs: a cell (task x method) whose results file
is complete needs no training (so committed results are never retrained), a stage is needed only for
the agents whose later stage is still to do, and the demos, the depth files and the dataset only
while a training of the task is. A conflicting output that is needed stops the run: it refuses to
touch it and names what to delete.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from clsdp.benchmark.checks import (
    Check,
    check_dataset,
    check_demos,
    check_depth,
    check_report,
    check_results,
    check_training,
    find_dataset,
)
from clsdp.benchmark.config import BenchmarkConfig
from clsdp.benchmark.steps import REPORT_STEP, BenchmarkPaths, Step, build_steps, needs_geometry

DONE, TODO, NOT_NEEDED, CONFLICT = "done", "to do", "not needed", "conflict"


@dataclass(frozen=True)
class Status:
    state: str
    """done, to do, not needed (an output downstream is complete) or conflict."""
    detail: str = ""
    agents: tuple[int | None, ...] = ()
    """train: the runs still to do."""
    left: float = 0.0
    """Fraction of the step still to do (a training: of its least advanced run still to do)."""
    rebuild: bool = False


@dataclass
class Plan:
    config: BenchmarkConfig
    paths: BenchmarkPaths
    steps: list[Step]
    status: dict[str, Status] = field(default_factory=dict)
    """Step id -> its status when the plan was made."""

    def todo(self) -> list[Step]:
        return [s for s in self.steps if self.status[s.id].state == TODO]

    def conflicts(self) -> list[Step]:
        return [s for s in self.steps if self.status[s.id].state == CONFLICT]


def _state(check: Check, needed: bool) -> str:
    if check.complete:
        return DONE
    if not needed:
        return NOT_NEEDED
    return CONFLICT if check.conflict else TODO


def _status(check: Check, needed: bool, **extra) -> Status:
    state = _state(check, needed)
    detail = check.conflict if state == CONFLICT else check.detail
    return Status(state, detail, left=check.left if state == TODO else 0.0, rebuild=check.rebuild, **extra)


def make_plan(config: BenchmarkConfig, paths: BenchmarkPaths) -> Plan:
    """Every step with its status, read from the outputs on disk (nothing is written)."""
    steps = build_steps(config)
    plan = Plan(config, paths, steps)
    by_task: dict[str, list[Step]] = {}
    for step in steps:
        by_task.setdefault(step.task, []).append(step)
    for recipe in config.tasks:
        task_steps = by_task[recipe.task]
        training_needed, geometry_needed = False, []
        found = find_dataset(paths, recipe.task)
        fingerprint = found.fingerprint
        for spec in config.method_specs():
            cell = [s for s in task_steps if s.method == spec.name]
            evaluation = cell[-1]
            results = check_results(recipe, evaluation, paths, config.preset, fingerprint, config.seed_split)
            plan.status[evaluation.id] = Status(CONFLICT, results.conflict) if results.conflict else \
                _status(results, needed=True)
            needed = set(cell[0].agents) if plan.status[evaluation.id].state == TODO else set()
            for step in reversed(cell[:-1]):  # the stages, the deployed one first
                checks = {a: check_training(recipe, step, a, paths, config.preset, fingerprint) for a in step.agents}
                todo = tuple(a for a in step.agents if a in needed and not checks[a].complete)
                conflict = next((c.conflict for a, c in checks.items() if a in todo and c.conflict), "")
                left = max((checks[a].left for a in todo), default=0.0)
                detail = "steps " + ", ".join(c.detail for c in checks.values())
                if all(c.complete for c in checks.values()):
                    plan.status[step.id] = Status(DONE, detail)
                elif conflict:
                    plan.status[step.id] = Status(CONFLICT, conflict)
                elif todo:
                    plan.status[step.id] = Status(TODO, detail, agents=todo, left=left)
                else:
                    plan.status[step.id] = Status(NOT_NEEDED, detail)
                training_needed |= bool(todo)
                if todo and needs_geometry(spec) and spec.name not in geometry_needed:
                    geometry_needed.append(spec.name)
                needed = set(todo)
        data_steps = {s.kind: s for s in task_steps if s.kind in ("demos", "depth", "dataset")}
        dataset = check_dataset(config, recipe, paths, found, tuple(geometry_needed))
        plan.status[data_steps["dataset"].id] = _status(dataset, training_needed)
        source_needed = plan.status[data_steps["dataset"].id].state == TODO
        if "depth" in data_steps:  # the dataset is built from the depth files, which are rendered from the demos
            plan.status[data_steps["depth"].id] = _status(check_depth(config, recipe, paths), source_needed)
            source_needed = plan.status[data_steps["depth"].id].state == TODO
        plan.status[data_steps["demos"].id] = _status(check_demos(config, recipe, paths), source_needed)
    report = check_report(paths)
    plan.status[REPORT_STEP] = Status(CONFLICT, report.conflict) if report.conflict else _status(report, needed=True)
    return plan
