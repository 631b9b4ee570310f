"""`clsdp benchmark --plan`: every step with its state and its estimated and measured hours."""

from __future__ import annotations

from dataclasses import dataclass, fields

from clsdp.benchmark.cost import CALIBRATION, estimate_seconds, remaining_seconds
from clsdp.benchmark.plan import DONE, Plan
from clsdp.benchmark.steps import geometry_methods
from clsdp.benchmark.timeline import Timeline


def _hours(seconds: float | None) -> str:
    return "-" if seconds is None else f"{seconds / 3600:.2f}"


@dataclass
class TaskHours:
    """One task's steps (or the report's) in seconds: estimated, left to do and measured."""

    steps: int = 0
    done: int = 0
    estimated: float = 0.0
    left: float = 0.0
    measured: float = 0.0


def task_hours(plan: Plan, measured: dict[str, float]) -> dict[str, TaskHours]:
    """Per task, in the plan's order ("report" for the report step); `measured`: the timeline's seconds per step id."""
    per_task: dict[str, TaskHours] = {}
    for step in plan.steps:
        status = plan.status[step.id]
        totals = per_task.setdefault(step.task or "report", TaskHours())
        totals.steps += 1
        totals.done += status.state == DONE
        totals.estimated += estimate_seconds(step, plan.config, plan.paths)
        totals.left += remaining_seconds(step, status, plan.config, plan.paths)
        totals.measured += measured.get(step.id) or 0.0
    return per_task


def format_plan(plan: Plan) -> str:
    """The plan as plain text (one line per step, then hours per task)."""
    config, paths = plan.config, plan.paths
    measured = Timeline(paths.timeline).measured()
    methods = [s.name for s in config.method_specs()]
    untuned = [r.task for r in config.tasks if not r.tuned]
    lines = [
        f"benchmark {config.name} ({config.source}): preset {config.preset}, {len(config.tasks)} tasks x "
        f"{len(methods)} methods ({', '.join(methods)}), {config.camera_size}x{config.camera_size} cameras, "
        f"{config.workers} workers",
        f"  outputs {paths.output_root} | results {paths.results_dir} | report {paths.report}.md",
        f"  estimated: per-step model calibrated on {CALIBRATION}; measured: {paths.timeline}",
    ]
    if untuned:
        lines.append(f"  untuned recipes (first guesses, not yet shown to learn): {', '.join(untuned)}")
    geometry = geometry_methods(config)
    if geometry:
        lines.append(f"  geometry ({', '.join(geometry)}): demos re-rendered with depth into {paths.output_root / 'demos_depth'}, "
                     "every dataset built from them with --geometry")
    width = max(len(s.label) for s in plan.steps) + 2
    lines += ["", f"{'step':<{width}}{'state':<12}{'est. h':>8}{'meas. h':>9}  detail"]
    for step in plan.steps:
        status = plan.status[step.id]
        lines.append(f"{step.label:<{width}}{status.state:<12}{_hours(estimate_seconds(step, config, paths)):>8}"
                     f"{_hours(measured.get(step.id)):>9}  {status.detail}")
    per_task = task_hours(plan, measured)
    per_task["all"] = TaskHours(*(sum(getattr(t, f.name) for t in per_task.values()) for f in fields(TaskHours)))
    lines += ["", f"{'task':<22}{'steps':>6}{'done':>6}{'est. h':>9}{'left h':>9}{'meas. h':>9}"]
    for task, t in per_task.items():
        lines.append(f"{task:<22}{t.steps:>6}{t.done:>6}{_hours(t.estimated):>9}{_hours(t.left):>9}{_hours(t.measured):>9}")
    lines.append("\nest. h: the whole step; left h: what the model gives for the steps still to do (resumed ones "
                 "from their progress); meas. h: the timeline's ended attempts. An evaluation's estimate is its upper "
                 "bound, every episode to the horizon.")
    return "\n".join(lines)
