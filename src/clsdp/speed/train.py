"""`clsdp bench train`: stage-2 training throughput and per-chunk inference latency of a preset (CPU).

Builds the default method's deployed policy model (CLS-DP: the contextualizer prior + action-expert;
untrained: timing does not depend on the weights) on synthetic data, then measures (a) optimizer steps of the action-expert stage
(prior sampling + diffusion loss + backward + Adam) as samples/s, and (b) one action chunk for a
single agent (prior sample + reverse diffusion) with DDPM over all K steps and with DDIM.
The step here runs the prior on synthetic data; `clsdp bench step` times the step `clsdp train`
runs (cached prior, real store) by phase.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import torch
from torch.utils.data import DataLoader

from clsdp.config import PRESETS
from clsdp.methods import DEFAULT_METHOD, configure, get_method
from clsdp.provenance import cpu_model
from clsdp.speed.timing import median_seconds
from clsdp.training.loop import make_optimizer
from clsdp.training.synthetic import SyntheticAgentDataset


def _train_step(agent: torch.nn.Module, batch: dict, opt: torch.optim.Optimizer) -> None:
    loss, _ = agent(batch)
    loss.backward()
    opt.step()
    opt.zero_grad(set_to_none=True)


def run_bench(
    preset: str = "cpu", batch_size: int | None = None, train_steps: int = 7, warmup_steps: int = 2,
    ddim_steps: int = 10, repeats: int = 5, num_agents: int = 2, num_threads: int | None = None,
    image_size: int | None = None,
) -> dict[str, Any]:
    """Stage-2 training samples/s and per-chunk inference ms (DDPM-K, DDIM-`ddim_steps`) for `preset`.

    Each figure is the median over `train_steps` / `repeats` timed calls; one chunk = one agent's
    window (batch 1): prior sample + all reverse steps. `num_threads` sets torch's intra-op threads
    (on a small shared CPU, 1 thread avoids OpenMP oversubscription); `image_size` replaces the
    preset's policy image side (a benchmark recipe's `image_size`).
    """
    if num_threads is not None:
        torch.set_num_threads(num_threads)
    spec = get_method(DEFAULT_METHOD)
    base = PRESETS[preset]()
    dims = {"num_agents": num_agents, "image_size": image_size or base.dims.image_size}
    cfg = configure(base.with_dims(**dims), spec.name)
    batch_size = batch_size or cfg.stage2.batch_size
    ds = SyntheticAgentDataset(batch_size, cfg.dims)
    agent = spec.build(spec.policy_stage, cfg, ds.fit_normalizer()).model
    batch = next(iter(DataLoader(ds, batch_size=batch_size)))
    window = {k: v[:1] for k, v in batch.items()}  # one agent, one observation window
    opt = make_optimizer(agent, cfg.stage2)
    step_s = median_seconds(lambda: _train_step(agent.train(), batch, opt), train_steps, warmup_steps)
    agent.eval()
    k = cfg.action_expert.diffusion.num_train_timesteps

    def chunk_ms(sampler: str, steps: int) -> float:
        run = partial(agent.generate_actions, window, sampler=sampler, num_inference_steps=steps)
        with torch.no_grad():
            return 1000.0 * median_seconds(run, repeats, 1)

    return {
        "preset": preset,
        "prior_encoder_name": cfg.prior_encoder_name,
        "device": "cpu",
        "cpu": cpu_model(),
        "torch_threads": torch.get_num_threads(),
        "batch_size": batch_size,
        "image_size": cfg.dims.image_size,
        "train_samples_per_s": batch_size / step_s,
        "train_step_s": step_s,
        f"ddpm{k}_ms_per_chunk": chunk_ms("ddpm", k),
        f"ddim{ddim_steps}_ms_per_chunk": chunk_ms("ddim", ddim_steps),
    }
