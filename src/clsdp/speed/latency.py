"""`clsdp bench latency`: inference time per action chunk of CLS-DP vs centralized DP as N grows.

For every N in `--agents` it builds (untrained: the timing does not depend on the weights) one
deployed policy of every `--methods` method (default: a CLS-DP agent policy, frozen prior +
action-expert, whose inputs are one camera, so its cost must not depend on N, and the centralized
DP policy over N cameras), and times `ChunkedPolicy.predict_action_chunk` on a batch-1 window
holding every key the policy reads (a synthetic training sample of the method's `DataView`, images,
qpos, depth, cameras or point clouds, laid out as the team hands it over). A method that is not a
diffusion model runs its own deterministic inference (no sampler; its rows say so). Each repeat
runs every (method, N) once, interleaved, and the medians over repeats are reported, so a load
spike on the shared CPU hits all cells alike.

Definitions (also printed with the table):
* per-chunk ms: wall time of one `predict_action_chunk` call (all reverse steps, encoders included).
* per-agent ms: the latency one agent waits for its next chunk. CLS-DP: its own policy's per-chunk
  time (agents run in parallel on their own compute). DP: its per-chunk time, since one call serves
  all N agents at once.
* team compute ms: total compute per chunk for the whole team (CLS-DP: N x per-chunk; DP: per-chunk).

    clsdp bench latency [--agents 2 3 4 6 8] [--sampler ddim --steps 10] [--repeats 5] [--json]
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from typing import Any, Literal

import torch
from rich.table import Table

from clsdp.config import PRESETS, ExperimentConfig, PresetName, TaskDims
from clsdp.constants import (
    AGENT_ID,
    INSTRUCTION,
    OBS_CAMERA_INTRINSIC,
    OBS_CAMERA_POSE,
    OBS_DEPTH,
    OBS_IMAGE,
    OBS_POINT_CLOUD,
    OBS_STATE,
)
from clsdp.methods import DEFAULT_METHOD, METHODS, DeploySettings, MethodName, MethodSpec, configure, get_method
from clsdp.methods.spec import DataView
from clsdp.models.parameters import total_parameters
from clsdp.models.policy import ChunkedPolicy
from clsdp.normalizer import Normalizer
from clsdp.provenance import cpu_model
from clsdp.training.synthetic import SyntheticWindows

DEFAULT_METHODS: tuple[str, ...] = (DEFAULT_METHOD, next(name for name, spec in METHODS.items() if spec.centralized))
"""CLS-DP against the first registered centralized baseline (DP)."""
NOT_DIFFUSION = "deterministic"
"""The sampler column of a method that is not a diffusion model (`MethodSpec.samples_by_diffusion`)."""
DEFINITIONS = {
    "per_chunk_ms": "wall time of one predict_action_chunk call (batch 1, all reverse steps, encoders included)",
    "per_agent_ms": "latency one agent waits for its chunk: CLS-DP = its own policy's per-chunk time (agents run "
                    "in parallel); DP = its per-chunk time (one call serves all N agents)",
    "team_compute_ms": "compute per chunk for the whole team: CLS-DP = N x per-chunk, DP = per-chunk",
    "sampler": f"the reverse-diffusion sampler and steps, or {NOT_DIFFUSION!r} for a method that is not a "
               "diffusion model (its own inference, no sampler)",
}
PER_STEP_AGENT_KEYS = (OBS_IMAGE, OBS_STATE, OBS_DEPTH, OBS_POINT_CLOUD)
"""Keys a joint sample holds agent axis first (N, L, ...) and a joint window time-major (L, N, ...)."""
PER_WINDOW_KEYS = (OBS_CAMERA_INTRINSIC, OBS_CAMERA_POSE, AGENT_ID)
"""Keys a sample holds once per window and a team hands over at every step."""


def untrained_policy(spec: MethodSpec, preset: ExperimentConfig, sampler: str, steps: int) -> ChunkedPolicy:
    """The method's deployed policy with random weights (timing does not depend on them), sampling
    with `sampler` and `steps` when it is a diffusion model."""
    cfg = configure(preset, spec.name)
    model = spec.build(spec.policy_stage, cfg, Normalizer.identity(spec.normalizer_dims(cfg))).model
    settings = DeploySettings(sampler, steps) if spec.samples_by_diffusion else DeploySettings()
    return spec.make_policy(model.eval(), settings)


def synthetic_window(spec: MethodSpec, policy: ChunkedPolicy, dims: TaskDims) -> dict:
    """A batch-1 observation window of every key `policy` reads, as its team builds it
    (`ChunkedPolicy.observation_window`): sample 0 of the synthetic windows of `spec`'s data view
    (agent 0's), time-major. Own view: (1, L, ...); joint views: (1, L, N, ...), the global cloud
    (1, L, P, 6); cameras (1, L[, N], k, k); AGENT_ID (1, L); INSTRUCTION [str]."""
    sample = spec.data_view.open(SyntheticWindows(1, dims, spec.dataset_keys), 0)[0][0]
    joint = spec.data_view is not DataView.OWN
    missing = [k for k in policy.observation_keys if k not in sample]
    if missing:
        raise ValueError(f"method {spec.name!r} reads {missing}, which synthetic windows do not hold")
    window: dict = {}
    for key in policy.observation_keys:
        value = sample[key]
        if key == INSTRUCTION:
            window[key] = [value]
            continue
        if joint and key in PER_STEP_AGENT_KEYS:
            value = value.transpose(0, 1)  # (N, L, ...) -> (L, N, ...)
        elif key in PER_WINDOW_KEYS:
            value = value.expand(dims.history, *value.shape)  # (L, ...): the same at every step
        window[key] = value[None]
    return window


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
    """Median per-chunk / per-agent / team ms of each method at each N, plus N_max/N_min ratios.

    `config` overrides the preset (tests pass a tiny one); `steps` is the number of reverse steps
    (must be K for DDPM). Returns {"rows": [{"method", "agents", "per_chunk_ms", ...}], "ratios": ...}.
    """
    if num_threads is not None:
        torch.set_num_threads(num_threads)
    base = config or PRESETS[preset]()
    if sampler == "ddpm":
        steps = base.action_expert.diffusion.num_train_timesteps
    cells: dict[tuple[str, int], tuple[ChunkedPolicy, dict]] = {}
    for n in agents:
        cfg = base.with_dims(num_agents=n)
        for name in methods:
            spec = get_method(name)
            policy = untrained_policy(spec, cfg, sampler, steps)
            cells[(name, n)] = (policy, synthetic_window(spec, policy, cfg.dims))
    times: dict[tuple[str, int], list[float]] = {key: [] for key in cells}
    for r in range(warmup + repeats):
        for key, (policy, window) in cells.items():  # interleaved: every cell once per repeat
            ms = _time_ms(policy, window, r)
            if r >= warmup:
                times[key].append(ms)
    rows = []
    for (method, n), samples in times.items():
        chunk, spec = statistics.median(samples), get_method(method)
        policy = cells[(method, n)][0]
        rows.append({
            "method": method, "agents": n, "per_chunk_ms": chunk, "per_agent_ms": chunk,
            "team_compute_ms": chunk if spec.centralized else n * chunk,
            "deployed_parameters_per_policy": total_parameters(policy.model),
            "sampler": f"{sampler} {steps}" if spec.samples_by_diffusion else NOT_DIFFUSION,
        })
    lo, hi = min(agents), max(agents)
    by = {(row["method"], row["agents"]): row for row in rows}
    ratios = {m: by[(m, hi)]["per_agent_ms"] / by[(m, lo)]["per_agent_ms"] for m in methods}
    return {
        "preset": base.preset, "sampler": sampler, "steps": steps, "repeats": repeats, "device": "cpu",
        "cpu": cpu_model(), "torch_threads": torch.get_num_threads(),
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
    for col in ("method", "N", "sampler", "per-chunk ms", "per-agent ms", "team compute ms", "params / policy"):
        table.add_column(col, justify="left" if col in ("method", "sampler") else "right")
    for row in sorted(result["rows"], key=lambda r: (r["method"], r["agents"])):
        table.add_row(row["method"], str(row["agents"]), row["sampler"], f"{row['per_chunk_ms']:.1f}",
                      f"{row['per_agent_ms']:.1f}", f"{row['team_compute_ms']:.1f}",
                      f"{row['deployed_parameters_per_policy']:,}")
    return table
