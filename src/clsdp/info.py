"""`clsdp info`: parameter counts per module of the CLS-DP models and of the centralized DP /
LargeDP baselines (for N = 2, 3, 4 agents), for each preset.

Models are built on the meta device with random-init encoders (no weights are read; SigLIP uses
transformers' default config, which is the ViT-B/16-224 layout of google/siglip-base-patch16-224),
so this runs anywhere in seconds.

    clsdp info                 # both presets
    clsdp info --preset cpu --num-agents 3 --json
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Literal

import torch
import tyro
from torch import nn

from clsdp.config import CENTRALIZED_METHODS, PRESETS, ExperimentConfig, apply_method
from clsdp.data.normalizer import Normalizer
from clsdp.models.action_expert import ActionExpert
from clsdp.models.centralized import CentralizedDP, joint_normalizer_dims
from clsdp.models.contextualizer import Contextualizer

BASELINE_AGENTS = (2, 3, 4)
"""Agent counts for which the centralized baselines' sizes are printed (they grow with N)."""


def _count(modules: list[nn.Module]) -> dict[str, int]:
    params = [p for m in modules if m is not None for p in m.parameters()]
    trainable = sum(p.numel() for p in params if p.requires_grad)
    return {"trainable": trainable, "frozen": sum(p.numel() for p in params) - trainable}


def parameter_counts(cfg: ExperimentConfig) -> dict[str, dict[str, int]]:
    """Module name -> {"trainable": n, "frozen": n} for one agent's contextualizer and action-expert."""
    with torch.device("meta"):
        norm = Normalizer.identity(cfg.dims.normalizer_dims())
        ctx = Contextualizer(cfg.contextualizer, norm, load_pretrained=False)
        expert = ActionExpert(cfg.action_expert, norm)
    p = ctx.prior
    counts = {
        "contextualizer.prior.image_encoder": _count([p.image_encoder]),
        "contextualizer.prior.text_encoder": _count([p.text_encoder]),
        "contextualizer.prior.fusion+head": _count([p.image_proj, p.text_proj, p.layers, p.head]),
        "contextualizer.kinematics_encoder": _count([ctx.kinematics_encoder]),
        "contextualizer.decoder": _count([ctx.decoder]),
        "contextualizer (total)": _count([ctx]),
        "action_expert.image_encoder": _count([expert.image_encoder]),
        "action_expert.latent_to_tokens": _count([expert.latent_to_tokens]),
        "action_expert.unet": _count([expert.unet]),
        "action_expert (total)": _count([expert]),
    }
    counts["deployed policy: prior + action_expert"] = _count([p, expert])
    counts["training only: kinematics_encoder + decoder"] = _count([ctx.kinematics_encoder, ctx.decoder])
    return counts


def centralized_parameter_counts(cfg: ExperimentConfig, method: str, num_agents: int) -> dict[str, dict[str, int]]:
    """Module name -> counts of the DP / LargeDP model of preset `cfg` for `num_agents` agents."""
    cfg = apply_method(cfg.with_dims(num_agents=num_agents), method)
    with torch.device("meta"):
        dp = CentralizedDP(cfg.action_expert, Normalizer.identity(joint_normalizer_dims(cfg.action_expert)))
    e = cfg.action_expert
    return {
        "sizes": {"unet_down_dims": list(e.unet.down_dims), "image_feature_dim": e.image_feature_dim},
        "image_encoders (one per camera)": _count([dp.image_encoders]),
        "unet": _count([dp.unet]),
        "total": _count([dp]),
    }


def baseline_report(cfg: ExperimentConfig) -> dict[str, dict[str, dict]]:
    """{method: {"N=<n>": counts}} for the centralized baselines at `BASELINE_AGENTS`."""
    return {m: {f"N={n}": centralized_parameter_counts(cfg, m, n) for n in BASELINE_AGENTS} for m in CENTRALIZED_METHODS}


@dataclass
class InfoArgs:
    """Print parameter counts per module."""

    preset: Literal["cpu", "paper", "all"] = "all"
    num_agents: int = 2
    """Agents of the task (changes the kinematics encoder / decoder slightly)."""
    json: bool = False
    """Print JSON instead of a table."""


def run(argv: list[str]) -> None:
    args = tyro.cli(InfoArgs, args=argv, prog="clsdp info")
    names = list(PRESETS) if args.preset == "all" else [args.preset]
    report = {}
    for name in names:
        cfg = PRESETS[name]().with_dims(num_agents=args.num_agents)
        report[name] = {"prior_encoder_name": cfg.prior_encoder_name, "counts": parameter_counts(cfg),
                        "baselines": baseline_report(cfg)}
    if args.json:
        print(json.dumps(report, indent=2))
        return
    for name, entry in report.items():
        print(f"preset {name}  (prior encoders: {entry['prior_encoder_name']}, {args.num_agents} agents)")
        print(f"  {'module':<42} {'trainable':>13} {'frozen':>13}")
        for module, c in entry["counts"].items():
            print(f"  {module:<42} {c['trainable']:>13,} {c['frozen']:>13,}")
        print("  centralized baselines (all cameras -> joint action; no prior), total trainable:")
        for method, per_n in entry["baselines"].items():
            sizes = next(iter(per_n.values()))["sizes"]
            cells = "  ".join(f"{n}: {c['total']['trainable']:>12,}" for n, c in per_n.items())
            print(f"  {method:<9} U-Net {tuple(sizes['unet_down_dims'])}, feature {sizes['image_feature_dim']}:  {cells}")
        print()
