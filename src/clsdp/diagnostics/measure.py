"""Learning diagnostics behind `clsdp diagnose open-loop | curves`: a run's open-loop action error; learning curves.

    clsdp diagnose open-loop --checkpoint runs/lift_wo --dataset data/LiftBarrier.zarr \
        --samplers ddpm ddim:10 --episodes 4 --out outputs/diagnose/lift_wo

For each deployed policy of the run (agent<i>/ or joint/), each sampler (`ddpm`, `ddim:<steps>`
or `default` = the checkpoint's deployment sampler) and each split (train, val), prints the
median / p90 max-joint error (radians, executed slice) over windows taken every
n_action_steps, and writes `open_loop.json` plus `open_loop_<policy>.png` (predicted vs recorded
arm-joint targets over one validation episode) under --out.

    clsdp diagnose curves --runs runs/lift runs/lift_wo --out docs/results/learning_curves

plots the open-loop error that training logged (`metrics.jsonl` of every policy run under each
run root) against the training step, and writes the series as JSON beside the PNG.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from clsdp.atomic import atomic_write


@dataclass
class OpenLoopArgs:
    """Open-loop error of the latest checkpoint of a run, per policy, sampler and split."""

    checkpoint: Path
    """Run root written by `clsdp train` (holds agent<i>/ or joint/)."""
    dataset: Path
    """The dataset the run was trained on (`clsdp data build`)."""
    samplers: tuple[str, ...] = ("default",)
    """`default` (the checkpoint's), `ddpm`, or `ddim:<steps>`."""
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


def run_open_loop(args: OpenLoopArgs) -> dict:
    """Measure, print, write open_loop.json and the plots; returns the JSON content."""
    from clsdp.diagnostics.open_loop import open_loop_error
    from clsdp.diagnostics.plots import plot_episode
    from clsdp.diagnostics.policies import policies_with_windows

    out = args.out or args.checkpoint / "diagnose"
    out.mkdir(parents=True, exist_ok=True)
    samplers = {spec: parse_sampler(spec) for spec in args.samplers}
    report: dict = {"checkpoint": str(args.checkpoint), "dataset": str(args.dataset), "policies": {}}
    for name, model, dims, splits in policies_with_windows(args.checkpoint, args.dataset):
        rows = report["policies"].setdefault(name, {})
        for spec, kw in samplers.items():
            for split, ds in splits.items():
                result = open_loop_error(model, ds, dims, ds.episodes[: args.episodes], seed=args.seed, **kw)
                rows[f"{spec}/{split}"] = result.summary("open_loop")
                print(f"{name:>8} {spec:>8} {split:>5}: median {result.median:.4f} rad, "
                      f"p90 {rows[f'{spec}/{split}']['open_loop/arm_p90']:.4f} rad over {len(result.arm_error)} windows")
                if split == "val" and spec == args.samplers[0]:
                    episode = min(result.episodes)
                    plot_episode(result.episodes[episode], out / f"open_loop_{name}.png",
                                 f"{name}, {spec}, validation episode {episode}")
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
