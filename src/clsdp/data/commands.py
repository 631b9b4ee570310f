"""`clsdp data ...`: command-line layer over `clsdp.data.build`.

    clsdp data build --demos demos/LiftBarrier-rf --out runs/data/LiftBarrier-rf.zarr --image-size 64
    clsdp data build --demos a.h5 b.h5 --out runs/data/x.zarr --max-episodes 90 --val-ratio 0.05

A bad input (corrupt or truncated h5, missing json sidecar, json/h5 mismatch, wrong control
mode, mixed tasks) or an existing output prints one error line and exits with status 2; nothing
is written. Reads the demo files; writes only the dataset at --out.
"""

from __future__ import annotations

import logging
import sys

import tyro

from clsdp.data.build import BuildConfig, BuildError, build_dataset
from clsdp.data.demo_files import DemoFileError


def run(argv: list[str]) -> None:
    """Parse `argv` (after `clsdp data`) and run the chosen sub-command."""
    # tyro reports bad options itself, including BuildConfig.__post_init__'s ValueError (exit 2).
    cfg = tyro.extras.subcommand_cli_from_dict({"build": BuildConfig}, prog="clsdp data", args=argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        build_dataset(cfg)
    except (DemoFileError, BuildError) as err:
        print(f"clsdp data build: error: {err}", file=sys.stderr)
        sys.exit(2)
