"""`clsdp benchmark`: a thin tyro layer over `clsdp.benchmark` (the plan, the runner, `--plan`).

    clsdp benchmark --config cpu --plan                     # every step, its state, estimated / measured hours
    clsdp benchmark --config cpu                            # run (or resume) everything still to do
    clsdp benchmark --config cpu --tasks LiftBarrier PlaceFood --methods clsdp wo_cls
    clsdp benchmark --config cpu --readme README.md         # regenerate the README's results section
    clsdp benchmark --config cpu --tasks LiftBarrier --methods clsdp wo_cls --training-seed 1   # a further training
    clsdp benchmark --config cpu --executor ray --ray-address auto   # each step a Ray task (docs/cluster.md)
    clsdp benchmark --config cpu --executor ray --eval-parts 4 --plan   # the task graph with each task's CPUs/GPUs

A bad option (unknown config, task or method; a config file that does not parse or check) or a
conflict between an existing output and the recipe prints one ``clsdp benchmark: error: ...``
line and exits non-zero before anything runs.
"""

from __future__ import annotations

import dataclasses
import shlex
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import tyro

from clsdp.benchmark.config import ALL, BenchmarkConfig, BenchmarkConfigError, load_config
from clsdp.benchmark.dag import RayOptions, format_dag, make_units
from clsdp.benchmark.plan import make_plan
from clsdp.benchmark.readme import ReadmeError, update_readme
from clsdp.benchmark.runner import BenchmarkError, run_benchmark
from clsdp.benchmark.steps import BenchmarkPaths
from clsdp.benchmark.summary import format_plan
from clsdp.provenance import PROGRAM

PROG = f"{PROGRAM} benchmark"


@dataclass
class BenchmarkArgs:
    """Run, or with --plan show, a resumable benchmark: per task demos -> (depth, for geometry methods)
    -> dataset -> every method's training -> evaluation, then the report. Finished steps are skipped;
    a killed run resumes."""

    config: str = "cpu"
    """A committed benchmark (benchmarks/<name>.json: cpu, smoke) or a path to a benchmark JSON file."""
    tasks: tuple[str, ...] = (ALL,)
    """Tasks of the config to plan or run (`all`: every one)."""
    methods: tuple[str, ...] = (ALL,)
    """Methods of the config to plan or run (`all`: every one)."""
    plan: bool = False
    """Print every step with its state and estimated / measured hours; run nothing."""
    root: Path = Path(".")
    """Folder the config's relative output paths are resolved against (run from the repository root)."""
    readme: Path | None = None
    """Regenerate this README's results section from the committed report and timeline; run nothing."""
    training_seed: int | None = None
    """Train every run again with this seed (None: the config's): same demos and datasets, runs in
    runs/<task>/<method>_seed<N>/, results and report in <results_dir>_seed<N> (`clsdp report seeds`
    compares the trainings)."""
    executor: Literal["local", "ray"] = "local"
    """`local`: the steps one after the other on this machine; `ray`: each step a Ray task, started
    once the steps it needs are done, on any node with room (the `ray` extra; docs/cluster.md)."""
    ray_address: str | None = None
    """--executor ray: the cluster (`auto`: the one this machine joined with `ray start`, or the head's
    host:port); unset: start a Ray instance on this machine for the run."""
    eval_parts: int = 1
    """--executor ray: split each cell's evaluation into this many parts, each its own task (same results)."""
    train_gpus: float | None = None
    """--executor ray: GPUs of each training step, shared by its runs (unset: 1 on a cluster with GPUs, else 0)."""


def _ray_options(args: BenchmarkArgs) -> RayOptions | None:
    """The Ray executor's options (None: the local runner); SystemExit for a Ray option without it."""
    if args.executor != "ray":
        given = [flag for flag, value, default in (("--ray-address", args.ray_address, None), ("--eval-parts", args.eval_parts, 1),
                                                   ("--train-gpus", args.train_gpus, None)) if value != default]
        if given:
            raise SystemExit(f"{PROG}: error: {given[0]} is an option of --executor ray")
        return None
    try:
        return RayOptions(args.ray_address, args.eval_parts, args.train_gpus)
    except ValueError as error:
        raise SystemExit(f"{PROG}: error: {error}") from None


def _run_on_ray(config: BenchmarkConfig, paths: BenchmarkPaths, options: RayOptions, invocation: str) -> list[str]:
    try:
        from clsdp.benchmark.ray_runner import run_on_ray  # Ray only for this executor
    except ModuleNotFoundError as error:
        if not (error.name or "").startswith("ray"):
            raise
        raise SystemExit(f"{PROG}: error: --executor ray needs Ray: pip install 'clsdp[ray]' "
                         "(scripts/setup.sh installs it)") from None
    return run_on_ray(config, paths, options, invocation)


def _selected(args: BenchmarkArgs) -> BenchmarkConfig:
    try:
        return load_config(args.config).select(args.tasks, args.methods)
    except (BenchmarkConfigError, ValueError, KeyError) as error:
        message = error.args[0] if isinstance(error, KeyError) and error.args else error
        raise SystemExit(f"{PROG}: error: {message}") from None


def benchmark_command(argv: list[str]) -> None:
    """The resumable benchmark (all tasks x methods of a committed config), or its plan with --plan."""
    args = tyro.cli(BenchmarkArgs, args=argv, prog=PROG)
    ray_options = _ray_options(args)
    config = _selected(args)
    if args.training_seed is not None and args.readme is not None:
        raise SystemExit(f"{PROG}: error: --readme regenerates the benchmark's own results section; "
                         "drop --training-seed")
    paths = BenchmarkPaths.of(config, args.root, args.training_seed)
    if args.training_seed is not None:
        config = dataclasses.replace(config, seed=args.training_seed)
    try:
        if args.plan:
            plan = make_plan(config, paths)
            print(format_plan(plan))
            if ray_options is not None:
                print("\n" + format_dag(plan, make_units(plan, ray_options)))
            return
        if args.readme is not None:
            update_readme(args.readme, config, paths)
            print(f"{PROG}: {args.readme}: results section regenerated from {paths.report}.md")
            return
        start = time.perf_counter()
        invocation = shlex.join([PROGRAM, "benchmark", *argv])
        ran = run_benchmark(config, paths, invocation) if ray_options is None else \
            _run_on_ray(config, paths, ray_options, invocation)
    except (BenchmarkError, ReadmeError) as error:
        raise SystemExit(f"{PROG}: error: {error}") from None
    except KeyboardInterrupt:
        raise SystemExit(f"{PROG}: interrupted; finished steps are kept, run it again to resume") from None
    if ran:
        print(f"{PROG} {config.name}: {len(ran)} steps in {(time.perf_counter() - start) / 60:.1f} min; "
              f"results in {paths.results_dir}, report {paths.report}.md, timeline {paths.timeline}")
