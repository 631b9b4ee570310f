"""Learning diagnostics behind `clsdp diagnose open-loop | curves`: a run's open-loop action error; learning curves.

    clsdp diagnose open-loop --checkpoint runs/lift_wo --dataset data/LiftBarrier.zarr \
        --samplers ddpm ddim:10 --episodes 4 --out outputs/diagnose/lift_wo

For each deployed policy of the run (agent<i>/ or joint/; `--policies` picks some), each sampler (`ddpm`, `ddim:<steps>`
or `default` = the checkpoint's deployment sampler; a method that is not a diffusion model runs
its default only, and the report's `notes` say so), with z as deployed (`--latent-from`, as
`clsdp eval`'s: `zero` measures how much a latent policy's fit relies on z; a policy without a
latent ignores it, and the notes say so) and each split (train, val) of the windows
its method trained on (`clsdp.diagnostics.policies`), prints the median / p90 max-joint error
(radians, executed slice) over windows taken every n_action_steps, and writes `open_loop.json`
plus `open_loop_<policy>.png` (predicted vs recorded arm-joint targets over one validation
episode) under --out. The JSON records the command line that writes it again, the arguments, the
commit and the dataset's fingerprint (which demos it measured on).

    clsdp diagnose curves --runs runs/lift runs/lift_wo --out docs/results/learning_curves

plots the open-loop error that training logged (`metrics.jsonl` of every policy run under each
run root) against the training step, and writes the series as JSON beside the PNG.
"""

from __future__ import annotations

import json
import shlex
from dataclasses import dataclass
from pathlib import Path

from torch import nn

from clsdp.atomic import atomic_write
from clsdp.data.store import DatasetStore
from clsdp.methods import MethodSpec
from clsdp.models.action_expert import CLSDPAgent, LatentFrom
from clsdp.provenance import PROGRAM, args_config, git_commit


@dataclass
class OpenLoopArgs:
    """Open-loop error of the latest checkpoint of a run, per policy, sampler and split."""

    checkpoint: Path
    """Run root written by `clsdp train` (holds agent<i>/ or joint/)."""
    dataset: Path
    """The dataset the run was trained on (`clsdp data build`)."""
    samplers: tuple[str, ...] = ("default",)
    """`default` (the checkpoint's), `ddpm`, or `ddim:<steps>` (a method that is not a diffusion model:
    `default` only, whatever is asked)."""
    latent_from: LatentFrom = "sample"
    """z of a latent policy: a sample of its prior, the prior's mean, or zero (an analysis)."""
    policies: tuple[str, ...] = ()
    """Only these policy folders of the run (`agent<i>` or `joint`); default: every one. A team whose
    other agents are still training can be measured agent by agent."""
    episodes: int = 4
    """Episodes of each split (the first ones)."""
    seed: int = 0
    out: Path | None = None
    """Folder for open_loop.json and the plots (default: <checkpoint>/diagnose)."""


def parse_sampler(spec: str) -> dict:
    """`default` | `ddpm` | `ddim:<steps>` -> keyword arguments of `open_loop_error`."""
    if spec == "default":
        return {}
    if spec == "ddpm":
        return {"sampler": "ddpm"}
    kind, _, steps = spec.partition(":")
    if kind == "ddim" and steps.isdigit() and int(steps) > 0:
        return {"sampler": "ddim", "num_inference_steps": int(steps)}
    raise ValueError(f"sampler {spec!r}: use default, ddpm or ddim:<steps>")


def policy_samplers(spec: MethodSpec, samplers: tuple[str, ...]) -> tuple[tuple[str, ...], str | None]:
    """The sampler specs to measure a policy of `spec` with, and a note when some were dropped: a
    method that does not sample by diffusion runs its default (deterministic) inference only."""
    if spec.samples_by_diffusion:
        return samplers, None
    dropped = [s for s in samplers if s != "default"]
    note = (f"{spec.label} is not a diffusion model: measured with its default inference only "
            f"(ignored --samplers {' '.join(dropped)})") if dropped else None
    return ("default",), note


def apply_latent_from(model: nn.Module, latent_from: LatentFrom) -> str | None:
    """Deploy z of a latent policy as `latent_from` says; a note when the policy has no latent to set."""
    if isinstance(model, CLSDPAgent) and model.prior is not None:
        model.latent_from = latent_from
        return None
    return None if latent_from == "sample" else f"no latent: ignored --latent-from {latent_from}"


def open_loop_command_line(args: OpenLoopArgs, out: Path) -> str:
    """The `clsdp diagnose open-loop` command line that writes this report again."""
    latent = ["--latent-from", args.latent_from] if args.latent_from != "sample" else []
    policies = ["--policies", *args.policies] if args.policies else []
    return shlex.join([PROGRAM, "diagnose", "open-loop", "--checkpoint", str(args.checkpoint), "--dataset",
                       str(args.dataset), "--samplers", *args.samplers, *latent, *policies, "--episodes", str(args.episodes),
                       "--seed", str(args.seed), "--out", str(out)])


def run_open_loop(args: OpenLoopArgs) -> dict:
    """Measure, print, write open_loop.json and the plots; returns the JSON content."""
    from clsdp.diagnostics.open_loop import open_loop_error
    from clsdp.diagnostics.plots import plot_episode
    from clsdp.diagnostics.policies import policies_with_windows

    out = args.out or args.checkpoint / "diagnose"
    out.mkdir(parents=True, exist_ok=True)
    for sampler in args.samplers:
        parse_sampler(sampler)  # refuse a bad spec before loading anything
    report: dict = {"checkpoint": str(args.checkpoint), "dataset": str(args.dataset),
                    "dataset_fingerprint": DatasetStore.open(args.dataset).fingerprint,
                    "command": open_loop_command_line(args, out), "config": args_config(args), "commit": git_commit(),
                    "policies": {}, "notes": {}}
    for policy in policies_with_windows(args.checkpoint, args.dataset, args.policies):
        name, dims = policy.name, policy.dims
        samplers, sampler_note = policy_samplers(policy.spec, args.samplers)
        notes = [n for n in (sampler_note, apply_latent_from(policy.model, args.latent_from)) if n]
        if notes:
            print(f"{name:>8}: {'; '.join(notes)}")
            report["notes"][name] = "; ".join(notes)
        rows = report["policies"].setdefault(name, {})
        for sampler in samplers:
            for split, ds in policy.splits.items():
                result = open_loop_error(policy.model, ds, dims, ds.episodes[: args.episodes], seed=args.seed,
                                         **parse_sampler(sampler))
                rows[f"{sampler}/{split}"] = result.summary("open_loop")
                print(f"{name:>8} {sampler:>8} {split:>5}: median {result.median:.4f} rad, "
                      f"p90 {rows[f'{sampler}/{split}']['open_loop/arm_p90']:.4f} rad over {len(result.arm_error)} windows")
                if split == "val" and sampler == samplers[0]:
                    episode = min(result.episodes)
                    plot_episode(result.episodes[episode], out / f"open_loop_{name}.png",
                                 f"{name}, {sampler}, validation episode {episode}")
    atomic_write(out / "open_loop.json", json.dumps(report, indent=2))
    return report


@dataclass
class CurvesArgs:
    """Open-loop error against training steps, from the runs' metrics.jsonl."""

    runs: tuple[Path, ...]
    """Run roots written by `clsdp train` (each holds agent<i>/action-expert or joint/action-expert)."""
    out: Path = Path("learning_curves")
    """Writes <out>.png and <out>.json."""


def run_curves(args: CurvesArgs) -> dict:
    """Collect every policy run's logged curves, plot them, write the JSON; returns the JSON content."""
    from clsdp.diagnostics.plots import plot_curves, read_curves

    series: dict[str, dict] = {}
    for root in args.runs:
        files = sorted(Path(root).glob("*/action-expert/metrics.jsonl"))
        if not files:
            raise FileNotFoundError(f"no */action-expert/metrics.jsonl under {root}")
        for f in files:
            series[f"{Path(root).name}/{f.parent.parent.name}"] = read_curves(f)
    plot_curves(series, args.out.with_name(args.out.name + ".png"), "open-loop error while training (deployment sampler)")
    atomic_write(args.out.with_name(args.out.name + ".json"), json.dumps(series, indent=1))
    return series
