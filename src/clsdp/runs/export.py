"""Export a trained run's deployed policies only, small enough to ship or share (`clsdp export`).

    clsdp export --checkpoint outputs/liftbarrier_cpu/clsdp --out pretrained/LiftBarrier_clsdp \
        --command "bash scripts/liftbarrier_cpu.sh"

The export keeps the run layout (`clsdp eval --checkpoint <out>` reads it like the run) with each
policy's latest config.json and EMA weights; frozen pretrained encoders are never in our weights
(they load from their path), and the optimizer state and raw weights are left behind. The method,
team size, task, demo camera size and dataset fingerprint come from the run's own checkpoints into
the manifest; an option that contradicts them is refused, naming both values.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from clsdp.methods import MethodName, get_method
from clsdp.provenance import git_commit
from clsdp.runs.checkpoints import latest_method_checkpoint
from clsdp.runs.layout import (
    CAMERA_HW,
    CONFIG_FILE,
    DATASET_FINGERPRINT,
    DEPLOYMENT_MANIFEST,
    EMA_FILE,
    TRAINED_TASK,
    policy_run_dirs,
)
from clsdp.runs.team_loader import (
    deployed_method,
    trained_camera_hw,
    trained_dataset_fingerprint,
    trained_task,
    training_only_parameters,
)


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
    method: MethodName | None = None
    """Default: the method the run's checkpoints record (given, it must be that one)."""
    num_agents: int | None = None
    """Default: the run's team size (given, it must be that one)."""
    command: str = ""
    """The command that trained the run (recorded in deployment.json)."""
    camera_height: int | None = None
    """Head-camera size of the demos it was trained on (evaluation must render the same); default: the
    size the run's checkpoints record, needed only for runs trained before they recorded it."""
    camera_width: int | None = None
    overwrite: bool = False
    """Replace an existing folder at --out (without it, one is refused)."""


def export_run(args: ExportArgs) -> Path:
    """Check the options against the run's records, then `export_deployment` with them in the manifest."""
    recorded_method, recorded_agents = deployed_method(args.checkpoint)
    for option, given, recorded in (("--method", args.method, recorded_method),
                                    ("--num-agents", args.num_agents, recorded_agents)):
        if given is not None and given != recorded:
            raise ValueError(f"{option} {given}: the policies of {args.checkpoint} are {recorded}")
    spec = get_method(recorded_method)
    camera = trained_camera_hw(args.checkpoint, spec, recorded_agents)
    given_camera = (args.camera_height, args.camera_width)
    if None not in given_camera and camera is not None and tuple(given_camera) != camera:
        raise ValueError(f"--camera-height/--camera-width {given_camera[0]}x{given_camera[1]}: the policies of "
                         f"{args.checkpoint} were trained on {camera[0]}x{camera[1]} demo cameras")
    if camera is None:
        if None in given_camera:
            raise ValueError(f"{args.checkpoint} does not record its demo cameras' size (trained before checkpoints "
                             "did): give --camera-height and --camera-width")
        camera = given_camera
    if args.out.exists() and not args.overwrite:
        raise ValueError(f"{args.out} exists: --overwrite to replace it, or another --out")
    provenance = {TRAINED_TASK: trained_task(args.checkpoint, spec, recorded_agents),
                  DATASET_FINGERPRINT: trained_dataset_fingerprint(args.checkpoint, spec, recorded_agents),
                  "trained_by": args.command, "exported_at_commit": git_commit(), "source": str(args.checkpoint),
                  CAMERA_HW: list(camera)}
    return export_deployment(args.checkpoint, recorded_method, recorded_agents, args.out, provenance)
