"""A tiny benchmark config for the Ray executor's tests, and fake outputs that put its plan in a chosen
state without running a simulator: trained runs, an evaluation's parts, a finished cell."""

from __future__ import annotations

import json
import os
from pathlib import Path

from clsdp.benchmark.config import BenchmarkConfig, load_config
from clsdp.benchmark.steps import BenchmarkPaths, Part, Step
from clsdp.evaluation.results import Episode, EvalResults, Parameters, save_results
from clsdp.methods import get_method
from clsdp.runs.layout import CONFIG_FILE, checkpoint_path, stage_run_dir
from clsdp.seeds import split_seeds

REPO = Path(__file__).resolve().parents[2]
TASK = "LiftBarrier"
DEFAULT, JOINT = "clsdp", "dp"
"""The smoke config's two methods: a per-agent one and a centralized one."""


def tiny_config(folder: Path, eval_episodes: int = 2) -> Path:
    """benchmarks/smoke.json (one task, two methods, a few steps) with `eval_episodes` episodes per cell, so
    that an evaluation can be split; written into `folder`."""
    data = json.loads((REPO / "benchmarks" / "smoke.json").read_text())
    data["name"] = "ray_smoke"
    data["tasks"][0]["eval_episodes"] = eval_episodes
    path = folder / "ray_smoke.json"
    path.write_text(json.dumps(data, indent=2))
    return path


def fake_trained(config: BenchmarkConfig, paths: BenchmarkPaths, method: str) -> None:
    """Every stage of the cell at its final step (a checkpoint folder with a config file and no weights)."""
    spec, recipe = get_method(method), config.recipe(TASK)
    agents = [None] if spec.centralized else [0, 1]
    for stage in spec.stages:
        for agent in agents:
            ckpt = checkpoint_path(stage_run_dir(paths.run_root(TASK, method), spec, stage, agent),
                                   recipe.stage(spec.train_field(stage)).steps)
            ckpt.mkdir(parents=True)
            (ckpt / CONFIG_FILE).write_text("{}")


def fake_results(path: Path, method: str, seeds: list[int], commit: str = "c") -> EvalResults:
    episodes = tuple(Episode(seed=s, instruction=f"lift {s}", success_once=s % 2 == 0, success_at_end=False, length=5,
                             success_original_once=s % 2 == 0, first_steps={"success": 3} if s % 2 == 0 else {})
                     for s in seeds)
    results = EvalResults(task=TASK, num_agents=2, method=method, method_label=get_method(method).label, preset="cpu",
                          encoder="e", checkpoint="runs", config={"episodes": len(seeds)}, commit=commit,
                          instruction_split="heldout", parameters=Parameters(deployment=1, training_only=0),
                          episodes=episodes)
    save_results(results, path)
    return results


def fake_part(config: BenchmarkConfig, paths: BenchmarkPaths, step: Step, part: Part, age: float = 0.0) -> Path:
    """The part's results file, `age` seconds old."""
    path = paths.eval_part_file(step.task, step.method, part)
    fake_results(path, step.method, split_seeds(config.seed_split, part.episodes, part.offset))
    if age:
        stamp = path.stat().st_mtime - age
        os.utime(path, (stamp, stamp))
    return path


def smoke(folder: Path) -> tuple[BenchmarkConfig, Path]:
    """The tiny config read back, and its file."""
    path = tiny_config(folder)
    return load_config(str(path)), path


def smoke_with_one_cell_left(folder: Path) -> tuple[BenchmarkConfig, Path, BenchmarkPaths]:
    """The tiny config (read back, its file, its paths under `folder`) with both methods trained and the
    centralized cell evaluated: what is left is the per-agent cell's evaluation and the report."""
    config, path = smoke(folder)
    paths = BenchmarkPaths.of(config, folder)
    for method in (DEFAULT, JOINT):
        fake_trained(config, paths, method)
    fake_results(paths.results_file(TASK, JOINT), JOINT, [1_000_000, 1_000_001])
    return config, path, paths
