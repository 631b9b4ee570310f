"""`clsdp eval`, `clsdp report`, `clsdp report seeds`, `clsdp report compare` and `clsdp report robustness`:
thin tyro layers over `evaluate.run_evaluation`, `report.make_report`, `seed_study.make_seed_study`,
`comparison.make_comparison` and `robustness.make_robustness_report`.

    clsdp eval --task LiftBarrier --method clsdp --checkpoint runs/lift --episodes 100 --workers 2 \
        --out results/LiftBarrier_clsdp.json --video-episodes 0 1
    clsdp report --results results/ --out docs/results/report
    clsdp report seeds --results results/ results_seed1/ --out docs/results/seed_study
    clsdp report compare --results results/LiftBarrier_clsdp.json analysis/LiftBarrier_clsdp_z0.json --out cmp
    clsdp report robustness --results robustness/LiftBarrier --out robustness/LiftBarrier
"""

from __future__ import annotations

import shlex
import sys
from collections.abc import Iterator
from contextlib import contextmanager

import tyro

from clsdp.evaluation.comparison import ComparisonArgs, make_comparison
from clsdp.evaluation.evaluate import EvalArgs, run_evaluation
from clsdp.evaluation.report import ReportArgs, ReportError, make_report, report_command_line
from clsdp.evaluation.results import ResultsFileError
from clsdp.evaluation.robustness import RobustnessArgs, make_robustness_report
from clsdp.evaluation.seed_study import SeedStudyArgs, make_seed_study
from clsdp.provenance import PROGRAM
from clsdp.workers import WorkerStartError


def eval_command(argv: list[str]) -> None:
    """Evaluate a trained team on the fixed evaluation seeds (JSON + videos)."""
    args = tyro.cli(EvalArgs, args=argv, prog="clsdp eval")
    try:
        out, results = run_evaluation(args)
    except (ValueError, FileNotFoundError, KeyError, WorkerStartError) as error:
        raise SystemExit(f"clsdp eval: error: {error}") from None
    except KeyboardInterrupt:
        raise SystemExit("clsdp eval: interrupted; its journal keeps the finished episodes: run it again with "
                         "the same arguments to resume") from None
    n = len(results.episodes)
    once = sum(e.success_once for e in results.episodes)
    end = sum(e.success_at_end for e in results.episodes)
    original = sum(bool(e.success_original_once) for e in results.episodes)
    label = {"demo": " [training seeds: diagnostic]", "val": " [validation seeds]"}.get(results.seed_split, "")
    print(f"{results.task} {results.method_label}{label}: success_once {once}/{n}, success_at_end {end}/{n}, "
          f"RoboFactory original {original}/{n} -> {out}")


@contextmanager
def _report_errors(prog: str) -> Iterator[None]:
    """Bad results files end the command with one line on stderr and exit status 2."""
    try:
        yield
    except (ResultsFileError, ReportError) as error:
        print(f"{prog}: error: {error}", file=sys.stderr)
        raise SystemExit(2) from None


def report_command(argv: list[str]) -> None:
    """Table II / III (markdown, JSON, plot) from evaluation results files."""
    args = tyro.cli(ReportArgs, args=argv, prog="clsdp report")
    command = report_command_line(args.results, args.out, args.key, args.attention, args.allow_incomplete)
    with _report_errors("clsdp report"):
        make_report(args.results, args.out, args.key, command, args.attention, args.allow_incomplete)
    print(f"wrote {args.out}.md, {args.out}.json, {args.out}.png")


def seed_study_command(argv: list[str]) -> None:
    """Success over several trainings per (task, method), from results files."""
    args = tyro.cli(SeedStudyArgs, args=argv, prog="clsdp report seeds")
    command = shlex.join([PROGRAM, "report", "seeds", "--results", *map(str, args.results), "--out", str(args.out)])
    with _report_errors("clsdp report seeds"):
        groups = make_seed_study(args.results, args.out, command)
    runs = sum(len(g.runs) for g in groups)
    print(f"{runs} runs in {len(groups)} cells -> {args.out}.md, {args.out}.json")


def comparison_command(argv: list[str]) -> None:
    """Results files of one task side by side, analyses included."""
    args = tyro.cli(ComparisonArgs, args=argv, prog="clsdp report compare")
    command = shlex.join([PROGRAM, "report", "compare", "--results", *map(str, args.results), "--out", str(args.out),
                          *(["--common-seeds"] if args.common_seeds else []),
                          *(["--arms", str(args.arms)] if args.arms is not None else [])])
    with _report_errors("clsdp report compare"):
        comparison = make_comparison(args.results, args.out, command, args.common_seeds, args.arms)
    print(f"{comparison.task}: {len(comparison.rows)} runs -> {args.out}.md, {args.out}.json")


def robustness_command(argv: list[str]) -> None:
    """Success against the size of one agent's fault, per method, on one task."""
    args = tyro.cli(RobustnessArgs, args=argv, prog="clsdp report robustness")
    command = shlex.join([PROGRAM, "report", "robustness", "--results", *map(str, args.results), "--out", str(args.out)])
    with _report_errors("clsdp report robustness"):
        curves = make_robustness_report(args.results, args.out, command)
    print(f"{len(curves)} curves -> {args.out}.md, {args.out}.json, {args.out}.png")
