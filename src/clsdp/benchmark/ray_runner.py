"""`clsdp benchmark --executor ray`: the plan's steps as Ray tasks, each started once the steps it needs
are done (`dag.make_units`), on whatever node has its CPUs and GPUs free; docs/cluster.md.

    clsdp benchmark --config cpu --executor ray                                  # a Ray instance on this machine
    clsdp benchmark --config cpu --executor ray --ray-address auto --eval-parts 4  # the cluster this node joined

A task does its step as the local runner does (`runner.execute_step`: the same `clsdp` commands and
checks), in the driver's working directory, so that the config's relative paths resolve as on the
driver: on a cluster that directory and the output root are on its shared file system. A part of a
split evaluation runs its block's `clsdp eval`, and the evaluation's task merges the parts
(`eval_parts.py`). Each task appends its start and end, with its node, to the timeline. Only this
module imports Ray (the `ray` extra: `pip install 'clsdp[ray]'`).

Ctrl-C or SIGTERM stops the driver as it stops the local runner: it cancels the tasks (a running one
gets a KeyboardInterrupt: its processes are stopped, the attempt recorded as interrupted) and
leaves every finished output in place. A driver killed outright, or a cluster that goes down,
takes its tasks with it (Ray ends the workers of a dead driver; their `clsdp` processes die with
them); the next run plans from the files on disk and resumes, as after the local runner.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import ray
from rich.console import Console

from clsdp.benchmark.config import BenchmarkConfig
from clsdp.benchmark.dag import RayOptions, Unit, make_units
from clsdp.benchmark.eval_parts import merge_parts
from clsdp.benchmark.plan import Plan, Status, make_plan
from clsdp.benchmark.runner import (
    BenchmarkError,
    eval_job,
    execute_step,
    lock_output,
    refuse_conflicts,
    report_due,
    run_jobs,
    sigterm_as_interrupt,
)
from clsdp.benchmark.steps import BenchmarkPaths
from clsdp.benchmark.timeline import Timeline
from clsdp.provenance import git_commit

RETRIES = 2
"""Reruns of a task whose worker or node died (a step resumes from its files); a step that fails is not rerun."""
STOP_SECONDS = 60.0
"""How long a stopped driver waits for its interrupted tasks to stop their processes, before killing them."""
POLL_SECONDS = 1.0


@dataclass(frozen=True)
class TaskContext:
    """What every task of one run gets."""

    config: BenchmarkConfig
    paths: BenchmarkPaths
    invocation: str
    workdir: Path
    """The driver's working directory (the config's relative paths resolve against it)."""


@dataclass(frozen=True)
class UnitResult:
    id: str
    node: str
    seconds: float
    ran: bool
    """False: nothing to do when it started (a report already current)."""


def node_name() -> str:
    """`<host>:<first 8 hex digits of the Ray node id>`: which node ran a step, in the timeline."""
    return f"{socket.gethostname()}:{ray.get_runtime_context().get_node_id()[:8]}"


@contextlib.contextmanager
def _task_environment(workdir: Path, gpus: float | None) -> Iterator[None]:
    """The driver's working directory, and no GPU for a task given none (Ray leaves CUDA_VISIBLE_DEVICES
    as it is there, and `clsdp train` takes any GPU it sees); both restored for the worker's next task."""
    previous_dir, previous_gpus = os.getcwd(), os.environ.get("CUDA_VISIBLE_DEVICES")
    os.chdir(workdir)
    if not gpus:
        os.environ["CUDA_VISIBLE_DEVICES"] = ""
    try:
        yield
    finally:
        os.chdir(previous_dir)
        if previous_gpus is None:
            os.environ.pop("CUDA_VISIBLE_DEVICES", None)
        else:
            os.environ["CUDA_VISIBLE_DEVICES"] = previous_gpus


def run_unit(unit: Unit, context: TaskContext, status: Status, *needed: UnitResult) -> UnitResult:
    """A task's body: the unit's step (or part, or merge of parts) on this node, timed in the timeline.
    `needed`: the results of the units it waited for (Ray starts it once they are done)."""
    node = node_name()
    config, paths = context.config, context.paths
    with _task_environment(context.workdir, unit.gpus):
        if unit.step.kind == "report" and not report_due(paths):
            return UnitResult(unit.id, node, 0.0, ran=False)
        with Timeline(paths.timeline).attempt(unit.id, node) as attempt:
            if unit.part is not None:
                run_jobs([eval_job(unit.step, config, paths, unit.part)], 1)
            elif unit.parts:
                merge_parts(unit.step, config, paths, list(unit.parts), context.invocation)
            else:
                execute_step(unit.step, status, config, paths, context.invocation)
    return UnitResult(unit.id, node, attempt.seconds, ran=True)


_remote_unit = ray.remote(run_unit)


@dataclass(frozen=True)
class Cluster:
    nodes: int
    cpus: float
    gpus: float
    largest_node_cpus: float

    @property
    def description(self) -> str:
        return f"ray {ray.__version__}, {self.nodes} node{'s' * (self.nodes != 1)}, {self.cpus:g} CPUs, {self.gpus:g} GPUs"


@contextlib.contextmanager
def connected(address: str | None) -> Iterator[Cluster]:
    """Connect to the cluster at `address` (None: start a Ray instance here) for the block, unless this
    process already is; yields what it has now."""
    started = not ray.is_initialized()
    if started:
        try:
            ray.init(address=address, logging_level=logging.WARNING)
        except ConnectionError as error:
            raise BenchmarkError(f"cannot reach the Ray cluster at {address}: {error}") from None
    try:
        alive = [n for n in ray.nodes() if n.get("Alive")]
        resources = ray.cluster_resources()
        yield Cluster(len(alive), resources.get("CPU", 0.0), resources.get("GPU", 0.0),
                      max((n.get("Resources", {}).get("CPU", 0.0) for n in alive), default=0.0))
    finally:
        if started:
            ray.shutdown()


def _cause(error: ray.exceptions.RayTaskError) -> str:
    """The exception a task raised, as one line (a step's BenchmarkError reads as the local runner's)."""
    cause = getattr(error, "cause", None)
    if isinstance(cause, BenchmarkError):
        return str(cause)
    return f"{type(cause).__name__}: {cause}" if cause is not None else str(error).splitlines()[0]


class RayRunner:
    """Submits one plan's units to a Ray cluster and waits for them."""

    def __init__(self, plan: Plan, options: RayOptions, invocation: str, console: Console | None = None) -> None:
        self.plan, self.options, self.invocation = plan, options, invocation
        self.console = console or Console()

    def run(self) -> list[str]:
        """Run every step to do; return the ids of the steps that ran."""
        refuse_conflicts(self.plan)
        config, paths = self.plan.config, self.plan.paths
        if not self.plan.todo():
            self.console.print(f"benchmark {config.name}: every step is done")
            return []
        # SIGTERM's handler after ray.init's own, which would abort the driver without cancelling its tasks
        with lock_output(paths), connected(self.options.address) as cluster, sigterm_as_interrupt():
            units = make_units(self.plan, self.options, cluster.gpus)
            Timeline(paths.timeline).append("run", f"{self.invocation} (commit {git_commit()[:12]}; {cluster.description})")
            self.console.print(f"benchmark {config.name}: {len(units)} tasks on {cluster.description}")
            for unit in units:
                if unit.cpus > cluster.largest_node_cpus:
                    self.console.print(f"{unit.id} needs {unit.cpus:g} CPUs and no node has that many now: it waits "
                                       "for one (lower `workers` in the config to fit the nodes)")
            context = TaskContext(config, paths, self.invocation, Path.cwd())
            return self._wait(self._submit(units, ray.put(context)))

    def _submit(self, units: list[Unit], context: ray.ObjectRef) -> dict[ray.ObjectRef, Unit]:
        refs: dict[str, ray.ObjectRef] = {}
        for unit in units:
            task = _remote_unit.options(num_cpus=unit.cpus, num_gpus=unit.gpus or 0, name=unit.id, max_retries=RETRIES)
            refs[unit.id] = task.remote(unit, context, self.plan.status[unit.step.id], *(refs[n] for n in unit.needs))
        return {refs[u.id]: u for u in units}

    def _wait(self, pending: dict[ray.ObjectRef, Unit]) -> list[str]:
        ran: list[str] = []
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=POLL_SECONDS)
                for ref in ready:
                    unit = pending.pop(ref)
                    try:
                        result = ray.get(ref)
                    except ray.exceptions.RayTaskError as error:
                        raise BenchmarkError(f"{unit.id}: {_cause(error)}") from None
                    except ray.exceptions.RayError as error:  # its worker or node lost more than RETRIES times
                        raise BenchmarkError(f"{unit.id}: {type(error).__name__}: {error}") from None
                    if result.ran:
                        self.console.print(f"{unit.id}: done on {result.node} in {result.seconds / 60:.1f} min")
                        if unit.part is None:
                            ran.append(unit.step.id)
        except BaseException:
            self._stop(list(pending))
            raise
        return ran

    def _stop(self, refs: list[ray.ObjectRef]) -> None:
        """Cancel the tasks not done: queued ones never start, running ones stop their processes."""
        for ref in refs:
            ray.cancel(ref)
        _, left = ray.wait(refs, num_returns=len(refs), timeout=STOP_SECONDS) if refs else ([], [])
        for ref in left:
            ray.cancel(ref, force=True)


def run_on_ray(config: BenchmarkConfig, paths: BenchmarkPaths, options: RayOptions, invocation: str,
               console: Console | None = None) -> list[str]:
    """Make the plan and run what is to do on Ray; returns the ids of the steps that ran."""
    return RayRunner(make_plan(config, paths), options, invocation, console).run()
