"""Expert report: success rate, episode length and throughput of every task's scripted expert.

Runs each expert on seeds 0 .. N-1 in state mode (no rendering, nothing recorded), across
worker processes, and writes a markdown table and the same numbers as JSON.
"""

from __future__ import annotations

import json
import statistics
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from clsdp.atomic import atomic_write
from clsdp.envs.registry import TASK_SPECS, task_spec
from clsdp.workers import run_in_workers

if TYPE_CHECKING:
    from clsdp.experts.solve import ExpertResult


@dataclass(frozen=True)
class ReportConfig:
    """Success rate, mean length and speed of every expert over seeds (state mode, not recorded)."""

    tasks: tuple[str, ...] = tuple(TASK_SPECS)
    seeds: int = 100
    seed_start: int = 0
    workers: int = 2
    out: Path = Path("docs/expert_report")
    """Writes <out>.md and <out>.json."""

    def command_line(self) -> str:
        """The `clsdp demos report` command that makes this report (options left at their default omitted,
        the seeds always given)."""
        default = ReportConfig()
        parts = ["clsdp demos report"]
        if self.tasks != default.tasks:
            parts.append("--tasks " + " ".join(self.tasks))
        parts.append(f"--seeds {self.seeds} --seed-start {self.seed_start}")
        if self.workers != default.workers:
            parts.append(f"--workers {self.workers}")
        if self.out != default.out:
            parts.append(f"--out {self.out}")
        return " ".join(parts)


@dataclass
class TaskSummary:
    task: str
    episodes: int
    successes: int
    success_rate: float
    mean_steps_successful: float
    episodes_per_minute: float
    """Per worker process, state mode (planning + physics, no rendering)."""
    failures: dict[str, int] = field(default_factory=dict)
    """Failure reason (phase or unmet condition) -> count."""


def _run(envs: dict, job: tuple[str, int]) -> tuple[str, ExpertResult]:
    """The expert on one (task, seed); `envs` is the worker's envs by task, built on first use."""
    from clsdp.envs.make import make_env
    from clsdp.experts.solve import run_expert

    task, seed = job
    if task not in envs:
        envs[task] = make_env(task, obs_mode="state")
    return task, run_expert(envs[task], seed)


def summarize(task: str, results: list) -> TaskSummary:
    ok = [r for r in results if r.success]
    return TaskSummary(
        task=task,
        episodes=len(results),
        successes=len(ok),
        success_rate=len(ok) / len(results),
        mean_steps_successful=statistics.mean(r.steps for r in ok) if ok else float("nan"),
        episodes_per_minute=60 * len(results) / sum(r.seconds for r in results),
        failures=dict(Counter(r.failure for r in results if not r.success)),
    )


def expert_report(config: ReportConfig) -> list[TaskSummary]:
    """Run the experts and write `<out>.md` and `<out>.json`; return the per-task summaries."""
    for name in ("seeds", "workers"):
        if getattr(config, name) < 1:
            raise ValueError(f"{name} must be >= 1, got {getattr(config, name)}")
    names = [task_spec(t).name for t in config.tasks]
    jobs = [(t, s) for t in names for s in range(config.seed_start, config.seed_start + config.seeds)]
    results: dict[str, list] = {t: [] for t in names}
    for task, result in run_in_workers(dict, (), _run, jobs, config.workers, desc="expert episodes"):
        results[task].append(result)
    summaries = [summarize(t, sorted(results[t], key=lambda r: r.seed)) for t in names]
    _write(config, summaries)
    return summaries


def markdown_table(summaries: list[TaskSummary], config: ReportConfig) -> str:
    lines = [
        f"# Scripted expert report\n\nProduced by `{config.command_line()}` "
        f"(state mode, {config.workers} worker processes). Episodes/min is per worker process.\n",
        "| task | agents | success | mean steps (successful) | episodes/min | failures |",
        "|---|---|---|---|---|---|",
    ]
    for s in summaries:
        failures = "; ".join(f"{reason} ({n})" for reason, n in s.failures.items()) or "-"
        lines.append(f"| {s.task} | {task_spec(s.task).num_agents} | {s.successes}/{s.episodes} ({100 * s.success_rate:.0f}%) "
                     f"| {s.mean_steps_successful:.0f} | {s.episodes_per_minute:.1f} | {failures} |")
    return "\n".join(lines) + "\n"


def _write(config: ReportConfig, summaries: list[TaskSummary]) -> None:
    config.out.parent.mkdir(parents=True, exist_ok=True)
    payload = {"config": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(config).items()},
               "tasks": [asdict(s) for s in summaries]}
    for suffix, text in ((".json", json.dumps(payload, indent=2)), (".md", markdown_table(summaries, config))):
        atomic_write(config.out.with_suffix(suffix), text)
