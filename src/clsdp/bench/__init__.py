"""Benchmarks behind `clsdp bench <name>`; each prints a table and, with --json, JSON."""

from __future__ import annotations

import importlib

BENCHMARKS: dict[str, tuple[str, str]] = {
    "env": ("clsdp.bench.env_step", "Median ms per env step, fast vs stock Panda meshes, side by side."),
    "train": ("clsdp.bench.train", "Stage-2 training samples/s and one agent's ms per chunk (DDPM-K, DDIM)."),
    "latency": ("clsdp.bench.latency", "Per-agent ms per action chunk, CLS-DP vs centralized DP, N = 2..8."),
    "demos": ("clsdp.bench.demos", "Expert demos per minute (rendered and recorded) with 1 and 2 workers."),
}
"""Benchmark name -> (module with `run(argv)`, summary)."""


def run(argv: list[str]) -> None:
    """Dispatch `clsdp bench <name> ...`."""
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in BENCHMARKS:
        print("usage: clsdp bench <name> [options]\n\nbenchmarks:")
        for name, (_, summary) in BENCHMARKS.items():
            print(f"  {name:<10} {summary}")
        if argv and argv[0] not in ("-h", "--help"):
            raise SystemExit(f"clsdp bench: unknown benchmark {argv[0]!r}")
        return
    importlib.import_module(BENCHMARKS[argv[0]][0]).run(argv[1:])
