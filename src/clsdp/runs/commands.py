"""`clsdp export`: a thin tyro layer over `clsdp.runs.export.export_run`."""

from __future__ import annotations

import tyro

from clsdp.runs.export import ExportArgs, export_run


def export_command(argv: list[str]) -> None:
    """Copy a trained run's deployed policies (config + EMA weights) to ship them."""
    args = tyro.cli(ExportArgs, args=argv, prog="clsdp export")
    try:
        out = export_run(args)
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(f"clsdp export: error: {error}") from None
    size = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    print(f"wrote {out} ({size / 1e6:.1f} MB)")
