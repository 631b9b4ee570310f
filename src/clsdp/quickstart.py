"""`clsdp quickstart`: the whole slice on one 2-agent task at a tiny preset (~15 min on 2 cores),
then the shipped, fully trained CLS-DP team of that task.

demos (scripted expert) -> dataset -> stage 1 + stage 2 for every agent -> decentralized
evaluation on held-out seeds with 2 workers -> report + one rollout video, all under `--out`.
The tiny settings only show that every stage runs and connects: its success rates are NOT
meaningful results. Re-running resumes the demos and the training runs.

Then, when the repository ships a trained team for the task (`pretrained/<task>_clsdp`, made by
the command in its deployment.json), the same evaluation runs it on a few held-out seeds and saves
a video under `<out>/pretrained/`, so a new user sees a succeeding decentralized team.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

from clsdp.data.build import BuildConfig, build_dataset
from clsdp.envs.registry import task_spec
from clsdp.evaluation.evaluate import EvalArgs, run_evaluation
from clsdp.evaluation.report import make_report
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
    image_size: int = 64
    """Policy image size (the cpu preset's)."""
    stage1_steps: int = 400
    stage2_steps: int = 800
    eval_episodes: int = 4
    workers: int = 2
    ddim_steps: int = 10
    pretrained_episodes: int = 4
    """Held-out episodes of the shipped trained team (0 skips it)."""
    pretrained: Path | None = None
    """Shipped team to evaluate (default: pretrained/<task>_clsdp of this checkout, if present)."""


def quickstart(args: QuickstartArgs) -> dict[str, Path]:
    """Run the slice; return the main output paths (report, video, results, runs)."""
    spec = task_spec(args.task)
    timings: dict[str, float] = {}
    start = time.perf_counter()
    demos = DemoConfig(task=spec.name, num=args.demos, out=args.out / "demos", workers=args.workers,
                       camera_height=args.camera_size, camera_width=args.camera_size)
    generate_demos(demos)
    timings["demos"] = time.perf_counter() - start
    dataset = args.out / f"{spec.name}.zarr"
    build_dataset(BuildConfig(demos=[demos.task_dir], out=dataset, image_size=args.image_size, overwrite=True))
    runs = args.out / "runs" / spec.name
    method = get_method(DEFAULT_METHOD)
    for stage, steps in zip(method.stages, (args.stage1_steps, args.stage2_steps), strict=True):
        resume = stage_run_dir(runs, method, stage, agent=0).exists()
        run_training(TrainJob(stage=stage, method=method.name, dataset=dataset, out=runs, preset="cpu", steps=steps,
                              checkpoint_every=steps, resume=resume))
        timings[stage] = time.perf_counter() - start - sum(timings.values())
    results_path, _ = run_evaluation(EvalArgs(
        task=spec.name, checkpoint=runs, method=method.name, episodes=args.eval_episodes, workers=args.workers,
        sampler="ddim", num_inference_steps=args.ddim_steps, camera_height=args.camera_size,
        camera_width=args.camera_size, out=args.out / "results" / f"{spec.name}_{method.name}.json", video_episodes=(0,),
        overwrite=True,  # a re-run evaluates its (resumed) runs again
    ))
    timings["evaluation"] = time.perf_counter() - start - sum(timings.values())
    report = args.out / "report"
    make_report([results_path.parent], report, command=f"clsdp report --results {results_path.parent} --out {report}")
    outputs = {"report": report.with_suffix(".md"), "video_dir": results_path.parent / "videos" / results_path.stem,
               "results": results_path, "runs": runs}
    pretrained = args.pretrained or PRETRAINED_DIR / f"{spec.name}_{method.name}"
    if args.pretrained_episodes and (pretrained / DEPLOYMENT_MANIFEST).is_file():
        outputs["pretrained_results"] = evaluate_pretrained(pretrained, spec.name, args)
        timings["pretrained evaluation"] = time.perf_counter() - start - sum(timings.values())
    print("minutes per stage: " + ", ".join(f"{k} {v / 60:.1f}" for k, v in timings.items()))
    return outputs


def evaluate_pretrained(folder: Path, task: str, args: QuickstartArgs) -> Path:
    """Evaluate a shipped team (`clsdp export` folder) on held-out seeds with its demos' cameras."""
    manifest = json.loads((folder / DEPLOYMENT_MANIFEST).read_text())
    height, width = manifest["camera_hw"]
    path, results = run_evaluation(EvalArgs(
        task=task, checkpoint=folder, method=manifest["method"], episodes=args.pretrained_episodes,
        workers=args.workers, camera_height=height, camera_width=width,
        out=args.out / "pretrained" / f"{task}_{manifest['method']}.json", video_episodes=(0,), overwrite=True,
    ))
    wins = sum(e.success_once for e in results.episodes)
    print(f"shipped {results.method_label} team ({folder}): {wins}/{len(results.episodes)} held-out episodes "
          f"succeed; video in {path.parent / 'videos' / path.stem}")
    return path
