"""Which machine a benchmark run ran on, and how fast it is, for the timeline's `run` lines.

Timelines gather attempts from several machines (a session may get a fresh one), and the same
training step took 0.74 s on one and 0.19 s on another. Each run therefore records the CPU's model,
its CPU count and the seconds of a fixed single-thread reference workload (a 1D convolution's
forward and backward, the U-Net's main cost), so that attempts of different machines can be told
apart and scaled to one another.
"""

from __future__ import annotations

import os
import time

import torch

from clsdp.provenance import cpu_model

REFERENCE_ITERATIONS = 100
REFERENCE_REPEATS = 3


def reference_seconds(iterations: int = REFERENCE_ITERATIONS, repeats: int = REFERENCE_REPEATS) -> float:
    """The best of `repeats` timings of `iterations` forward and backward passes of a fixed Conv1d
    (128 channels, kernel 5, batch 64 x 16 steps) on one thread; lower is faster."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        generator = torch.Generator().manual_seed(0)
        x = torch.randn(64, 128, 16, generator=generator)
        conv = torch.nn.Conv1d(128, 128, 5, padding=2)
        best = float("inf")
        for _ in range(repeats):
            start = time.perf_counter()
            for _ in range(iterations):
                conv.zero_grad()
                conv(x).square().mean().backward()
            best = min(best, time.perf_counter() - start)
        return best
    finally:
        torch.set_num_threads(threads)


def describe_machine() -> str:
    """`<CPU model>, <n> CPUs, reference <s>s`: what a timeline's `run` line records of its machine."""
    return f"{cpu_model()}, {os.cpu_count()} CPUs, reference {reference_seconds():.3f}s"
