"""Export a trained run's deployed policies only, small enough to ship or share (`clsdp export`).

    clsdp export --checkpoint outputs/liftbarrier_cpu/clsdp --method clsdp --num-agents 2 \
        --out pretrained/LiftBarrier_clsdp --command "bash scripts/liftbarrier_cpu.sh"

The export keeps the run layout (`clsdp eval --checkpoint <out>` reads it like the run) with each
policy's latest config.json and EMA weights; frozen pretrained encoders are never in our weights
(they load from their path), and the optimizer state and raw weights are left behind.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from clsdp.methods import DEFAULT_METHOD, MethodName, get_method
from clsdp.runs.checkpoints import latest_method_checkpoint
from clsdp.runs.layout import CONFIG_FILE, DEPLOYMENT_MANIFEST, EMA_FILE, policy_run_dirs
from clsdp.runs.team_loader import training_only_parameters


def export_deployment(run_root: Path, method: str, num_agents: int, out: Path, provenance: dict[str, Any]) -> Path:
    """Copy the deployed policies of a run root (latest checkpoint's config.json + EMA weights only)
    into `out`, in the run layout `load_policies` reads, plus a manifest with `provenance`
    (the command that trained it, the commit, ...). Training state and raw weights are left out.

    Training-only modules (CLS-DP's stage-1 kinematics encoder/decoder) are not exported: the
    manifest keeps their parameter count. Written to a temp folder and renamed into place.
    """
    spec = get_method(method)
    out = Path(out)
    tmp = out.with_name(f".{out.name}.partial")
    shutil.rmtree(tmp, ignore_errors=True)
    files = {}
    for run_dir in policy_run_dirs(run_root, spec, num_agents):
        ckpt = latest_method_checkpoint(run_dir, spec.name)
        target = tmp / ckpt.relative_to(Path(run_root))
        target.mkdir(parents=True)
        for name in (CONFIG_FILE, EMA_FILE):
            shutil.copy2(ckpt / name, target / name)
        files[str(run_dir.relative_to(run_root))] = str(ckpt.name)
    manifest = {"method": spec.name, "num_agents": num_agents, "checkpoints": files,
                "training_only_parameters": training_only_parameters(run_root, spec, num_agents), **provenance}
    (tmp / DEPLOYMENT_MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
    shutil.rmtree(out, ignore_errors=True)
    tmp.rename(out)
    return out


@dataclass
class ExportArgs:
    """Copy a run's deployed policies (config + EMA weights) into a shippable folder."""

    checkpoint: Path
    """Run root written by `clsdp train`."""
    out: Path
    method: MethodName = DEFAULT_METHOD
    num_agents: int = 2
    command: str = ""
    """The command that trained the run (recorded in deployment.json)."""
    camera_height: int = 128
    """Head-camera size of the demos it was trained on (evaluation must render the same)."""
    camera_width: int = 128
