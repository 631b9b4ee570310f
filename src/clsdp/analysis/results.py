"""An analysis results folder: its JSON with the command line, the config and the commit, written atomically."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from clsdp.atomic import atomic_write
from clsdp.provenance import run_provenance


def write_json(path: Path, schema: str, payload: dict[str, Any], args: Any, indent: int | None = 2) -> Path:
    """`payload` with the schema name and the run's provenance, as JSON (indented unless `indent` is None)."""
    atomic_write(path, json.dumps({"schema": schema, **run_provenance(args), **payload}, indent=indent) + "\n")
    return path
