"""`clsdp report robustness`: success against the size of one agent's fault, per method, on one task.

Input: results files of one task on one seed split, each either unperturbed (the fault's size 0)
or made by `clsdp eval --perturb KIND:agent=I,start=S,steps=K`. A curve is one method under one
fault (kind, agent, start) with K growing; its first point is the method's unperturbed file, so
every curve starts from the same episodes. Every perturbed cell is compared with that point seed
by seed (exact McNemar test, `clsdp.evaluation.metrics.paired_outcome`). Writes `<out>.md`,
`<out>.json` and `<out>.png` (atomically; a deterministic function of the input files).

    clsdp report robustness --results docs/results/robustness/LiftBarrier --out docs/results/robustness/LiftBarrier
"""

from __future__ import annotations

import io
import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from clsdp.atomic import atomic_write_outputs
from clsdp.evaluation.metrics import paired_outcome
from clsdp.evaluation.perturbations import Perturbation, parse_perturbation
from clsdp.evaluation.report import Cell, ReportError, method_order, success_cell
from clsdp.evaluation.results import EvalResults, load_results_files

SCHEMA = "clsdp.robustness/1"


@dataclass(frozen=True)
class Point:
    """One method under one fault of size `steps` (0: unperturbed)."""

    steps: int
    cell: Cell
    only_clean: int
    """Seeds the unperturbed run solved and this one did not."""
    only_perturbed: int
    p_value: float
    """Exact McNemar test against the unperturbed run (1.0 for the unperturbed point itself)."""


@dataclass(frozen=True)
class Curve:
    """One method's success as one fault (kind, agent, start) grows."""

    method: str
    label: str
    fault: str
    """The fault without its size, e.g. `camera_black:agent=1,start=60`."""
    points: tuple[Point, ...]


def fault_name(p: Perturbation) -> str:
    """`p.spec` without `steps=K`: what a curve varies the size of."""
    return p.spec.rsplit(",steps=", 1)[0]


def _perturbation_of(path: Path, results: EvalResults) -> Perturbation | None:
    text = results.config.get("perturb")
    if text is None:
        return None
    try:
        return parse_perturbation(text)
    except ValueError as error:
        raise ReportError(f"{path}: config.perturb: {error}") from None


def build_curves(loaded: Sequence[tuple[Path, EvalResults]]) -> list[Curve]:
    """Group the files into curves; refuse mixed tasks or seed splits, duplicates and curves without a
    clean run."""
    if not loaded:
        raise ReportError("no results files (schema clsdp.eval/2) found")
    first_path, first = loaded[0]
    clean: dict[str, tuple[Path, EvalResults]] = {}
    faulty: dict[tuple[str, str], dict[int, tuple[Path, EvalResults]]] = {}
    for path, results in loaded:
        if (results.task, results.seed_split) != (first.task, first.seed_split):
            raise ReportError(f"{path}: {results.task} on the {results.seed_split} seeds, {first_path}: {first.task} "
                              f"on the {first.seed_split} seeds; a robustness report is one task on one seed split")
        p = _perturbation_of(path, results)
        if p is None or p.steps == 0:
            if results.method in clean:
                raise ReportError(f"{path}: a second unperturbed run of {results.method}; the first is "
                                  f"{clean[results.method][0]}")
            clean[results.method] = (path, results)
            continue
        points = faulty.setdefault((results.method, fault_name(p)), {})
        if p.steps in points:
            raise ReportError(f"{path}: a second run of {results.method} under {p.spec}; the first is "
                              f"{points[p.steps][0]}")
        points[p.steps] = (path, results)
    curves = []
    for method in method_order(m for m, _ in faulty):
        if method not in clean:
            raise ReportError(f"{method}: perturbed runs but no unperturbed one to start its curves from")
        clean_path, clean_results = clean[method]
        for (m, fault), points in sorted(faulty.items()):
            if m != method:
                continue
            row = [_point(0, clean_path, clean_results, clean_results)]
            row += [_point(k, path, results, clean_results) for k, (path, results) in sorted(points.items())]
            curves.append(Curve(method, clean_results.method_label, fault, tuple(row)))
    if not curves:
        raise ReportError("no results file was evaluated with --perturb: nothing to plot against its size")
    return curves


def _point(steps: int, path: Path, results: EvalResults, clean: EvalResults) -> Point:
    if {e.seed for e in results.episodes} != {e.seed for e in clean.episodes}:
        raise ReportError(f"{path}: its seeds differ from its method's unperturbed run; a curve pairs them seed by seed")
    paired = paired_outcome(clean.episodes, results.episodes)
    p_value = 1.0 if steps == 0 else paired.p_value
    return Point(steps, success_cell(str(path), results), paired.only_first, paired.only_second, p_value)


def render_markdown(curves: Sequence[Curve], task: str, command: str) -> str:
    lines = [f"# Robustness on {task}: success against the size of one agent's fault", "",
             f"`{command}`. Generated from the results files it names; do not edit.", "",
             "K: control steps of a black or frozen camera or of a stop, or the delay of the actions "
             "(`clsdp eval --perturb`, `clsdp.evaluation.perturbations`). Each cell: success (Wilson 95 %), "
             "and seeds solved only unperturbed / only perturbed with the exact McNemar p against K = 0.", ""]
    for fault in sorted({c.fault for c in curves}):
        rows = [c for c in curves if c.fault == fault]
        sizes = sorted({p.steps for c in rows for p in c.points})
        lines += [f"## {fault}", "", "| method | " + " | ".join(f"K = {k}" for k in sizes) + " |",
                  "|---|" + "---|" * len(sizes)]
        for curve in rows:
            by_size = {p.steps: p for p in curve.points}
            lines.append(f"| {curve.label} | " + " | ".join(_cell(by_size.get(k)) for k in sizes) + " |")
        lines.append("")
    return "\n".join(lines)


def _cell(p: Point | None) -> str:
    if p is None:
        return "-"
    c = p.cell
    text = f"{c.percent:.0f} % ({c.successes}/{c.episodes}, {c.low:.0f}-{c.high:.0f})"
    return text if p.steps == 0 else f"{text}; {p.only_clean}/{p.only_perturbed}, p = {p.p_value:.2g}"


def render_plot(curves: Sequence[Curve], task: str) -> bytes:
    """PNG: one panel per fault, success % against K with Wilson 95 % bars, one line per method."""
    from matplotlib.figure import Figure  # no pyplot: no global backend state

    faults = sorted({c.fault for c in curves})
    fig = Figure(figsize=(4.2 * len(faults), 3.6), layout="constrained")
    for i, fault in enumerate(faults):
        ax = fig.add_subplot(1, len(faults), i + 1)
        for curve in (c for c in curves if c.fault == fault):
            ks = [p.steps for p in curve.points]
            ys = [p.cell.percent for p in curve.points]
            errors = [[p.cell.percent - p.cell.low for p in curve.points], [p.cell.high - p.cell.percent for p in curve.points]]
            ax.errorbar(ks, ys, yerr=errors, marker="o", capsize=3, label=curve.label)
        ax.set_title(f"{task}: {fault}", fontsize=8)
        ax.set_xlabel("K (control steps)")
        ax.set_ylabel("success (%)")
        ax.set_ylim(0, 105)
        ax.legend(fontsize=7)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120, metadata={"Software": None})
    return buffer.getvalue()


def make_robustness_report(paths: Sequence[Path], out: Path, command: str) -> list[Curve]:
    """Read the files, build the curves and write `<out>.md`, `.json`, `.png`."""
    loaded = load_results_files(paths)
    curves = build_curves(loaded)
    task = loaded[0][1].task
    data = {"schema": SCHEMA, "command": command, "task": task, "seed_split": loaded[0][1].seed_split,
            "curves": [asdict(c) for c in curves]}
    atomic_write_outputs(out, {".md": render_markdown(curves, task, command),
                               ".json": json.dumps(data, indent=2) + "\n", ".png": render_plot(curves, task)})
    return curves


@dataclass
class RobustnessArgs:
    """Success against the size of one agent's fault (`clsdp eval --perturb`), per method, on one task."""

    results: tuple[Path, ...]
    """Results files or folders of them (one task): each method's unperturbed run and its perturbed ones."""
    out: Path
    """Writes <out>.md, <out>.json and <out>.png."""
