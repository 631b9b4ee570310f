"""`clsdp bench latency`: inference time per action chunk of CLS-DP vs centralized DP as N grows.

For every N in `--agents` it builds (untrained: the timing does not depend on the weights) one
CLS-DP agent policy (frozen prior + action-expert; its inputs are one camera, so its cost must
not depend on N) and one centralized DP policy over N cameras, and times
`ChunkedPolicy.predict_action_chunk` on a synthetic window (random images and qpos, batch 1).
Each repeat runs every (method, N) once, interleaved, and the medians over repeats are reported,
so a load spike on the shared CPU hits all cells alike.

Definitions (also printed with the table):
* per-chunk ms: wall time of one `predict_action_chunk` call (all reverse steps, encoders included).
* per-agent ms: the latency one agent waits for its next chunk. CLS-DP: its own policy's per-chunk
  time (agents run in parallel on their own compute). DP: its per-chunk time, since one call serves
  all N agents at once.
* team compute ms: total compute per chunk for the whole team (CLS-DP: N x per-chunk; DP: per-chunk).

    clsdp bench latency [--agents 2 3 4 6 8] [--sampler ddim --steps 10] [--repeats 5] [--json]
"""

from __future__ import annotations

import platform
import statistics
import time
from dataclasses import dataclass
from typing import Any, Literal

import torch
from rich.table import Table

from clsdp.config import PRESETS, ExperimentConfig, PresetName
from clsdp.constants import INSTRUCTION, OBS_IMAGE, OBS_STATE
from clsdp.methods import DEFAULT_METHOD, METHODS, DeploySettings, MethodName, MethodSpec, configure, get_method
from clsdp.models.parameters import total_parameters
from clsdp.models.policy import ChunkedPolicy
from clsdp.normalizer import Normalizer

DEFAULT_METHODS: tuple[str, ...] = (DEFAULT_METHOD, next(name for name, spec in METHODS.items() if spec.centralized))
"""CLS-DP against the first registered centralized baseline (DP)."""
DEFINITIONS = {
    "per_chunk_ms": "wall time of one predict_action_chunk call (batch 1, all reverse steps, encoders included)",
    "per_agent_ms": "latency one agent waits for its chunk: CLS-DP = its own policy's per-chunk time (agents run "
                    "in parallel); DP = its per-chunk time (one call serves all N agents)",
    "team_compute_ms": "compute per chunk for the whole team: CLS-DP = N x per-chunk, DP = per-chunk",
}


def untrained_policy(spec: MethodSpec, preset: ExperimentConfig, sampler: str, steps: int) -> ChunkedPolicy:
    """The method's deployed policy with random weights (timing does not depend on them)."""
    cfg = configure(preset, spec.name)
    model = spec.build(spec.policy_stage, cfg, Normalizer.identity(spec.normalizer_dims(cfg))).model
    return spec.make_policy(model.eval(), DeploySettings(sampler, steps))


def _window(cfg: ExperimentConfig, agents: int | None, gen: torch.Generator) -> dict:
    """A random batch-1 window: local (1, L, ...) when `agents` is None, else joint (1, L, N, ...)."""
    d = cfg.dims
    n = () if agents is None else (agents,)
    return {
        OBS_IMAGE: torch.rand((1, d.history, *n, 3, d.image_size, d.image_size), generator=gen),
        OBS_STATE: torch.rand((1, d.history, *n, d.state_dim), generator=gen),
        INSTRUCTION: ["lift the pot together"],
    }


def _time_ms(policy: ChunkedPolicy, window: dict, seed: int) -> float:
    gen = torch.Generator().manual_seed(seed)
    t0 = time.perf_counter()
    policy.predict_action_chunk(window, gen)
    return 1000.0 * (time.perf_counter() - t0)


def run_latency(
    preset: str = "cpu", agents: tuple[int, ...] = (2, 3, 4, 6, 8), sampler: str = "ddim", steps: int = 10,
    repeats: int = 5, warmup: int = 1, num_threads: int | None = 1, config: ExperimentConfig | None = None,
    methods: tuple[str, ...] = DEFAULT_METHODS,
) -> dict[str, Any]:
    """Median per-chunk / per-agent / team ms for CLS-DP and DP at each N, plus N_max/N_min ratios.

    `config` overrides the preset (tests pass a tiny one); `steps` is the number of reverse steps
    (must be K for DDPM). Returns {"rows": [{"method", "agents", "per_chunk_ms", ...}], "ratios": ...}.
    """
    if num_threads is not None:
        torch.set_num_threads(num_threads)
    base = config or PRESETS[preset]()
    if sampler == "ddpm":
        steps = base.action_expert.diffusion.num_train_timesteps
    cells: dict[tuple[str, int], tuple[ChunkedPolicy, dict]] = {}
    gen = torch.Generator().manual_seed(0)
    for n in agents:
        cfg = base.with_dims(num_agents=n)
        for name in methods:
            spec = get_method(name)
            cells[(name, n)] = (untrained_policy(spec, cfg, sampler, steps), _window(cfg, n if spec.centralized else None, gen))
    times: dict[tuple[str, int], list[float]] = {key: [] for key in cells}
    for r in range(warmup + repeats):
        for key, (policy, window) in cells.items():  # interleaved: every cell once per repeat
            ms = _time_ms(policy, window, r)
            if r >= warmup:
                times[key].append(ms)
    rows = []
    for (method, n), samples in times.items():
        chunk = statistics.median(samples)
        policy = cells[(method, n)][0]
        rows.append({
            "method": method, "agents": n, "per_chunk_ms": chunk, "per_agent_ms": chunk,
            "team_compute_ms": chunk if get_method(method).centralized else n * chunk,
            "deployed_parameters_per_policy": total_parameters(policy.model),
        })
    lo, hi = min(agents), max(agents)
    by = {(row["method"], row["agents"]): row for row in rows}
    ratios = {m: by[(m, hi)]["per_agent_ms"] / by[(m, lo)]["per_agent_ms"] for m in methods}
    return {
        "preset": base.preset, "sampler": sampler, "steps": steps, "repeats": repeats, "device": "cpu",
        "cpu": platform.processor() or platform.machine(), "torch_threads": torch.get_num_threads(),
        "definitions": DEFINITIONS, "rows": rows, f"per_agent_ratio_N{hi}_over_N{lo}": ratios,
    }


@dataclass
class LatencyArgs:
    """Per-agent inference ms per action chunk, CLS-DP (one agent's policy) vs centralized DP (N cameras)."""

    agents: tuple[int, ...] = (2, 3, 4, 6, 8)
    methods: tuple[MethodName, ...] = DEFAULT_METHODS
    """Registered methods to time (a centralized one reads all N cameras)."""
    sampler: Literal["ddim", "ddpm"] = "ddim"
    steps: int = 10
    """Reverse steps for DDIM (DDPM always runs all K)."""
    preset: PresetName = "cpu"
    """`paper` builds SigLIP-sized models: slow on a CPU, and needs the SigLIP weights."""
    repeats: int = 5
    warmup: int = 1
    num_threads: int = 1
    """torch intra-op threads (1 avoids oversubscription on a small shared CPU)."""
    json: bool = False
    """Print only the JSON."""


def latency_table(result: dict[str, Any]) -> Table:
    table = Table(title=f"inference per action chunk, {result['preset']} preset, {result['sampler']} "
                        f"{result['steps']} steps, median of {result['repeats']}, {result['torch_threads']} thread(s)")
    for col in ("method", "N", "per-chunk ms", "per-agent ms", "team compute ms", "params / policy"):
        table.add_column(col, justify="left" if col == "method" else "right")
    for row in sorted(result["rows"], key=lambda r: (r["method"], r["agents"])):
        table.add_row(row["method"], str(row["agents"]), f"{row['per_chunk_ms']:.1f}", f"{row['per_agent_ms']:.1f}",
                      f"{row['team_compute_ms']:.1f}", f"{row['deployed_parameters_per_policy']:,}")
    return table
