"""One cell's evaluation split into parts that run side by side (on several Ray workers), then merged
into the one results file the whole evaluation writes.

An episode depends only on its seed (`clsdp.evaluation.rollout`), so the cell's seeds are cut into
contiguous blocks (`steps.split_episodes`); a part is the cell's `clsdp eval` command with the
`--seed-offset`, `--episodes` and `--out` of its block (`runner.eval_job(..., part)`: its results
file <output_root>/eval_parts/<task>_<method>/part<k>of<n>.json, its videos beside it), resumable
through its own journal like any evaluation. `merge_parts` then writes the cell's results file as
the whole command would have: every episode, sorted by seed, the config that command records, the
videos in the cell's video folder, and the parts' commands in its provenance; and it removes the
parts. A part whose file holds its block's seeds and is newer than every deployed checkpoint file
of the cell is done (`part_done`: a killed run keeps it; a retrained policy makes it stale).
"""

from __future__ import annotations

import contextlib
import dataclasses
import shutil

import tyro

from clsdp.benchmark.config import BenchmarkConfig
from clsdp.benchmark.runner import BenchmarkError, eval_job, record_provenance
from clsdp.benchmark.steps import BenchmarkPaths, Part, Step, split_episodes
from clsdp.envs.registry import task_spec
from clsdp.evaluation.evaluate import EvalArgs
from clsdp.evaluation.journal import DEPLOYED_FILES, journal_path
from clsdp.evaluation.results import EvalResults, ResultsFileError, load_results, save_results
from clsdp.provenance import args_config
from clsdp.runs.layout import latest_checkpoint, policy_run_dirs
from clsdp.seeds import split_seeds

SAME_IN_EVERY_PART = ("task", "method", "checkpoint", "commit", "preset", "encoder", "parameters", "seed_split",
                      "instruction_split", "dataset_fingerprint", "trained_config")
"""What the parts of one evaluation must agree on (the same policies, code and seeds' split)."""


def eval_parts(step: Step, config: BenchmarkConfig, parts: int) -> list[Part]:
    """The cell's evaluation in `parts` blocks (fewer when it has fewer episodes)."""
    return split_episodes(config.recipe(step.task).eval_episodes, parts)


def part_seeds(config: BenchmarkConfig, part: Part) -> list[int]:
    return split_seeds(config.seed_split, part.episodes, part.offset)


def part_done(step: Step, config: BenchmarkConfig, paths: BenchmarkPaths, part: Part) -> bool:
    """Whether the part's results file holds its seeds and was written after the cell's deployed
    checkpoints (the files evaluation loads) were."""
    path = paths.eval_part_file(step.task, step.method, part)
    if not path.is_file():
        return False
    try:
        results = load_results(path)
    except ResultsFileError:
        return False
    if [e.seed for e in results.episodes] != part_seeds(config, part):
        return False
    written = path.stat().st_mtime
    run_dirs = policy_run_dirs(paths.run_root(step.task, step.method), step.spec, task_spec(step.task).num_agents)
    checkpoints = [latest_checkpoint(d) for d in run_dirs]
    files = [c / name for c in checkpoints if c is not None for name in DEPLOYED_FILES]
    return all(f.stat().st_mtime < written for f in files if f.is_file())


def merge_parts(step: Step, config: BenchmarkConfig, paths: BenchmarkPaths, parts: list[Part],
                invocation: str) -> EvalResults:
    """Write the cell's results file from its parts' (BenchmarkError when they do not make the whole
    evaluation) and remove the parts; returns the results."""
    whole = eval_job(step, config, paths)
    loaded = [load_results(paths.eval_part_file(step.task, step.method, part)) for part in parts]
    first = loaded[0]
    for name in SAME_IN_EVERY_PART:
        if any(getattr(r, name) != getattr(first, name) for r in loaded):
            raise BenchmarkError(f"{step.id}: its parts differ in {name}: delete "
                                 f"{paths.eval_parts_dir(step.task, step.method)} to evaluate again")
    episodes = tuple(sorted((e for r in loaded for e in r.episodes), key=lambda e: e.seed))
    wanted = split_seeds(config.seed_split, config.recipe(step.task).eval_episodes)
    if [e.seed for e in episodes] != wanted:
        raise BenchmarkError(f"{step.id}: its parts hold seeds {[e.seed for e in episodes]}, not {wanted}")
    # The config the whole command records: `clsdp eval`'s own parse of its arguments.
    args = tyro.cli(EvalArgs, args=list(whole.argv[1:]))
    results = dataclasses.replace(first, episodes=episodes, config=args_config(args))
    out = paths.results_file(step.task, step.method)
    _move_videos(step, paths, parts)
    save_results(results, out)
    record_provenance(out, whole.command, config, config.recipe(step.task), invocation,
                      tuple(eval_job(step, config, paths, part).command for part in parts))
    journal_path(out).unlink(missing_ok=True)  # an unsplit run's, killed before: its episodes are in the parts
    parts_dir = paths.eval_parts_dir(step.task, step.method)
    shutil.rmtree(parts_dir)
    with contextlib.suppress(OSError):  # the other cells' parts may still be there
        parts_dir.parent.rmdir()
    return load_results(out)


def _move_videos(step: Step, paths: BenchmarkPaths, parts: list[Part]) -> None:
    """Each part's mp4s (named by task and seed) into the folder the whole evaluation writes them to."""
    out = paths.results_file(step.task, step.method)
    videos = out.parent / "videos" / out.stem
    for part in parts:
        part_file = paths.eval_part_file(step.task, step.method, part)
        for video in sorted((part_file.parent / "videos" / part_file.stem).glob("*.mp4")):
            videos.mkdir(parents=True, exist_ok=True)
            shutil.move(video, videos / video.name)  # replaces an earlier evaluation's video
