"""The plan as a graph of units with resources, for an executor that runs independent steps at the same
time on a cluster (`clsdp.benchmark.ray_runner`); nothing here needs Ray.

A unit is one step still to do (`Plan.todo`) or one part of a split evaluation (`eval_parts.py`),
with the CPUs and GPUs it takes from the node that runs it and the units it must wait for: the
steps to do among those whose outputs it reads (`steps.step_needs`; a finished one is read from
disk). Its resources are what the step's `clsdp` processes use at once: the `workers` processes of
demos, depth and evaluation; one process for the dataset, the report and a merge of parts; a
training's `workers` runs (or one joint run of `workers` threads) side by side, with
`train_gpus` GPUs when the cluster has them. `format_dag` prints it for `--plan`.
"""

from __future__ import annotations

from dataclasses import dataclass

from clsdp.benchmark.config import BenchmarkConfig
from clsdp.benchmark.eval_parts import eval_parts, part_done
from clsdp.benchmark.plan import Plan
from clsdp.benchmark.steps import Part, Step, step_needs
from clsdp.benchmark.timeline import PART


@dataclass(frozen=True)
class RayOptions:
    """How `clsdp benchmark --executor ray` runs the plan."""

    address: str | None = None
    """The cluster (`ray.init(address=...)`: `auto`, or host:port of its head); None: start a Ray
    instance on this machine for the run."""
    eval_parts: int = 1
    """Split every evaluation into this many parts, each its own task (fewer when a cell has fewer episodes)."""
    train_gpus: float | None = None
    """GPUs of each training step (its runs share them); None: 1 on a cluster with GPUs, else 0."""

    def __post_init__(self) -> None:
        if self.eval_parts < 1:
            raise ValueError(f"--eval-parts must be >= 1, got {self.eval_parts}")
        if self.train_gpus is not None and self.train_gpus < 0:
            raise ValueError(f"--train-gpus must be >= 0, got {self.train_gpus}")

    def training_gpus(self, cluster_gpus: float) -> float:
        """`train_gpus`, or its default on a cluster of `cluster_gpus` GPUs."""
        if self.train_gpus is not None:
            return self.train_gpus
        return 1.0 if cluster_gpus > 0 else 0.0


@dataclass(frozen=True)
class Unit:
    """One task of the graph: a step still to do, or one part of a split evaluation."""

    step: Step
    cpus: float
    gpus: float | None
    """None: decided when the cluster is known (`RayOptions.train_gpus`)."""
    needs: tuple[str, ...]
    """Ids of the units it waits for."""
    part: Part | None = None
    parts: tuple[Part, ...] = ()
    """A split evaluation's merge: the parts it merges (every part, done ones included)."""

    @property
    def id(self) -> str:
        """The step's id; a part's is the evaluation's with `#<k>of<n>` (as its timeline lines)."""
        return self.step.id if self.part is None else f"{self.step.id}{PART}{self.part.label}"


def step_cpus(step: Step, config: BenchmarkConfig, part: Part | None = None) -> float:
    """The CPUs the step's processes use at once (a part: its workers)."""
    if part is not None:
        return float(min(config.workers, part.episodes))
    if step.kind in ("demos", "depth", "eval", "train"):
        return float(config.workers)
    return 1.0


def make_units(plan: Plan, options: RayOptions, cluster_gpus: float | None = None) -> list[Unit]:
    """The units of the plan's steps to do, in `build_steps` order (each after the units it needs);
    `cluster_gpus`: the cluster's GPUs (None: not known yet, training GPUs left open)."""
    config = plan.config
    train_gpus = options.training_gpus(cluster_gpus) if cluster_gpus is not None else options.train_gpus
    needs = step_needs(plan.steps)
    todo = {s.id for s in plan.todo()}
    units: list[Unit] = []
    for step in plan.todo():
        waits = tuple(n for n in needs[step.id] if n in todo)
        gpus = train_gpus if step.kind == "train" else 0.0
        parts = eval_parts(step, config, options.eval_parts) if step.kind == "eval" else []
        if len(parts) < 2:
            units.append(Unit(step, step_cpus(step, config), gpus, waits))
            continue
        pending = [Unit(step, step_cpus(step, config, p), 0.0, waits, part=p) for p in parts
                   if not part_done(step, config, plan.paths, p)]
        units += pending
        units.append(Unit(step, 1.0, 0.0, tuple(u.id for u in pending), parts=tuple(parts)))
    return units


def _gpus(gpus: float | None) -> str:
    return "auto" if gpus is None else f"{gpus:g}"


def format_dag(plan: Plan, units: list[Unit]) -> str:
    """The graph as plain text: every unit with its resources and what it waits for, and the steps skipped."""
    width = max([len(u.id) for u in units] + [4]) + 2
    lines = [f"ray executor: {len(units)} tasks for {len(plan.todo())} steps to do ({len(plan.steps) - len(plan.todo())} "
             "skipped: done or not needed); a task starts once those it needs are done, on any node with its "
             "CPUs and GPUs free",
             "", f"{'task':<{width}}{'cpu':>5}{'gpu':>6}  needs"]
    for unit in units:
        what = ", ".join(unit.needs) or "-"
        if unit.parts:
            what = f"{what} (merges parts {', '.join(p.label for p in unit.parts)})"
        lines.append(f"{unit.id:<{width}}{unit.cpus:>5g}{_gpus(unit.gpus):>6}  {what}")
    if any(u.gpus is None for u in units):
        lines.append("\ngpu auto: 1 per training on a cluster with GPUs, else 0 (--train-gpus sets it)")
    return "\n".join(lines)
