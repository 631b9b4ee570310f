"""`clsdp analyze attribution | attention | trace | latent-probe`: thin tyro layers over the analysis studies."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import tyro


def _run(name: str, args_type: type, study: Callable[[object], Path], argv: list[str]) -> None:
    """Parse `argv` into `args_type`, run the study, print the JSON and plot it wrote; one error line on bad input."""
    args = tyro.cli(args_type, args=argv, prog=f"clsdp analyze {name}")
    try:
        path = study(args)
    except (ValueError, FileNotFoundError, KeyError) as error:
        raise SystemExit(f"clsdp analyze {name}: error: {error}") from None
    print(f"wrote {path} and {path.with_suffix('.png')}")


def attribution_command(argv: list[str]) -> None:
    """Integrated Gradients maps of the action chunk over one agent's camera, along a rollout."""
    from clsdp.analysis.attribution_study import AttributionArgs, run_attribution

    _run("attribution", AttributionArgs, run_attribution, argv)


def attention_command(argv: list[str]) -> None:
    """Text-vs-image attention mass of the contextualizer prior (Delta = text - image)."""
    from clsdp.analysis.attention_study import AttentionArgs, run_attention

    _run("attention", AttentionArgs, run_attention, argv)


def trace_command(argv: list[str]) -> None:
    """One evaluation episode step by step: TCPs, grippers, joints, objects and conditions."""
    from clsdp.analysis.trace_study import TraceArgs, run_trace

    _run("trace", TraceArgs, run_trace, argv)


def latent_probe_command(argv: list[str]) -> None:
    """Linear probes from an agent's own qpos and its latent z to the other agents' state."""
    from clsdp.analysis.latent_probe import LatentProbeArgs, run_latent_probe

    _run("latent-probe", LatentProbeArgs, run_latent_probe, argv)
