"""`clsdp bench ddp`: one training run's step as one process of W threads vs W gloo processes (DDP)
of one thread each, side by side.

A training that runs alone on a W-core CPU (a centralized method's joint run) can use the cores as
intra-op threads of one process or as W data-parallel processes, each on 1/W of the global batch
with the gradients all-reduced. Both settings run the training loop's own optimizer step
(`clsdp.training.loop.train_step`: forward, backward, gradient clipping, Adam, lr schedule) and the
EMA update, on the method's synthetic windows at the preset's global batch size; each is a fresh
spawned process group, and the two alternate `rounds` times so that machine noise falls on both.
A round's figure is the median wall time of its timed steps (every process waits for the others
before and after a step); the speed-up is the ratio of the two medians over the rounds. Data
loading is left out: in a real run it would split over the DDP processes too (not measured here).
"""

from __future__ import annotations

import os
import socket
import statistics
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import torch
import torch.multiprocessing as mp
from torch.utils.data import DataLoader, Subset

from clsdp.config import PRESETS, ExperimentConfig, PresetName
from clsdp.methods import STEP_COST_BASELINES, MethodName, configure, get_method
from clsdp.training.data import open_training_data
from clsdp.training.ema import EMA
from clsdp.training.loop import make_accelerator, make_optimizer, train_step

SETTINGS = ("one process", "DDP")
"""The two ways of using the cores, in the order each round times them."""


@dataclass
class DDPBenchArgs:
    """A training step as one process of `workers` threads vs `workers` DDP processes of one thread."""

    method: MethodName = STEP_COST_BASELINES[True]
    """Default: the centralized baseline (a joint training runs alone)."""
    num_agents: int = 4
    preset: PresetName = "cpu"
    image_size: int | None = None
    """Policy image side; default: the preset's (a benchmark recipe may set another)."""
    workers: int = 2
    """Cores: the threads of the one process, and the number of DDP processes."""
    steps: int = 8
    """Timed steps per setting per round."""
    warmup: int = 3
    rounds: int = 3
    out: Path | None = None
    """Also write the JSON here (atomically)."""
    json: bool = False
    """Print only the JSON."""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _join_process_group(rank: int, world: int, port: int) -> None:
    """The environment `torchrun` gives a worker, which accelerate reads to form the gloo group."""
    os.environ.update(RANK=str(rank), LOCAL_RANK=str(rank), WORLD_SIZE=str(world), LOCAL_WORLD_SIZE=str(world),
                      MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))


def _timed_steps(rank: int, world: int, threads: int, args: DDPBenchArgs, base: ExperimentConfig, port: int,
                 results: Any) -> None:
    """In one process of the group: build the method's policy stage, step it, put rank 0's step times."""
    if world > 1:
        _join_process_group(rank, world, port)
    os.environ["OMP_NUM_THREADS"] = str(threads)  # what accelerate reads; torch is told below
    torch.set_num_threads(threads)
    acc = make_accelerator()
    spec = get_method(args.method)
    cfg = configure(base.with_dims(num_agents=args.num_agents, image_size=args.image_size),
                    spec.name)
    train_cfg = spec.train_config(cfg, spec.policy_stage)
    per_process = train_cfg.batch_size // world
    agent = None if spec.centralized else 0
    data = open_training_data(None, spec.data_view, agent, cfg.dims, train_cfg.batch_size, spec.dataset_keys)
    torch.manual_seed(0)  # the same initial weights in every process, as DDP requires
    model = spec.build(spec.policy_stage, cfg, data.normalizer).model.train()
    own = Subset(spec.prepare_data(spec.policy_stage, data.train, model),
                 range(rank * per_process, (rank + 1) * per_process))
    batch = next(iter(DataLoader(own, batch_size=per_process)))
    opt = make_optimizer(model, train_cfg)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda step: 1.0)
    ema = EMA(model, train_cfg.ema)
    ddp_model, opt = acc.prepare(model, opt)
    seconds = []
    for step in range(args.warmup + args.steps):
        acc.wait_for_everyone()
        start = time.perf_counter()
        train_step(acc, ddp_model, batch, {}, opt, sched, train_cfg)
        ema.update(model, step + 1)
        acc.wait_for_everyone()
        if step >= args.warmup:
            seconds.append(time.perf_counter() - start)
    if rank == 0:
        results.put((statistics.median(seconds), acc.num_processes))
    acc.end_training()


def _median_step(world: int, threads: int, args: DDPBenchArgs, base: ExperimentConfig) -> float:
    """Median step seconds of a fresh group of `world` spawned processes of `threads` threads each."""
    results = mp.get_context("spawn").SimpleQueue()
    mp.start_processes(_timed_steps, args=(world, threads, args, base, _free_port(), results), nprocs=world,
                       start_method="spawn")
    seconds, processes = results.get()
    if processes != world:
        raise RuntimeError(f"accelerate formed a group of {processes} processes, not {world}")
    return seconds


def bench_ddp(args: DDPBenchArgs, config: ExperimentConfig | None = None) -> dict[str, Any]:
    """{method, num_agents, image_size, global batch, median_step_s: {setting: s}, per-round seconds,
    speedup_ddp (the ratio of the medians as written)}; `config` replaces the preset's (tests use a tiny one)."""
    if args.workers < 2:
        raise ValueError(f"workers={args.workers}: DDP needs at least 2 processes")
    spec = get_method(args.method)
    base = config or PRESETS[args.preset]()
    args = replace(args, image_size=args.image_size or base.dims.image_size)  # resolved once, for every process
    batch_size = spec.train_config(configure(base, spec.name), spec.policy_stage).batch_size
    if batch_size % args.workers:
        raise ValueError(f"the preset's batch of {batch_size} does not split over {args.workers} processes")
    rounds: dict[str, list[float]] = {setting: [] for setting in SETTINGS}
    for _ in range(args.rounds):
        for setting, world, threads in zip(SETTINGS, (1, args.workers), (args.workers, 1), strict=True):
            rounds[setting].append(_median_step(world, threads, args, base))
    medians = {setting: round(statistics.median(v), 4) for setting, v in rounds.items()}
    return {
        "method": spec.name, "num_agents": args.num_agents, "preset": args.preset,
        "image_size": args.image_size, "workers": args.workers, "global_batch_size": batch_size,
        "settings": {"one process": f"1 process x {args.workers} torch threads",
                     "DDP": f"{args.workers} gloo processes x 1 torch thread, {batch_size // args.workers} samples each"},
        "steps": args.steps, "rounds": args.rounds,
        "seconds_per_step_by_round": {s: [round(x, 4) for x in v] for s, v in rounds.items()},
        "median_step_s": medians,
        "speedup_ddp": round(medians["one process"] / medians["DDP"], 3),
    }
