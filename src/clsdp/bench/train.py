"""`clsdp bench train`: stage-2 training throughput and per-chunk inference of a preset (CPU).

A thin CLI over `clsdp.training.bench.run_bench`; prints a table, then the JSON (`--json`: only JSON).

    clsdp bench train [--preset cpu] [--batch-size 32] [--train-steps 7] [--repeats 5] [--json]
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Literal

import tyro
from rich.console import Console
from rich.table import Table

from clsdp.training.bench import run_bench


@dataclass
class TrainBenchArgs:
    """Action-expert training samples/s and one agent's chunk latency (DDPM-K and DDIM)."""

    preset: Literal["cpu", "paper"] = "cpu"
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


def run(argv: list[str]) -> None:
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
