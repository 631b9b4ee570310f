"""`clsdp data build`: a thin tyro layer over `clsdp.data.build`.

    clsdp data build --demos demos/LiftBarrier --out data/LiftBarrier.zarr --image-size 64
    clsdp data build --demos a.h5 b.h5 --out data/x.zarr --max-episodes 90 --val-ratio 0.05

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


def build_command(argv: list[str]) -> None:
    """Build the zarr training dataset from ManiSkill demo files (h5 + json)."""
    # tyro reports bad options itself, including BuildConfig.__post_init__'s ValueError (exit 2).
    cfg = tyro.cli(BuildConfig, prog="clsdp data build", args=argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        build_dataset(cfg)
    except (DemoFileError, BuildError) as err:
        print(f"clsdp data build: error: {err}", file=sys.stderr)
        sys.exit(2)
