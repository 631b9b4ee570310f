"""`clsdp bench env | train | latency | demos`: thin tyro layers over the benchmark functions."""

from __future__ import annotations

import json
from dataclasses import dataclass

import tyro
from rich.console import Console
from rich.table import Table

from clsdp.config import PresetName


def env_command(argv: list[str]) -> None:
    """Median ms per env step, fast vs stock Panda meshes, side by side."""
    from clsdp.bench.env_step import EnvBenchArgs, bench_env

    args = tyro.cli(EnvBenchArgs, args=argv, prog="clsdp bench env")
    result = bench_env(args)
    if args.json:
        print(json.dumps(result, indent=2))
        return
    table = Table(title=f"{result['task']}: {result['cameras']} head cameras at {args.camera_size}x{args.camera_size}, rgb obs")
    table.add_column("render profile")
    table.add_column("median ms / step", justify="right")
    for profile, ms in result["median_ms_per_step"].items():
        table.add_row(profile, f"{ms:.1f}")
    table.add_row("speed-up (stock / fast)", f"{result['speedup_fast_vs_stock']:.2f}x")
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
    json: bool = False
    """Print only the JSON."""


def train_command(argv: list[str]) -> None:
    """Stage-2 training samples/s and one agent's ms per chunk (DDPM-K, DDIM)."""
    from clsdp.bench.train import run_bench

    args = tyro.cli(TrainBenchArgs, args=argv, prog="clsdp bench train")
    result = run_bench(args.preset, args.batch_size, args.train_steps, args.warmup_steps, args.ddim_steps,
                       args.repeats, args.num_agents, args.num_threads)
    if not args.json:
        table = Table(title=f"stage-2 training and inference, {args.preset} preset (medians)")
        table.add_column("figure")
        table.add_column("value", justify="right")
        for key, value in result.items():
            table.add_row(key, f"{value:,.2f}" if isinstance(value, float) else str(value))
        Console().print(table)
    print(json.dumps(result, indent=2))


def latency_command(argv: list[str]) -> None:
    """Per-agent ms per action chunk, CLS-DP vs centralized DP, N = 2..8."""
    from clsdp.bench.latency import DEFINITIONS, LatencyArgs, latency_table, run_latency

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
    """Expert demos per minute (rendered and recorded) with 1 and 2 workers."""
    from clsdp.bench.demos import DemosBenchArgs, bench_demos

    args = tyro.cli(DemosBenchArgs, args=argv, prog="clsdp bench demos")
    result = bench_demos(args)
    if args.json:
        print(json.dumps(result, indent=2))
        return
    table = Table(title=f"{result['task']}: {args.num} demos, cameras {args.camera_height}x{args.camera_width}")
    table.add_column("workers", justify="right")
    table.add_column("demos / minute", justify="right")
    for workers, rate in result["demos_per_minute"].items():
        table.add_row(str(workers), f"{rate:.1f}")
    Console().print(table)
    print(json.dumps(result))
