"""An analysis results folder: its JSON with the command line, the config and the commit, written atomically."""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path
from typing import Any

from clsdp.atomic import atomic_write
from clsdp.provenance import PROGRAM, args_config, git_commit


def provenance(args: Any) -> dict[str, Any]:
    """{"command", "config", "commit"} of an analysis run from its args dataclass."""
    return {"command": shlex.join([PROGRAM, *sys.argv[1:]]) if Path(sys.argv[0]).name == PROGRAM else None,
            "config": args_config(args), "commit": git_commit()}


def write_json(path: Path, schema: str, payload: dict[str, Any], args: Any) -> Path:
    """`payload` with the schema name and the run's provenance, as indented JSON."""
    atomic_write(path, json.dumps({"schema": schema, **provenance(args), **payload}, indent=2) + "\n")
    return path
