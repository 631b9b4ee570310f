"""`clsdp quickstart`: the whole slice on one 2-agent task at a tiny preset (~15 min on 2 cores),
then the shipped, fully trained CLS-DP team of that task.

demos (scripted expert) -> dataset -> stage 1 + stage 2 for every agent -> decentralized
evaluation on held-out seeds with 2 workers -> report + one rollout video, all under `--out`.
The tiny settings only show that every stage runs and connects: its success rates are NOT
meaningful results. Re-running resumes the demos and the training runs.

Then, when the repository ships a trained team for the task (`pretrained/<task>_clsdp`, made by
the command in its deployment.json), the same evaluation runs it on a few held-out seeds and saves
a video under `<out>/pretrained/`, so a new user sees a succeeding decentralized team.
`summary_lines` is what `clsdp quickstart` prints at the end: both teams' success (the shipped
one's with its Wilson 95% interval), where the report and videos are, and each stage's minutes.

The policy image size is `--image-size` (default: the cpu preset's `TaskDims.image_size`): the
dataset is built at it and both stages train at it, so the checkpoints and the evaluation use it.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from clsdp.config import preset_image_size
from clsdp.data.build import BuildConfig, build_dataset
from clsdp.envs.registry import task_spec
from clsdp.evaluation.evaluate import EvalArgs, run_evaluation
from clsdp.evaluation.metrics import wilson_interval
from clsdp.evaluation.report import make_report
from clsdp.evaluation.results import load_results
from clsdp.experts.demos import DemoConfig, generate_demos
from clsdp.methods import DEFAULT_METHOD, get_method
from clsdp.runs.layout import DEPLOYMENT_MANIFEST, stage_run_dir
from clsdp.training.train import TrainJob, run_training

PRETRAINED_DIR = Path(__file__).resolve().parents[2] / "pretrained"
"""Shipped deployment folders (`clsdp export`) in a source checkout: <task>_clsdp/."""


@dataclasses.dataclass
class QuickstartArgs:
    """Run demos -> data -> training -> evaluation -> report at a tiny preset."""

    out: Path = Path("outputs/quickstart")
    task: str = "LiftBarrier"
    demos: int = 10
    camera_size: int = 128
    """Square head-camera resolution for demos and evaluation."""
    image_size: int = dataclasses.field(default_factory=preset_image_size)
    """Policy image size: the dataset is built at it and both stages train at it (default: the cpu preset's)."""
    stage1_steps: int = 400
    stage2_steps: int = 800
    eval_episodes: int = 4
    workers: int = 2
    ddim_steps: int = 10
    pretrained_episodes: int = 4
    """Held-out episodes of the shipped trained team (0 skips it)."""
    pretrained: Path | None = None
    """Shipped team to evaluate (default: pretrained/<task>_clsdp of this checkout, if present)."""


@dataclasses.dataclass(frozen=True)
class QuickstartOutputs:
    """What a quickstart wrote, and how long each of its stages took."""

    report: Path
    """The report's markdown (its JSON and plot beside it)."""
    results: Path
    """The tiny run's results file (its video under `video_dir`)."""
    runs: Path
    """The tiny run's training runs."""
    dataset: Path
    pretrained: Path | None
    """The shipped team evaluated, or None (none in this checkout, or --pretrained-episodes 0)."""
    pretrained_results: Path | None
    minutes: dict[str, float]
    """Wall-clock minutes per stage, in order."""

    @property
    def video_dir(self) -> Path:
        return video_dir(self.results)

    @property
    def pretrained_video_dir(self) -> Path | None:
        return None if self.pretrained_results is None else video_dir(self.pretrained_results)


def video_dir(results: Path) -> Path:
    """Where `clsdp eval` writes the videos of results file `results`."""
    return results.parent / "videos" / results.stem


@contextmanager
def _timed(minutes: dict[str, float], stage: str) -> Iterator[None]:
    start = time.perf_counter()
    yield
    minutes[stage] = (time.perf_counter() - start) / 60


def quickstart(args: QuickstartArgs) -> QuickstartOutputs:
    """Run the slice and, where the checkout ships one, evaluate the trained team; return what was written."""
    spec = task_spec(args.task)
    minutes: dict[str, float] = {}
    with _timed(minutes, "demos"):
        demos = DemoConfig(task=spec.name, num=args.demos, out=args.out / "demos", workers=args.workers,
                           camera_height=args.camera_size, camera_width=args.camera_size)
        generate_demos(demos)
    dataset = args.out / f"{spec.name}.zarr"
    with _timed(minutes, "dataset"):
        build_dataset(BuildConfig(demos=[demos.task_dir], out=dataset, image_size=args.image_size, overwrite=True))
    runs = args.out / "runs" / spec.name
    method = get_method(DEFAULT_METHOD)
    for stage, steps in zip(method.stages, (args.stage1_steps, args.stage2_steps), strict=True):
        resume = stage_run_dir(runs, method, stage, agent=0).exists()
        with _timed(minutes, stage):  # no validation: a tiny run's validation loss says nothing
            run_training(TrainJob(stage=stage, method=method.name, dataset=dataset, out=runs, preset="cpu", steps=steps,
                                  image_size=args.image_size, checkpoint_every=steps, eval_every=0, resume=resume))
    with _timed(minutes, "evaluation"):
        results_path, _ = run_evaluation(EvalArgs(
            task=spec.name, checkpoint=runs, method=method.name, episodes=args.eval_episodes, workers=args.workers,
            sampler="ddim", num_inference_steps=args.ddim_steps, camera_height=args.camera_size,
            camera_width=args.camera_size, out=args.out / "results" / f"{spec.name}_{method.name}.json",
            video_episodes=(0,), overwrite=True,  # a re-run evaluates its (resumed) runs again
        ))
        report = args.out / "report"
        make_report([results_path.parent], report, command=f"clsdp report --results {results_path.parent} --out {report}")
    pretrained = args.pretrained or PRETRAINED_DIR / f"{spec.name}_{method.name}"
    shipped = None
    if args.pretrained_episodes and (pretrained / DEPLOYMENT_MANIFEST).is_file():
        with _timed(minutes, "shipped team"):
            shipped = evaluate_pretrained(pretrained, spec.name, args)
    return QuickstartOutputs(report=report.with_suffix(".md"), results=results_path, runs=runs, dataset=dataset,
                             pretrained=pretrained if shipped else None, pretrained_results=shipped, minutes=minutes)


def evaluate_pretrained(folder: Path, task: str, args: QuickstartArgs) -> Path:
    """Evaluate a shipped team (`clsdp export` folder) on held-out seeds with its demos' cameras."""
    manifest = json.loads((folder / DEPLOYMENT_MANIFEST).read_text())
    height, width = manifest["camera_hw"]
    path, _ = run_evaluation(EvalArgs(
        task=task, checkpoint=folder, method=manifest["method"], episodes=args.pretrained_episodes,
        workers=args.workers, camera_height=height, camera_width=width,
        out=args.out / "pretrained" / f"{task}_{manifest['method']}.json", video_episodes=(0,), overwrite=True,
    ))
    return path


def success_line(results: Path) -> str:
    """`k/n held-out episodes succeed, p% [low, high] (Wilson 95%)` of a results file (`success_once`,
    the report's metric and interval)."""
    episodes = load_results(results).episodes
    wins, n = sum(e.success_once for e in episodes), len(episodes)
    low, high = wilson_interval(wins, n)
    return f"{wins}/{n} held-out episodes succeed, {100 * wins / n:.0f}% [{100 * low:.0f}, {100 * high:.0f}] (Wilson 95%)"


def summary_lines(outputs: QuickstartOutputs, args: QuickstartArgs) -> list[str]:
    """The summary `clsdp quickstart` ends with: both teams' success, where the report and videos are,
    and the minutes of every stage."""
    tiny = f"tiny run ({args.demos} demos, {args.stage1_steps} + {args.stage2_steps} steps at {args.image_size} px; not a result)"
    videos = [f"{outputs.video_dir} (tiny run)"]
    if outputs.pretrained_results is not None:
        shipped = f"shipped {get_method(DEFAULT_METHOD).label} team ({outputs.pretrained})"
        shipped += f": {success_line(outputs.pretrained_results)}"
        videos.append(f"{outputs.pretrained_video_dir} (shipped team)")
    elif args.pretrained_episodes:
        shipped = f"shipped team: none for {args.task} in this checkout ({PRETRAINED_DIR}/{args.task}_<method>)"
    else:
        shipped = "shipped team: skipped (--pretrained-episodes 0)"
    stages = ", ".join(f"{stage} {m:.1f}" for stage, m in outputs.minutes.items())
    return [f"clsdp quickstart: done in {sum(outputs.minutes.values()):.1f} min ({stages})",
            f"  {tiny}: {success_line(outputs.results)}",
            f"  {shipped}",
            f"  report: {outputs.report}",
            f"  videos: {', '.join(videos)}"]
