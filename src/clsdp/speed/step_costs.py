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

The same rounds time the stage-2 prior cache's work on shifted frames (`clsdp.methods.prior_cache`):
the frozen contextualizer prior of the preset over a batch of synthetic frames, SHIFTED_VIEWS
randomly shifted views each; its seconds per frame and view over the per-agent baseline's step is
`shifted_prior_view_ratio`, which the cost model scales the same way.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass
from typing import Any

import torch
from torch.utils.data import DataLoader, Dataset

from clsdp.config import PRESETS, ExperimentConfig
from clsdp.methods import METHODS, configure, get_method
from clsdp.methods.prior_cache import SHIFTED_VIEWS, prior_statistics
from clsdp.methods.spec import MethodSpec
from clsdp.models.contextualizer import ContextualizerPrior
from clsdp.speed.timing import median_seconds
from clsdp.training.data import open_training_data

SCHEMA = "clsdp.benchmark.step_costs/2"
"""The schema `clsdp.benchmark.cost.step_costs` reads."""
PRIOR_VIEW = "shifted_prior_view"
"""The key of the prior-view timings in `measured.seconds_per_step` (seconds per frame and view)."""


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
        return median_seconds(self.step, steps)


class SyntheticFrames(Dataset):
    """`count` random frames (3, size, size) in [0, 1] with one instruction: what the prior cache reads."""

    def __init__(self, count: int, size: int) -> None:
        self.images = torch.rand(count, 3, size, size, generator=torch.Generator().manual_seed(0))

    def __len__(self) -> int:
        return len(self.images)

    def current_frame(self, index: int) -> tuple[torch.Tensor, str]:
        return self.images[index], "synthetic instruction for the prior"


@dataclass
class TimedPriorViews:
    """The frozen prior over a batch of frames, SHIFTED_VIEWS shifted views each (the stage-2 cache's work);
    `seconds_per_step` is per frame and view."""

    prior: ContextualizerPrior
    frames: SyntheticFrames
    shift: int

    def step(self) -> None:
        prior_statistics(self.prior, self.frames, len(self.frames), self.shift, SHIFTED_VIEWS, progress=False)

    def seconds_per_step(self, steps: int) -> float:
        """Median wall seconds per frame and view over `steps` passes."""
        return median_seconds(self.step, steps) / (len(self.frames) * SHIFTED_VIEWS)


def prepare_prior_views(cfg: ExperimentConfig, frames: int) -> TimedPriorViews:
    """The preset's contextualizer prior (pretrained encoders where the preset has them) on `frames`
    frames of the policy's image size, shifted by the preset's `latent_image_shift` (at least 1 pixel:
    the pad-and-crop costs the same for any shift)."""
    prior = ContextualizerPrior(cfg.contextualizer).eval()
    return TimedPriorViews(prior, SyntheticFrames(frames, cfg.dims.image_size),
                           max(1, cfg.action_expert.latent_image_shift))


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
                       samples: int = 64, num_threads: int = 1, config: ExperimentConfig | None = None,
                       prior_frames: int = 256) -> dict[str, Any]:
    """Step-time ratios of `methods` (`all`: every timeable one) to their baselines, and the shifted prior
    view's (`prior_frames` frames a pass) to the per-agent baseline, in the step-costs schema; `config`
    replaces `preset`'s (tests use a tiny one)."""
    torch.set_num_threads(num_threads)
    base_cfg = config or PRESETS[preset]()
    names = tuple(n for n in METHODS if timeable(get_method(n))) if methods == ("all",) else methods
    for name in names:
        if not timeable(get_method(name)):
            raise ValueError(f"method {name!r} cannot be timed alone (built from an earlier stage, or a diagnostic)")
    baselines = {True: centralized_baseline, False: per_agent_baseline}
    timed: dict[str, Timed | TimedPriorViews] = {
        n: prepare(n, base_cfg, num_agents, samples) for n in dict.fromkeys((*baselines.values(), *names))}
    timed[PRIOR_VIEW] = prepare_prior_views(base_cfg.with_dims(num_agents=num_agents), prior_frames)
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
            ratios[name] = _median_ratio(seconds[name], seconds[base])
    return {
        "schema": SCHEMA,
        "description": (f"A method's training step time over its baseline's ({centralized_baseline} for a centralized "
                        f"method, {per_agent_baseline} for a per-agent one), the median over {rounds} rounds of "
                        f"`clsdp bench step-costs` (each round times every method for {steps} steps in turn, "
                        f"{preset} preset, batch of the preset, synthetic windows, {num_threads} torch thread). "
                        "`clsdp benchmark --plan` scales the baseline's per-step estimate by it; a method not "
                        "listed is costed as its baseline. `shifted_prior_view_ratio`: the frozen contextualizer "
                        f"prior on one frame and one of {SHIFTED_VIEWS} shifted views ({prior_frames} frames a pass) "
                        f"over the {per_agent_baseline} step. Not a benchmark config."),
        "measured": {"preset": preset, "num_agents": num_agents, "rounds": rounds, "steps": steps,
                     "torch_threads": num_threads,
                     "seconds_per_step": {n: [round(s, 6) for s in v] for n, v in seconds.items()}},
        "baselines": {"centralized": centralized_baseline, "per_agent": per_agent_baseline},
        "train_step_ratio": {n: round(r, 2) for n, r in ratios.items()},
        "shifted_prior_view_ratio": round(_median_ratio(seconds[PRIOR_VIEW], seconds[per_agent_baseline]), 5),
    }


def _median_ratio(seconds: list[float], baseline: list[float]) -> float:
    """The median over rounds of each round's seconds over the same round's baseline."""
    return statistics.median(s / b for s, b in zip(seconds, baseline, strict=True))
