"""`clsdp bench step-costs`: each method's training step over its cost-model baseline's, side by side.

`clsdp benchmark --plan` costs a method's training as its baseline's measured step (the centralized
baseline's for a centralized method, the per-agent baseline's otherwise: `clsdp.benchmark.cost`)
times a ratio read from benchmarks/step_costs.json; this command measures those ratios. Each
method's policy stage is built at a preset on synthetic windows of its own data view (geometry
keys included) and timed for a few optimizer steps at the preset's batch size with one torch
thread; the methods take turns, `rounds` times, so that a shared CPU's load falls on all of them
alike; each round's ratio is to the same round's baseline and the median over the rounds is kept.
A method whose policy stage is built from an earlier stage (CLS-DP) or which reads privileged
state (a diagnostic) is left out: the cost model has CLS-DP's own measured constants.
"""

from __future__ import annotations

import datetime
import json
import platform
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch.utils.data import DataLoader

from clsdp.atomic import atomic_write
from clsdp.config import PRESETS, ExperimentConfig
from clsdp.methods import METHODS, configure, get_method
from clsdp.methods.spec import MethodSpec
from clsdp.training.data import open_training_data

SCHEMA = "clsdp.benchmark.step_costs/1"
"""The schema `clsdp.benchmark.cost.train_step_ratios` reads."""


@dataclass
class Timed:
    """One method's model, optimizer and batch, ready to step."""

    spec: MethodSpec
    model: torch.nn.Module
    optimizer: torch.optim.Optimizer
    batch: dict

    def step(self) -> None:
        loss, _ = self.model(self.batch)
        loss.backward()
        self.optimizer.step()
        self.optimizer.zero_grad(set_to_none=True)

    def seconds_per_step(self, steps: int) -> float:
        """Median wall seconds of `steps` optimizer steps."""
        times = []
        for _ in range(steps):
            start = time.perf_counter()
            self.step()
            times.append(time.perf_counter() - start)
        return statistics.median(times)


def timeable(spec: MethodSpec) -> bool:
    """A method whose policy stage trains from scratch on synthetic windows."""
    return spec.previous_stage(spec.policy_stage) is None and not spec.diagnostic


def prepare(name: str, base: ExperimentConfig, num_agents: int, samples: int) -> Timed:
    """`name`'s policy stage from config `base` with a batch of its synthetic windows (agent 0 for a
    per-agent method)."""
    spec = get_method(name)
    cfg = configure(base.with_dims(num_agents=num_agents), name)
    agent = None if spec.centralized else 0
    data = open_training_data(None, spec.data_view, agent, cfg.dims, samples, spec.dataset_keys)
    model = spec.build(spec.policy_stage, cfg, data.normalizer).model.train()
    dataset = spec.prepare_data(spec.policy_stage, data.train, model)
    batch_size = spec.train_config(cfg, spec.policy_stage).batch_size
    batch = next(iter(DataLoader(dataset, batch_size=min(batch_size, samples))))
    optimizer = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=1e-4)
    return Timed(spec, model, optimizer, batch)


def measure_step_costs(methods: tuple[str, ...], centralized_baseline: str, per_agent_baseline: str,
                       preset: str = "cpu", num_agents: int = 2, rounds: int = 5, steps: int = 4, warmup: int = 2,
                       samples: int = 64, num_threads: int = 1, config: ExperimentConfig | None = None
                       ) -> dict[str, Any]:
    """Step-time ratios of `methods` (`all`: every timeable one) to their baselines, in the step-costs
    schema; `config` replaces `preset`'s (tests use a tiny one)."""
    torch.set_num_threads(num_threads)
    base_cfg = config or PRESETS[preset]()
    names = tuple(n for n in METHODS if timeable(get_method(n))) if methods == ("all",) else methods
    for name in names:
        if not timeable(get_method(name)):
            raise ValueError(f"method {name!r} cannot be timed alone (built from an earlier stage, or a diagnostic)")
    baselines = {True: centralized_baseline, False: per_agent_baseline}
    timed = {n: prepare(n, base_cfg, num_agents, samples) for n in dict.fromkeys((*baselines.values(), *names))}
    for t in timed.values():
        for _ in range(warmup):
            t.step()
    seconds: dict[str, list[float]] = {n: [] for n in timed}
    for _ in range(rounds):
        for name, t in timed.items():
            seconds[name].append(t.seconds_per_step(steps))
    ratios = {}
    for name in names:
        base = baselines[get_method(name).centralized]
        if name != base:
            ratios[name] = statistics.median(s / b for s, b in zip(seconds[name], seconds[base], strict=True))
    return {
        "schema": SCHEMA,
        "description": (f"A method's training step time over its baseline's ({centralized_baseline} for a centralized "
                        f"method, {per_agent_baseline} for a per-agent one), the median over {rounds} rounds of "
                        f"`clsdp bench step-costs` (each round times every method for {steps} steps in turn, "
                        f"{preset} preset, batch of the preset, synthetic windows, {num_threads} torch thread). "
                        "`clsdp benchmark --plan` scales the baseline's per-step estimate by it; a method not "
                        "listed is costed as its baseline. Not a benchmark config."),
        "measured": {"date": datetime.date.today().isoformat(), "cpu": platform.processor() or platform.machine(),
                     "preset": preset, "num_agents": num_agents, "rounds": rounds, "steps": steps,
                     "torch_threads": num_threads,
                     "seconds_per_step": {n: [round(s, 4) for s in v] for n, v in seconds.items()}},
        "baselines": {"centralized": centralized_baseline, "per_agent": per_agent_baseline},
        "train_step_ratio": {n: round(r, 2) for n, r in ratios.items()},
    }


def write_step_costs(result: dict[str, Any], path: Path) -> None:
    atomic_write(path, json.dumps(result, indent=2) + "\n")
