"""Parameter counts per module of every registered method, for each preset (`clsdp info`).

The default method's (CLS-DP's) modules are listed for one agent; the centralized baselines,
whose size grows with N, for N = 2, 3, 4. Models are built on the meta device with random-init
encoders (no weights are read; SigLIP uses transformers' default config, which is the
ViT-B/16-224 layout of google/siglip-base-patch16-224), so this runs anywhere in seconds.

    clsdp info                 # both presets
    clsdp info --preset cpu --num-agents 3 --json
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from clsdp.config import PRESETS, ExperimentConfig
from clsdp.methods import DEFAULT_METHOD, METHODS, configure, get_method

BASELINE_AGENTS = (2, 3, 4)
"""Agent counts for which the centralized baselines' sizes are printed (they grow with N)."""


def parameter_counts(preset: ExperimentConfig) -> dict[str, dict[str, int]]:
    """Module name -> {"trainable": n, "frozen": n} of one agent's models of the default method."""
    spec = get_method(DEFAULT_METHOD)
    return spec.parameter_breakdown(configure(preset, spec.name))


def baseline_report(preset: ExperimentConfig) -> dict[str, dict[str, dict]]:
    """{method: {"N=<n>": counts}} for the centralized methods at `BASELINE_AGENTS`."""
    return {
        name: {f"N={n}": spec.parameter_breakdown(configure(preset.with_dims(num_agents=n), name))
               for n in BASELINE_AGENTS}
        for name, spec in METHODS.items() if spec.centralized
    }


@dataclass
class InfoArgs:
    """Print parameter counts per module."""

    preset: Literal[(*PRESETS, "all")] = "all"  # type: ignore[valid-type]
    num_agents: int = 2
    """Agents of the task (changes the kinematics encoder / decoder slightly)."""
    json: bool = False
    """Print JSON instead of a table."""


def info_report(args: InfoArgs) -> dict[str, Any]:
    """{preset: {"prior_encoder_name", "counts", "baselines"}} for the asked presets."""
    names = list(PRESETS) if args.preset == "all" else [args.preset]
    report = {}
    for name in names:
        preset = PRESETS[name]().with_dims(num_agents=args.num_agents)
        report[name] = {"prior_encoder_name": configure(preset, DEFAULT_METHOD).prior_encoder_name,
                        "counts": parameter_counts(preset), "baselines": baseline_report(preset)}
    return report


def info_lines(report: dict[str, Any], num_agents: int) -> list[str]:
    """The table `clsdp info` prints."""
    lines = []
    for name, entry in report.items():
        lines.append(f"preset {name}  (prior encoders: {entry['prior_encoder_name']}, {num_agents} agents)")
        lines.append(f"  {'module':<42} {'trainable':>13} {'frozen':>13}")
        for module, c in entry["counts"].items():
            lines.append(f"  {module:<42} {c['trainable']:>13,} {c['frozen']:>13,}")
        lines.append("  centralized baselines (all cameras -> joint action; no prior), total trainable:")
        for method, per_n in entry["baselines"].items():
            sizes = next(iter(per_n.values()))["sizes"]
            cells = "  ".join(f"{n}: {c['total']['trainable']:>12,}" for n, c in per_n.items())
            lines.append(f"  {method:<9} U-Net {tuple(sizes['unet_down_dims'])}, feature {sizes['image_feature_dim']}:  {cells}")
        lines.append("")
    return lines
