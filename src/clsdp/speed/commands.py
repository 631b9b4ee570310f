"""`clsdp bench env | rollout | train | step | latency | demos | step-costs | ddp | data`: thin tyro layers over the benchmark functions."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import tyro
from rich.console import Console
from rich.markdown import Markdown
from rich.table import Table

from clsdp.atomic import atomic_write
from clsdp.config import PresetName
from clsdp.methods import STEP_COST_BASELINES
from clsdp.provenance import measurement_provenance


def _recorded(measurement: dict, args: Any) -> tuple[dict, str]:
    """The measurement with its provenance and as indented JSON, written to `args.out` too when given."""
    result = {**measurement, **measurement_provenance(args)}
    text = json.dumps(result, indent=2)
    if args.out is not None:
        atomic_write(args.out, text + "\n")
    return result, text


def env_command(argv: list[str]) -> None:
    """Median ms per env step, fast vs stock Panda meshes and all head cameras vs the agents', side by side."""
    from clsdp.speed.env_step import EnvBenchArgs, bench_env

    args = tyro.cli(EnvBenchArgs, args=argv, prog="clsdp bench env")
    result, text = _recorded(bench_env(args), args)
    if args.json:
        print(text)
        return
    table = Table(title=f"{result['task']}: {result['cameras']} head cameras at {args.camera_size}x{args.camera_size}, rgb obs")
    table.add_column("setup")
    table.add_column("median ms / step", justify="right")
    for setup, ms in result["median_ms_per_step"].items():
        table.add_row(setup, f"{ms:.1f}")
    table.add_row("speed-up (stock / fast)", f"{result['speedup_fast_vs_stock']:.2f}x")
    table.add_row("speed-up (all cameras / agents' cameras, fast)", f"{result['speedup_agent_cameras_vs_all']:.2f}x")
    Console().print(table)
    print(json.dumps(result))


def rollout_command(argv: list[str]) -> None:
    """Evaluation ms per step, cameras rendered at every step vs at the steps a policy reads, side by side."""
    from clsdp.speed.rollout import RolloutBenchArgs, bench_rollout

    args = tyro.cli(RolloutBenchArgs, args=argv, prog="clsdp bench rollout")
    result, text = _recorded(bench_rollout(args), args)  # an unknown task: the entry point's one error line
    if args.json:
        print(text)
        return
    table = Table(title=f"{result['task']}, untrained {result['method']} team ({result['sampler']}): "
                        f"{result['steps']} steps, median of {result['repeats']}")
    table.add_column("cameras rendered")
    table.add_column("rendered steps", justify="right")
    table.add_column("median ms / step", justify="right")
    for setting, ms in result["median_ms_per_step"].items():
        table.add_row(setting, str(result["rendered_steps"][setting]), f"{ms:.1f}")
    table.add_row("speed-up (every step / read steps only)", "", f"{result['speedup_read_steps_only']:.2f}x")
    table.add_row("same episode", "", str(result["same_episode"]))
    for phase, ms in result["phase_ms_per_step"].items():
        table.add_row(f"  read steps only: {phase}", "", f"{ms:.1f}")
    Console().print(table)
    print(json.dumps(result))


@dataclass
class TrainBenchArgs:
    """Action-expert training samples/s and one agent's chunk latency (DDPM-K and DDIM)."""

    preset: PresetName = "cpu"
    batch_size: int | None = None
    """Default: the preset's stage-2 batch size."""
    train_steps: int = 7
    warmup_steps: int = 2
    ddim_steps: int = 10
    repeats: int = 5
    num_agents: int = 2
    num_threads: int | None = 1
    image_size: int | None = None
    """Policy image side; default: the preset's (a benchmark recipe may set another)."""
    json: bool = False
    """Print only the JSON."""


def train_command(argv: list[str]) -> None:
    """Stage-2 training samples/s and one agent's ms per chunk (DDPM-K, DDIM)."""
    from clsdp.speed.train import run_bench

    args = tyro.cli(TrainBenchArgs, args=argv, prog="clsdp bench train")
    result = run_bench(args.preset, args.batch_size, args.train_steps, args.warmup_steps, args.ddim_steps,
                       args.repeats, args.num_agents, args.num_threads, args.image_size)
    if not args.json:
        table = Table(title=f"stage-2 training and inference, {args.preset} preset (medians)")
        table.add_column("figure")
        table.add_column("value", justify="right")
        for key, value in result.items():
            table.add_row(key, f"{value:,.2f}" if isinstance(value, float) else str(value))
        Console().print(table)
    print(json.dumps(result, indent=2))


def step_command(argv: list[str]) -> None:
    """The real training step on a real store, by phase, today's package against a baseline commit's."""
    from clsdp.speed.step import StepBenchArgs, StepBenchError, bench_step, step_markdown

    args = tyro.cli(StepBenchArgs, args=argv, prog="clsdp bench step")
    try:
        measurement = bench_step(args)
    except StepBenchError as error:
        raise SystemExit(f"clsdp bench step: {error}") from None
    result, text = _recorded(measurement, args)
    table = step_markdown(result)
    if args.out is not None:
        atomic_write(args.out.with_suffix(".md"), table)
    if args.json:
        print(text)
        return
    Console().print(Markdown(table))
    print(json.dumps(result))


def latency_command(argv: list[str]) -> None:
    """Per-agent ms per action chunk, CLS-DP vs centralized DP, N = 2..8."""
    from clsdp.speed.latency import DEFINITIONS, LatencyArgs, latency_table, run_latency

    args = tyro.cli(LatencyArgs, args=argv, prog="clsdp bench latency")
    result = run_latency(args.preset, tuple(args.agents), args.sampler, args.steps, args.repeats, args.warmup,
                         args.num_threads, methods=tuple(args.methods))
    if not args.json:
        console = Console()
        console.print(latency_table(result))
        for name, text in DEFINITIONS.items():
            console.print(f"  {name}: {text}")
        ratio_key = next(k for k in result if k.startswith("per_agent_ratio"))
        console.print("  " + ratio_key + ": " + ", ".join(f"{m} {r:.2f}x" for m, r in result[ratio_key].items()))
    print(json.dumps(result, indent=2))


def demos_command(argv: list[str]) -> None:
    """Expert demos per minute (rendered and recorded) with 1 and 2 workers, with or without the global camera."""
    from clsdp.speed.demos import DemosBenchArgs, bench_demos

    args = tyro.cli(DemosBenchArgs, args=argv, prog="clsdp bench demos")
    result, text = _recorded(bench_demos(args), args)
    if args.json:
        print(text)
        return
    table = Table(title=f"{result['task']}: {args.num} demos, cameras {args.camera_height}x{args.camera_width}")
    table.add_column("workers", justify="right")
    table.add_column("cameras")
    table.add_column("demos / minute", justify="right")
    for run in result["runs"]:
        table.add_row(str(run["workers"]), "all" if run["global_camera"] else "agents'", f"{run['demos_per_minute']:.1f}")
    Console().print(table)
    print(json.dumps(result))


@dataclass
class StepCostsArgs:
    """Each method's training step time over its cost-model baseline's, measured side by side."""

    methods: tuple[str, ...] = ("all",)
    """Methods to time (`all`: every one whose policy stage trains from scratch, diagnostics left out)."""
    centralized_baseline: str = STEP_COST_BASELINES[True]
    """The method `clsdp.benchmark.cost` calibrates a centralized method's step on."""
    per_agent_baseline: str = STEP_COST_BASELINES[False]
    """The method it calibrates a per-agent method's step on."""
    preset: PresetName = "cpu"
    num_agents: int = 2
    rounds: int = 5
    steps: int = 4
    """Timed steps per method per round (their median is the round's figure)."""
    warmup: int = 2
    num_threads: int = 1
    prior_frames: int = 256
    """Frames per pass of the shifted prior views (the stage-2 prior cache's batch)."""
    out: Path | None = None
    """Write the ratios here (e.g. benchmarks/step_costs.json, what `clsdp benchmark --plan` reads)."""


def step_costs_command(argv: list[str]) -> None:
    """Each method's training step over its baseline's, side by side (benchmarks/step_costs.json)."""
    from clsdp.speed.step_costs import measure_step_costs

    args = tyro.cli(StepCostsArgs, args=argv, prog="clsdp bench step-costs")
    try:  # an unknown method name is a ValueError of the registry, before anything is built
        result = measure_step_costs(tuple(args.methods), args.centralized_baseline, args.per_agent_baseline,
                                    args.preset, args.num_agents, args.rounds, args.steps, args.warmup,
                                    num_threads=args.num_threads, prior_frames=args.prior_frames)
    except ValueError as error:
        raise SystemExit(f"clsdp bench step-costs: {error}") from None
    result, _ = _recorded(result, args)
    table = Table(title=f"training step over its baseline's, {args.preset} preset, median of {args.rounds} rounds")
    table.add_column("method")
    table.add_column("ratio", justify="right")
    for name, ratio in result["train_step_ratio"].items():
        table.add_row(name, f"{ratio:.2f}x")
    table.add_row(f"prior, one shifted view of one frame (over {args.per_agent_baseline})",
                  f"{result['shifted_prior_view_ratio']:.5f}x")
    Console().print(table)
    if args.out is not None:
        print(f"wrote {args.out}")


def ddp_command(argv: list[str]) -> None:
    """A lone training's step: one process of W threads vs W gloo processes (DDP) of one thread, side by side."""
    from clsdp.speed.ddp import DDPBenchArgs, bench_ddp

    args = tyro.cli(DDPBenchArgs, args=argv, prog="clsdp bench ddp")
    try:
        measurement = bench_ddp(args)
    except ValueError as error:
        raise SystemExit(f"clsdp bench ddp: {error}") from None
    result, text = _recorded(measurement, args)
    if args.json:
        print(text)
        return
    table = Table(title=f"{result['method']}, {result['num_agents']} agents, {args.preset} preset: one training step, "
                        f"global batch {result['global_batch_size']}, median of {args.rounds} rounds")
    table.add_column("setting")
    table.add_column("s / step", justify="right")
    for setting, seconds in result["median_step_s"].items():
        table.add_row(result["settings"][setting], f"{seconds:.3f}")
    table.add_row("speed-up (one process / DDP)", f"{result['speedup_ddp']:.2f}x")
    Console().print(table)
    print(json.dumps(result))


@dataclass
class DataBenchArgs:
    """Training batches read from a real store, images lazy vs in RAM, side by side."""

    store: Path
    """A `clsdp data build` folder, e.g. outputs/benchmark_cpu/data/TwoRobotsStackCube.zarr."""
    view: Literal["joint", "own"] = "joint"
    """joint: every agent's images (DP, LargeDP); own: agent 0's (CLS-DP, w/o CLS)."""
    preset: PresetName = "cpu"
    batch_size: int | None = None
    """Default: the preset's stage-2 batch size."""
    batches: int = 20
    rounds: int = 3
    num_threads: int = 1
    out: Path | None = None
    """Also write the JSON here (atomically)."""
    json: bool = False
    """Print only the JSON."""


def data_command(argv: list[str]) -> None:
    """Median ms per training batch with images read lazily and from RAM, and the RAM copy's cost."""
    from clsdp.methods.spec import DataView
    from clsdp.speed.data_loading import bench_data_loading

    args = tyro.cli(DataBenchArgs, args=argv, prog="clsdp bench data")
    view = DataView.JOINT if args.view == "joint" else DataView.OWN
    try:
        measurement = bench_data_loading(args.store, view, args.preset, args.batch_size, args.batches, args.rounds,
                                         args.num_threads)
    except FileNotFoundError as e:
        raise SystemExit(f"clsdp bench data: {e}") from None
    result, text = _recorded(measurement, args)
    if not args.json:
        table = Table(title=f"{args.store}: {view.value}, batches of {result['batch_size']} (medians)")
        table.add_column("images")
        table.add_column("ms / batch", justify="right")
        table.add_row("lazy (zarr)", f"{result['lazy_ms_per_batch']:.1f}")
        table.add_row("in RAM", f"{result['cached_ms_per_batch']:.1f}")
        table.add_row("lazy / in RAM", f"{result['lazy_over_cached']:.2f}x")
        table.add_row("RAM copy", f"{result['cache_mib']:.0f} MiB in {result['cache_seconds']:.1f} s")
        Console().print(table)
    print(text)
