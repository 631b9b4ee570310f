"""`clsdp bench step`: the real training step on a real dataset, by phase, against a baseline commit.

Each side is a worker process (`step_worker.py`) that builds one stage of one agent exactly as
`clsdp train` does: the `clsdp data build` store, the method's `prepare_data` (CLS-DP's prior
cache, whose build is timed), the loop's optimizer, schedule and EMA, one torch thread per
process (how the benchmark trains each agent). With `--baseline REV` a second worker runs the same
on the package of commit REV (`git archive` of its `src/`), and the two step in alternating blocks,
the order flipped every round, so that a noisy machine slows both alike. `--parallel N` gives each
side N workers (agents 0, 1, ... of the stage) that step their blocks at the same time, as the
benchmark trains a task's agents side by side, one core each: what a cell's training sees, where
one worker alone has the memory and caches to itself. Reported per side: the median seconds of
every phase (data, forward, backward, optimizer, EMA) and of the whole step over its workers'
steps, samples per second per worker, and the baseline / current ratios.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from contextlib import ExitStack
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import Any

from clsdp.config import PresetName
from clsdp.methods.registry import DEFAULT_METHOD
from clsdp.speed import step_worker

SRC = Path(__file__).resolve().parents[2]
"""The `src/` folder of this package's checkout (what the current side imports)."""
REPO = SRC.parent


@dataclass
class StepBenchArgs:
    """Seconds per training step by phase on a real store, today's package and optionally a baseline commit's."""

    dataset: Path
    """A store written by `clsdp data build`."""
    method: str = DEFAULT_METHOD
    """A registered method (default: CLS-DP)."""
    stage: str = "action-expert"
    """The stage to step (CLS-DP's action-expert is built on an untrained contextualizer: timing does
    not depend on the weights)."""
    agent: int = 0
    preset: PresetName = "cpu"
    override: tuple[str, ...] = ()
    """`clsdp train --override` items (a benchmark recipe's overrides)."""
    baseline: str | None = None
    """A git revision of this checkout to time side by side (e.g. a commit before a speed change)."""
    steps: int = 10
    """Timed steps per block."""
    rounds: int = 6
    """Blocks per side, alternating; one more untimed block per side warms up first."""
    threads: int = 1
    """torch intra-op threads of each worker."""
    parallel: int = 1
    """Workers per side stepping at the same time: agents `agent`, `agent` + 1, ... (the store's team must have them)."""
    out: Path | None = None
    """Also write the JSON here, and its Markdown table beside it (`.md`), atomically."""
    json: bool = False


class StepBenchError(ValueError):
    """A step benchmark that cannot run as asked (the message names the option)."""


class _Worker:
    """One side's worker process and its line protocol (see step_worker)."""

    def __init__(self, name: str, src: Path, label: str, args: StepBenchArgs, agent: int) -> None:
        self.name = name
        spec = {"dataset": str(Path(args.dataset).resolve()), "method": args.method, "stage": args.stage,
                "agent": agent, "preset": args.preset, "override": list(args.override), "threads": args.threads}
        env = {**os.environ, "PYTHONPATH": str(src), "OMP_NUM_THREADS": str(args.threads)}
        self.process = subprocess.Popen([sys.executable, "-P", step_worker.__file__, json.dumps(spec)],
                                        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
        self.built = self._reply("READY")
        package = src / Path(__file__).parents[1].name
        if Path(self.built["package"]) != package:
            raise StepBenchError(f"{name} worker imported the package from {self.built['package']}, not {package}")
        self.built["package"] = label  # checked above; recorded without this machine's paths

    def _reply(self, tag: str) -> Any:
        line = self.process.stdout.readline()
        if not line.startswith(tag + " "):
            code = self.process.wait()
            raise StepBenchError(f"the {self.name} worker ended (exit {code}) before answering {tag}; its error is above")
        return json.loads(line[len(tag) + 1:])

    def start_block(self, steps: int) -> None:
        self.process.stdin.write(f"{steps}\n")
        self.process.stdin.flush()

    def end_block(self) -> dict[str, list[float]]:
        return self._reply("BLOCK")

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.stdin.write("\n")
            self.process.stdin.flush()
            self.process.wait()


def _block(workers: list[_Worker], steps: int) -> dict[str, list[float]]:
    """`steps` steps on every worker of a side at the same time; every worker's step seconds by phase."""
    for worker in workers:
        worker.start_block(steps)
    times: dict[str, list[float]] = {p: [] for p in step_worker.PHASES}
    for worker in workers:
        for phase, values in worker.end_block().items():
            times[phase].extend(values)
    return times


def export_tree(revision: str, into: Path) -> Path:
    """`src/` of `revision` of this checkout, extracted under `into`; returns that `src/` folder."""
    try:
        archive = subprocess.run(["git", "-C", str(REPO), "archive", revision, "src"], capture_output=True,
                                 check=True).stdout
    except (OSError, subprocess.CalledProcessError) as error:
        detail = getattr(error, "stderr", b"") or b""
        raise StepBenchError(f"--baseline {revision}: not a revision of {REPO} ({detail.decode().strip() or error})") from None
    with tarfile.open(fileobj=BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")
    return into / "src"


def _summary(times: dict[str, list[float]], batch_size: int) -> dict[str, Any]:
    """Median seconds per phase and per step (the sum of a step's phases), and samples per second."""
    steps = [sum(parts) for parts in zip(*times.values(), strict=True)]
    step_s = statistics.median(steps)
    return {"median_s": {phase: statistics.median(values) for phase, values in times.items()},
            "step_s": step_s, "samples_per_s": batch_size / step_s, "timed_steps": len(steps)}


def bench_step(args: StepBenchArgs) -> dict[str, Any]:
    """Phase medians of `args.stage`'s training step, for today's package and `args.baseline`'s."""
    if not Path(args.dataset).is_dir():
        raise StepBenchError(f"--dataset {args.dataset}: no such folder (build one with `clsdp data build`)")
    if min(args.steps, args.rounds, args.threads, args.parallel) < 1:
        raise StepBenchError("--steps, --rounds, --threads and --parallel must be at least 1")
    with ExitStack() as stack:
        package = Path(SRC.name) / Path(__file__).parents[1].name
        sides = {"current": (SRC, f"{package} (this checkout)")}
        if args.baseline is not None:
            tmp = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="clsdp-baseline-")))
            sides = {"baseline": (export_tree(args.baseline, tmp), f"{args.baseline}:{package}"), **sides}
        workers: dict[str, list[_Worker]] = {}
        for name, (src, label) in sides.items():  # built one after the other: the prior-cache times do not overlap
            workers[name] = []
            for k in range(args.parallel):
                workers[name].append(_Worker(name, src, label, args, args.agent + k))
                stack.callback(workers[name][-1].close)
        times: dict[str, dict[str, list[float]]] = {name: {p: [] for p in step_worker.PHASES} for name in workers}
        for name in workers:
            _block(workers[name], args.steps)  # warm-up
        for r in range(args.rounds):
            for name in (list(workers) if r % 2 == 0 else list(workers)[::-1]):
                for phase, values in _block(workers[name], args.steps).items():
                    times[name][phase].extend(values)
        result: dict[str, Any] = {
            "method": args.method, "stage": args.stage, "agent": args.agent, "dataset": str(args.dataset),
            "baseline_revision": args.baseline, "cpu_count": os.cpu_count(), "current_src_modified": _src_modified(),
            "parallel": args.parallel,
            "sides": {name: {**workers[name][0].built, **_summary(times[name], workers[name][0].built["batch_size"])}
                      for name in workers},
        }
    if args.baseline is not None:
        base, cur = result["sides"]["baseline"], result["sides"]["current"]
        result["baseline_commit"] = _resolve(args.baseline)
        result["speedup"] = {"step": round(base["step_s"] / cur["step_s"], 3),
                             **{p: round(base["median_s"][p] / cur["median_s"][p], 3) for p in step_worker.PHASES},
                             "prepare_data": round(base["prepare_data_s"] / cur["prepare_data_s"], 3)
                             if cur["prepare_data_s"] > 0.05 else None}
    return result


def _src_modified() -> bool:
    """Whether the current side's `src/` differs from its commit (the recorded commit is then not what ran)."""
    status = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--", "src"], capture_output=True,
                            text=True)
    return status.returncode != 0 or bool(status.stdout.strip())


def _resolve(revision: str) -> str:
    return subprocess.run(["git", "-C", str(REPO), "rev-parse", revision], capture_output=True, text=True,
                          check=True).stdout.strip()


def _agents(result: dict[str, Any]) -> str:
    parallel = result.get("parallel", 1)
    first = result["agent"]
    return f"agent {first}" if parallel == 1 else f"agents {first}-{first + parallel - 1} side by side"


def _side_by_side(result: dict[str, Any]) -> str:
    parallel = result.get("parallel", 1)
    return "" if parallel == 1 else f", each block stepping the side's {parallel} workers at once (one thread each)"


def step_markdown(result: dict[str, Any]) -> str:
    """The measurement (with its provenance) as a Markdown table: ms per phase of each side, and the ratios."""
    sides, ratio = result["sides"], result.get("speedup")
    names = list(sides)
    current = sides["current"]
    header = " | ".join(["phase", *(f"{n} ms" for n in names), *(["baseline / current"] if ratio else [])])
    rows = [f"| {header} |", "|" + "---|" * (1 + len(names) + bool(ratio))]
    for phase in (*current["median_s"], "step"):
        ms = [1000 * (s["step_s"] if phase == "step" else s["median_s"][phase]) for s in sides.values()]
        rows.append("| " + " | ".join([phase, *(f"{v:.1f}" for v in ms), *([f"{ratio[phase]:.2f}x"] if ratio else [])]) + " |")
    rows.append("| " + " | ".join(["samples / s", *(f"{s['samples_per_s']:.1f}" for s in sides.values()),
                                    *([f"{ratio['step']:.2f}x"] if ratio else [])]) + " |")
    prepare = ratio.get("prepare_data") if ratio else None
    rows.append("| " + " | ".join(["prepare_data s", *(f"{s['prepare_data_s']:.1f}" for s in sides.values()),
                                    *([f"{prepare:.2f}x" if prepare else "-"] if ratio else [])]) + " |")
    against = (f", against baseline commit `{result['baseline_commit'][:12]}`" if ratio else "")
    modified = " (with uncommitted changes to src/)" if result.get("current_src_modified") else ""
    return "\n".join([
        f"# Training step by phase: {result['method']} {result['stage']}, {_agents(result)}",
        "",
        f"`{result.get('command') or 'clsdp bench step'}` on commit `{(result.get('commit') or '?')[:12]}`{modified}"
        f"{against}; {result['dataset']}, batch {current['batch_size']}, median of {current['timed_steps']} timed "
        f"steps per side in alternating blocks{_side_by_side(result)}; {result.get('cpu', '?')}, {result['cpu_count']} CPUs, "
        f"{result.get('date', '?')}. Generated from the JSON beside this file.",
        "",
        *rows,
        "",
    ])
