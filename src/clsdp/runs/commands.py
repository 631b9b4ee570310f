"""`clsdp export`: a thin tyro layer over `clsdp.runs.export.export_deployment`."""

from __future__ import annotations

import tyro

from clsdp.provenance import git_commit
from clsdp.runs.export import ExportArgs, export_deployment


def export_command(argv: list[str]) -> None:
    """Copy a trained run's deployed policies (config + EMA weights) to ship them."""
    args = tyro.cli(ExportArgs, args=argv, prog="clsdp export")
    provenance = {"trained_by": args.command, "exported_at_commit": git_commit(), "source": str(args.checkpoint),
                  "camera_hw": [args.camera_height, args.camera_width]}
    try:
        out = export_deployment(args.checkpoint, args.method, args.num_agents, args.out, provenance)
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(f"clsdp export: error: {error}") from None
    size = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    print(f"wrote {out} ({size / 1e6:.1f} MB)")
