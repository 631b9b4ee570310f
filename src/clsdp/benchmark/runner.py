"""Run a benchmark's plan: every step still to do, in order, each as the `clsdp` command a user would type.

Each step runs as a subprocess (`python -m clsdp.cli ...`, its output in <output_root>/logs/), so
that what ran is a command line that can be re-run by hand, and each process gets its own thread
count: per-agent trainings of one stage run side by side, `workers` at a time with one thread
each (`clsdp train ... --agent i --resume`, as scripts/liftbarrier_cpu.sh does) and a last, smaller
wave with the cores left to it (`wave_threads`), a centralized method's joint training runs alone
with `workers` threads, demos, their depth re-render and the
evaluation use `workers` worker processes of one thread. The report is regenerated in-process (`make_report`) after
every finished cell and at the end. Every start and end goes to the timeline
(`clsdp.benchmark.timeline`); Ctrl-C or SIGTERM stops the running processes, records the attempt
as interrupted and leaves every finished output in place, so the next run resumes.

`execute_step` is one step's work on this machine, whichever executor calls it: this module's
`Runner`, one step after the other, or `clsdp.benchmark.ray_runner`, which runs it in a Ray task.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

from clsdp.benchmark.checks import check_report, check_training, expected_report, final_step, report_command
from clsdp.benchmark.config import BenchmarkConfig, TaskRecipe
from clsdp.benchmark.machine import describe_machine
from clsdp.benchmark.plan import Plan, Status, make_plan
from clsdp.benchmark.steps import BenchmarkPaths, Part, Step, geometry_methods
from clsdp.benchmark.timeline import Timeline
from clsdp.evaluation.report import ReportError, make_report
from clsdp.evaluation.results import ResultsFileError, load_results, save_results
from clsdp.locks import OutputInUse, writing
from clsdp.provenance import PROGRAM, git_commit
from clsdp.runs.layout import stage_run_dir
from clsdp.training.loop import METRICS_FILE

POLL_SECONDS = 1.0


class BenchmarkError(RuntimeError):
    """A benchmark that cannot go on (a conflict, a failed step, another runner); one line."""


@dataclass(frozen=True)
class Job:
    """One subprocess of a step."""

    argv: tuple[str, ...]
    """`clsdp` arguments (without the program)."""
    log: Path
    threads: int = 1

    @property
    def command(self) -> str:
        return shlex.join([PROGRAM, *self.argv])


# --- the commands of each step ----------------------------------------------------------------------------------


def demos_job(step: Step, config: BenchmarkConfig, paths: BenchmarkPaths) -> Job:
    recipe, size = config.recipe(step.task), str(config.camera_size)
    noise = ("--action-noise", str(recipe.demo_action_noise)) if recipe.demo_action_noise else ()
    return Job(("demos", "--task", step.task, "--num", str(recipe.demos), "--workers", str(config.workers),
                "--out", str(paths.demos_out), "--camera-height", size, "--camera-width", size, *noise), paths.log(step))


def depth_job(step: Step, config: BenchmarkConfig, paths: BenchmarkPaths) -> Job:
    """Re-render the task's demos with depth (resumable: finished files are skipped)."""
    return Job(("demos", "depth", "--demos", str(paths.demo_dir(step.task)), "--out", str(paths.depth_dir(step.task)),
                "--workers", str(config.workers)), paths.log(step))


def dataset_job(step: Step, config: BenchmarkConfig, paths: BenchmarkPaths, rebuild: bool = False) -> Job:
    """The task's one dataset: from the depth files with `--geometry` when a method trains on geometry."""
    recipe = config.recipe(step.task)
    geometry = bool(geometry_methods(config))
    demos = paths.depth_dir(step.task) if geometry else paths.demo_dir(step.task)
    return Job(("data", "build", "--demos", str(demos), "--out", str(paths.dataset(step.task)),
                *(("--geometry",) if geometry else ()),
                "--image-size", str(recipe.image_size), "--val-ratio", str(recipe.val_ratio),
                *(("--overwrite",) if rebuild else ())), paths.log(step))


def wave_threads(jobs: int, workers: int) -> list[int]:
    """Threads for each of `jobs` trainings run `workers` at a time, in order: one each, but the runs of
    a last, smaller wave share all the cores (a third agent on two cores, alone, gets both; a joint
    training, one job, gets `workers`)."""
    last = jobs % workers or workers
    return [1 if k < jobs - last else max(1, workers // last) for k in range(jobs)]


def train_job(step: Step, agent: int | None, config: BenchmarkConfig, paths: BenchmarkPaths,
              threads: int = 1) -> Job:
    recipe = config.recipe(step.task)
    stage = recipe.stage(step.spec.train_field(step.stage))
    argv = ["train", step.stage, "--method", step.method, "--dataset", str(paths.dataset(step.task)),
            "--out", str(paths.run_root(step.task, step.method)), "--preset", config.preset, "--seed", str(config.seed),
            "--resume", "--steps", str(stage.steps)]
    if stage.eval_every is not None:
        argv += ["--eval-every", str(stage.eval_every)]
    if stage.checkpoint_every is not None:
        argv += ["--checkpoint-every", str(stage.checkpoint_every)]
    if agent is not None:
        argv += ["--agent", str(agent)]
    overrides = recipe.config_overrides(config.preset, step.method)
    if overrides:
        argv += ["--override", *overrides]
    return Job(tuple(argv), paths.log(step, agent), threads=threads)


def eval_job(step: Step, config: BenchmarkConfig, paths: BenchmarkPaths, part: Part | None = None) -> Job:
    """The cell's evaluation, or one `part` of its seeds (into its part file, with at most as many
    workers as it has episodes and the video episodes that fall in it)."""
    recipe, size = config.recipe(step.task), str(config.camera_size)
    block = part or Part(0, 1, 0, recipe.eval_episodes)
    out = paths.results_file(step.task, step.method) if part is None else paths.eval_part_file(step.task, step.method, part)
    workers = config.workers if part is None else min(config.workers, part.episodes)
    argv = ["eval", "--task", step.task, "--method", step.method, "--checkpoint", str(paths.run_root(step.task, step.method)),
            "--episodes", str(block.episodes), "--workers", str(workers), "--camera-height", size,
            "--camera-width", size, "--seed-split", config.seed_split, "--overwrite",  # the plan chose to (re)make it
            "--out", str(out)]
    if block.offset:
        argv += ["--seed-offset", str(block.offset)]
    if recipe.horizon is not None:
        argv += ["--max-steps", str(recipe.horizon)]
    videos = [str(i - block.offset) for i in config.video_episodes if block.offset <= i < block.offset + block.episodes]
    if videos:
        argv += ["--video-episodes", *videos]
    return Job(tuple(argv), paths.log(step, part=part))


def step_jobs(step: Step, status: Status, config: BenchmarkConfig, paths: BenchmarkPaths) -> list[Job]:
    """The subprocesses of a step (none for the report, which runs in-process)."""
    if step.kind == "demos":
        return [demos_job(step, config, paths)]
    if step.kind == "depth":
        return [depth_job(step, config, paths)]
    if step.kind == "dataset":
        return [dataset_job(step, config, paths, status.rebuild)]
    if step.kind == "train":
        threads = wave_threads(len(status.agents), config.workers)
        return [train_job(step, agent, config, paths, n) for agent, n in zip(status.agents, threads, strict=True)]
    if step.kind == "eval":
        return [eval_job(step, config, paths)]
    return []


# --- running ----------------------------------------------------------------------------------------------------


def _tail(path: Path, lines: int = 5) -> str:
    try:
        with open(path, "rb") as f:
            f.seek(max(0, f.seek(0, os.SEEK_END) - 8192))
            text = f.read().decode(errors="replace").replace("\r", "\n")
    except OSError:
        return ""
    return "\n".join([line for line in text.splitlines() if line.strip()][-lines:])


def _die_with_parent() -> None:
    """In the child (Linux): get SIGTERM when the runner dies, even by SIGKILL, so that no training
    outlives it and races the next run on the same checkpoints."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _start(job: Job) -> subprocess.Popen:
    job.log.parent.mkdir(parents=True, exist_ok=True)
    with open(job.log, "a") as log:
        log.write(f"\n$ {job.command}\n")
        log.flush()
        env = {**os.environ, "OMP_NUM_THREADS": str(job.threads), "MKL_NUM_THREADS": str(job.threads)}
        return subprocess.Popen([sys.executable, "-m", "clsdp.cli", *job.argv], stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=env,
                                preexec_fn=_die_with_parent if sys.platform == "linux" else None)


def run_jobs(jobs: list[Job], limit: int, on_poll: Callable[[], None] = lambda: None) -> None:
    """Run the jobs, at most `limit` at a time; BenchmarkError for the first that fails (the others are stopped)."""
    pending, running = list(jobs), []
    try:
        while pending or running:
            while pending and len(running) < limit:
                job = pending.pop(0)
                running.append((job, _start(job)))
            for job, process in list(running):
                code = process.poll()
                if code is None:
                    continue
                running.remove((job, process))
                if code != 0:
                    tail = _tail(job.log)
                    if tail:
                        print(tail, file=sys.stderr)
                    raise BenchmarkError(f"`{job.command}` exited with status {code} (log: {job.log})")
            on_poll()
            if pending or running:
                time.sleep(POLL_SECONDS)
    finally:
        for _, process in running:
            process.terminate()
        for _, process in running:
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def _logged_step(path: Path) -> int:
    """The last step a training run logged to its metrics.jsonl (0 when none)."""
    try:
        with open(path, "rb") as f:
            f.seek(max(0, f.seek(0, os.SEEK_END) - 16384))
            lines = f.read().decode(errors="replace").splitlines()
        return int(json.loads(lines[-1])["step"])
    except (OSError, IndexError, ValueError, KeyError, TypeError):
        return 0


def record_provenance(path: Path, command: str, config: BenchmarkConfig, recipe: TaskRecipe, invocation: str,
                      parts: tuple[str, ...] = ()) -> None:
    """Add the `clsdp eval` command and the benchmark (name, file, recipe) to a results file's config;
    `parts`: the commands of the parts it was evaluated in, when it was split (`eval_parts.py`)."""
    results = load_results(path)
    benchmark = {"name": config.name, "file": config.source, "invocation": invocation, "preset": config.preset,
                 "camera_size": config.camera_size, "workers": config.workers, "seed": config.seed,
                 "recipe": dataclasses.asdict(recipe), **({"eval_parts": list(parts)} if parts else {})}
    save_results(dataclasses.replace(results, config={**results.config, "command": command, "benchmark": benchmark}),
                 path)


def write_report(paths: BenchmarkPaths) -> None:
    try:
        make_report(paths.report_inputs, paths.report, command=report_command(paths), allow_incomplete=True)
    except (ReportError, ResultsFileError) as error:
        raise BenchmarkError(f"report: {error}") from None


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt (so running processes are stopped and the attempt recorded)."""
    def handler(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:  # None: a handler installed outside Python (Ray's), which cannot be put back from here
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


@contextlib.contextmanager
def lock_output(paths: BenchmarkPaths) -> Iterator[None]:
    """One runner per output folder at a time."""
    paths.output_root.mkdir(parents=True, exist_ok=True)
    with contextlib.ExitStack() as stack:
        try:
            stack.enter_context(writing(paths.output_root, paths.output_root / "benchmark.lock"))
        except OutputInUse:
            raise BenchmarkError(f"another `{PROGRAM} benchmark` is running on {paths.output_root}") from None
        yield


def refuse_conflicts(plan: Plan) -> None:
    """BenchmarkError naming the first needed output that conflicts with the recipe (nothing runs)."""
    conflicts = plan.conflicts()
    if conflicts:
        more = f" (and {len(conflicts) - 1} more: see --plan)" if len(conflicts) > 1 else ""
        raise BenchmarkError(f"{conflicts[0].id}: {plan.status[conflicts[0].id].detail}{more}")


def report_due(paths: BenchmarkPaths) -> bool:
    """Whether the report step has something to do: there are results, and the report on disk is not theirs."""
    return expected_report(paths) is not None and not check_report(paths).complete


def execute_step(step: Step, status: Status, config: BenchmarkConfig, paths: BenchmarkPaths, invocation: str,
                 on_poll: Callable[[], None] = lambda: None) -> None:
    """Do one step of the plan (`status`: its status there) on this machine, whichever executor runs
    it: its `clsdp` subprocesses (a training's runs `config.workers` at a time), then what the step
    checks or records (a training's final checkpoints; an evaluation's provenance); the report in-process."""
    if step.kind == "report":
        write_report(paths)
        return
    jobs = step_jobs(step, status, config, paths)
    limit = config.workers if step.kind == "train" else 1
    run_jobs(jobs, limit, on_poll)
    if step.kind == "train":
        recipe = config.recipe(step.task)
        for agent in status.agents:
            check = check_training(recipe, step, agent, paths, config.preset)
            if not check.complete:
                raise BenchmarkError(f"{step.id}: the run finished but its latest checkpoint is at step {check.detail}")
    if step.kind == "eval":
        (job,) = jobs
        record_provenance(paths.results_file(step.task, step.method), job.command, config, config.recipe(step.task),
                          invocation)


class Runner:
    """Runs one plan's steps, with a progress display and the timeline."""

    def __init__(self, plan: Plan, invocation: str, console: Console | None = None) -> None:
        self.plan, self.config, self.paths = plan, plan.config, plan.paths
        self.invocation = invocation
        self.console = console or Console()
        self.timeline = Timeline(self.paths.timeline)

    def run(self) -> list[str]:
        """Run every step to do; return the ids of the steps that ran."""
        refuse_conflicts(self.plan)
        todo = self.plan.todo()
        if not todo:
            self.console.print(f"benchmark {self.config.name}: every step is done")
            return []
        ran: list[str] = []
        columns = (SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                   TimeElapsedColumn())
        with lock_output(self.paths), sigterm_as_interrupt(), Progress(*columns, console=self.console) as progress:
            self.timeline.append("run", f"{self.invocation} (commit {git_commit()[:12]}; {describe_machine()})")
            overall = progress.add_task(f"benchmark {self.config.name}", total=len(todo))
            for step in todo:
                if self._run_step(step, self.plan.status[step.id], progress):
                    ran.append(step.id)
                progress.advance(overall)
        return ran

    def _run_step(self, step: Step, status: Status, progress: Progress) -> bool:
        if step.kind == "report" and not report_due(self.paths):
            return False  # no results yet, or regenerated after the last cell already
        task = progress.add_task(step.label, total=None)
        try:
            with self.timeline.attempt(step.id) as attempt:
                execute_step(step, status, self.config, self.paths, self.invocation,
                             self._poller(step, status, progress, task))
        finally:
            progress.remove_task(task)
        progress.console.print(f"{step.label}: done in {attempt.seconds / 60:.1f} min")
        if step.kind == "eval":
            self._report(progress)
        return True

    def _report(self, progress: Progress) -> None:
        with self.timeline.attempt("report"):
            write_report(self.paths)
        progress.console.print(f"report: {self.paths.report}.md")

    def _poller(self, step: Step, status: Status, progress: Progress, task: int) -> Callable[[], None]:
        """Updates the step's progress bar from its outputs (training steps, recorded or re-rendered demos)."""
        recipe = self.config.recipe(step.task) if step.task else None
        if step.kind == "train" and recipe is not None:
            final = final_step(recipe, step.spec, step.stage)
            root = self.paths.run_root(step.task, step.method)
            files = [stage_run_dir(root, step.spec, step.stage, a) / METRICS_FILE for a in status.agents]
            progress.update(task, total=final * len(files))
            return lambda: progress.update(task, completed=sum(min(final, _logged_step(f)) for f in files))
        if step.kind in ("demos", "depth") and recipe is not None:
            folder = self.paths.demo_dir(step.task) if step.kind == "demos" else self.paths.depth_dir(step.task)
            progress.update(task, total=recipe.demos)
            return lambda: progress.update(task, completed=min(recipe.demos, len(list(folder.glob("seed_*.h5")))))
        return lambda: None


def run_benchmark(config: BenchmarkConfig, paths: BenchmarkPaths, invocation: str,
                  console: Console | None = None) -> list[str]:
    """Make the plan and run what is to do; returns the ids of the steps that ran."""
    return Runner(make_plan(config, paths), invocation, console).run()

