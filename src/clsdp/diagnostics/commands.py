"""`clsdp diagnose open-loop | curves`: thin tyro layers over `clsdp.diagnostics.measure`."""

from __future__ import annotations

import tyro

from clsdp.diagnostics.measure import CurvesArgs, OpenLoopArgs, run_curves, run_open_loop


def open_loop_command(argv: list[str]) -> None:
    """Open-loop action error of a trained run on its demos, per policy, sampler and split."""
    args = tyro.cli(OpenLoopArgs, args=argv, prog="clsdp diagnose open-loop")
    try:
        run_open_loop(args)
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(f"clsdp diagnose: error: {error}") from None


def curves_command(argv: list[str]) -> None:
    """Learning curves (open-loop error against training steps) from runs' metrics.jsonl."""
    args = tyro.cli(CurvesArgs, args=argv, prog="clsdp diagnose curves")
    try:
        run_curves(args)
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(f"clsdp diagnose: error: {error}") from None
