"""Generate expert demonstrations: one ManiSkill h5 + json per successful seed.

Layout of `out` (per task): ``<Task>/seed_<seed>.h5`` + ``.json`` for each kept demo and
``<Task>/seed_<seed>.failed.json`` (the failure reason) for each failed seed, plus
``<Task>/manifest.json`` (seeds used, lengths, timing). Seeds are tried in order from
`seed_start`; the result is the first `num` successful seeds, whatever the number of workers.
Re-running resumes: seeds with a demo or a failure record are not run again.
"""

from __future__ import annotations

import json
import time
from contextlib import closing
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from tqdm import tqdm

from clsdp.atomic import atomic_write, check_output_folder
from clsdp.envs.registry import task_spec
from clsdp.seeds import check_demo_seeds
from clsdp.workers import run_in_workers

if TYPE_CHECKING:
    import gymnasium as gym


@dataclass(frozen=True)
class DemoConfig:
    """What to generate: the expert runs on seeds seed_start, seed_start+1, ... and keeps `num` successes."""

    task: str
    num: int = 10
    """Successful demos wanted."""
    out: Path = Path("demos")
    seed_start: int = 0
    workers: int = 1
    camera_height: int = 240
    camera_width: int = 320
    render_profile: str = "fast"
    global_camera: bool = False
    """Also record the global head camera (no dataset or policy reads it; the agents' cameras are always recorded)."""
    max_attempts: int | None = None
    """Give up after this many seeds (default: 2 * num + 10)."""
    action_noise: float = 0.0
    """DART noise (`clsdp.experts.action_noise`): standard deviation (rad) of a smooth random offset on
    every arm's executed joint targets; the recorded actions stay the expert's. 0 = clean demos."""
    action_noise_steps: int = 10
    """Correlation time of that offset, in control steps."""

    @property
    def task_dir(self) -> Path:
        return self.out / task_spec(self.task).name

    @property
    def attempts(self) -> int:
        return self.max_attempts if self.max_attempts is not None else 2 * self.num + 10

    def check(self) -> None:
        """Raise ValueError naming the first bad field (called by `generate_demos`, before any worker).

        Not a `__post_init__`: tyro would turn its error into a multi-line box instead of the
        command's one error line.
        """
        task_spec(self.task)  # KeyError naming the task and the known ones
        check_output_folder(self.task_dir, "--out")
        for name in ("num", "workers", "camera_height", "camera_width"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.action_noise < 0 or self.action_noise_steps < 1:
            raise ValueError(f"action_noise must be >= 0 and action_noise_steps >= 1, got {self.action_noise} "
                             f"and {self.action_noise_steps}")
        if self.max_attempts is not None and self.max_attempts < 1:
            raise ValueError(f"max_attempts must be >= 1, got {self.max_attempts}")
        check_demo_seeds(self.seed_start, self.attempts)
        from clsdp.envs.render_profile import RENDER_PROFILES  # imports ManiSkill (seconds): checked last

        if self.render_profile not in RENDER_PROFILES:
            raise ValueError(f"render_profile must be one of {RENDER_PROFILES}, got {self.render_profile!r}")


@dataclass(frozen=True)
class SeedOutcome:
    seed: int
    success: bool
    steps: int
    seconds: float
    failure: str = ""


def demo_path(task_dir: Path, seed: int) -> Path:
    return task_dir / f"seed_{seed:07d}.h5"


def failure_path(task_dir: Path, seed: int) -> Path:
    return task_dir / f"seed_{seed:07d}.failed.json"


def _known_outcome(task_dir: Path, seed: int) -> SeedOutcome | None:
    if demo_path(task_dir, seed).exists() and demo_path(task_dir, seed).with_suffix(".json").exists():
        episode = json.loads(demo_path(task_dir, seed).with_suffix(".json").read_text())["episodes"][0]
        return SeedOutcome(seed, True, int(episode["elapsed_steps"]), 0.0)
    if failure_path(task_dir, seed).exists():
        return SeedOutcome(**json.loads(failure_path(task_dir, seed).read_text()))
    return None


def _start_worker(config: DemoConfig) -> tuple[DemoConfig, gym.Env]:
    """A worker's config and its one env (reset for every seed it runs)."""
    from clsdp.envs.make import make_env

    return config, make_env(config.task, obs_mode="rgb", render_profile=config.render_profile,
                            global_camera=config.global_camera, camera_size=(config.camera_height, config.camera_width))


def _run_seed(worker: tuple[DemoConfig, gym.Env], seed: int) -> SeedOutcome:
    """Run the expert on one seed, keep its recording if it succeeded, else write a failure record."""
    from clsdp.experts.record import EpisodeRecorder
    from clsdp.experts.solve import run_expert

    config, env = worker
    if config.action_noise > 0:
        from clsdp.experts.action_noise import JointTargetNoise

        env = JointTargetNoise(env, config.action_noise, config.action_noise_steps)
    recorder = EpisodeRecorder(env, config.task_dir, f"seed_{seed:07d}", f"clsdp scripted expert, seed {seed}")
    result = run_expert(recorder, seed)
    recorder.finish(keep=result.success)
    outcome = SeedOutcome(seed, result.success, result.steps, result.seconds, result.failure)
    if not result.success:
        atomic_write(failure_path(config.task_dir, seed), json.dumps(asdict(outcome)))
    return outcome


def generate_demos(config: DemoConfig) -> dict:
    """Run the expert until `config.num` seeds succeeded; return the manifest (also written).

    Raises ValueError / KeyError for a bad config before anything is written or any worker starts.
    """
    config.check()
    seeds = range(config.seed_start, config.seed_start + config.attempts)
    outcomes = {s: o for s in seeds if (o := _known_outcome(config.task_dir, s)) is not None}
    start = time.perf_counter()
    todo = [s for s in seeds if s not in outcomes]
    if _successes_in_order(outcomes, seeds) >= config.num:  # resumed and already complete
        return _write_manifest(config, outcomes, seeds, time.perf_counter() - start)
    with tqdm(total=config.num, desc=f"{config.task} demos", unit="demo") as bar:
        bar.update(min(config.num, _successes_in_order(outcomes, seeds)))
        with closing(run_in_workers(_start_worker, (config,), _run_seed, todo, config.workers)) as results:
            for outcome in results:
                outcomes[outcome.seed] = outcome
                bar.n = min(config.num, _successes_in_order(outcomes, seeds))
                bar.refresh()
                if _successes_in_order(outcomes, seeds) >= config.num:
                    break  # closing() kills the workers still running
    for partial in config.task_dir.glob(".*.partial.*"):  # episodes cut short by the kill
        partial.unlink()
    return _write_manifest(config, outcomes, seeds, time.perf_counter() - start)


def _successes_in_order(outcomes: dict[int, SeedOutcome], seeds: range) -> int:
    """Successes among the leading run of seeds that all have an outcome (no gaps)."""
    count = 0
    for seed in seeds:
        if seed not in outcomes:
            break
        count += outcomes[seed].success
    return count


def _write_manifest(config: DemoConfig, outcomes: dict[int, SeedOutcome], seeds: range, seconds: float) -> dict:
    kept, tried = [], []
    for seed in seeds:
        if seed not in outcomes or len(kept) == config.num:
            break
        tried.append(seed)
        if outcomes[seed].success:
            kept.append(seed)
    for seed, outcome in outcomes.items():  # successes past the n-th (finished in flight)
        if outcome.success and seed not in kept and seed > (kept[-1] if kept else -1):
            demo_path(config.task_dir, seed).unlink(missing_ok=True)
            demo_path(config.task_dir, seed).with_suffix(".json").unlink(missing_ok=True)
    if len(kept) < config.num:
        raise RuntimeError(f"{config.task}: only {len(kept)} of {config.num} demos succeeded in {len(tried)} seeds; see {config.task_dir}")
    manifest = {
        "task": task_spec(config.task).name,
        "demo_seeds": kept,
        "failed_seeds": [s for s in tried if not outcomes[s].success],
        "mean_steps": sum(outcomes[s].steps for s in kept) / len(kept),
        "camera_hw": [config.camera_height, config.camera_width],
        "render_profile": config.render_profile,
        "action_noise": config.action_noise,
        "action_noise_steps": config.action_noise_steps,
        "workers": config.workers,
        "seconds_this_run": seconds,
    }
    atomic_write(config.task_dir / "manifest.json", json.dumps(manifest, indent=2))
    return manifest
