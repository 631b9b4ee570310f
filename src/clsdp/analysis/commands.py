"""`clsdp analyze attribution | attention | trace`: thin tyro layers over the analysis studies."""

from __future__ import annotations

import tyro


def attribution_command(argv: list[str]) -> None:
    """Integrated Gradients maps of the action chunk over one agent's camera, along a rollout."""
    from clsdp.analysis.attribution_study import AttributionArgs, run_attribution

    args = tyro.cli(AttributionArgs, args=argv, prog="clsdp analyze attribution")
    try:
        path = run_attribution(args)
    except (ValueError, FileNotFoundError, KeyError) as error:
        raise SystemExit(f"clsdp analyze attribution: error: {error}") from None
    print(f"wrote {path} and {path.with_suffix('.png')}")


def attention_command(argv: list[str]) -> None:
    """Text-vs-image attention mass of the contextualizer prior (Delta = text - image)."""
    from clsdp.analysis.attention_study import AttentionArgs, run_attention

    args = tyro.cli(AttentionArgs, args=argv, prog="clsdp analyze attention")
    try:
        path = run_attention(args)
    except (ValueError, FileNotFoundError, KeyError) as error:
        raise SystemExit(f"clsdp analyze attention: error: {error}") from None
    print(f"wrote {path} and {path.with_suffix('.png')}")


def trace_command(argv: list[str]) -> None:
    """One evaluation episode step by step: TCPs, grippers, joints, objects and conditions."""
    from clsdp.analysis.trace_study import TraceArgs, run_trace

    args = tyro.cli(TraceArgs, args=argv, prog="clsdp analyze trace")
    try:
        path = run_trace(args)
    except (ValueError, FileNotFoundError, KeyError) as error:
        raise SystemExit(f"clsdp analyze trace: error: {error}") from None
    print(f"wrote {path} and {path.with_suffix('.png')}")
