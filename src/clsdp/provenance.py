"""Where a result came from: the checkout's commit, recorded in results, reports and exports, and the
package's code version (its git tree), which names an evaluation's journal."""

from __future__ import annotations

import dataclasses
import json
import subprocess
from pathlib import Path
from typing import Any

PROGRAM = "clsdp"
"""The command-line program, as recorded command lines spell it."""


def git_commit() -> str:
    """The checkout's HEAD sha, or "unknown" outside a git checkout."""
    return _rev_parse("HEAD")


def package_tree() -> str:
    """The git tree hash of the clsdp package at HEAD, or "unknown" outside a git checkout: it changes
    with the package's code only, not with commits of docs, results or tests."""
    return _rev_parse("HEAD:./")


def _rev_parse(revision: str) -> str:
    """`git rev-parse revision` run in the package's folder, or "unknown" outside a git checkout."""
    try:
        return subprocess.run(["git", "rev-parse", revision], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def args_config(args: Any) -> dict[str, Any]:
    """A command's args dataclass as JSON-ready data (paths as strings), recorded beside its results."""
    return json.loads(json.dumps(dataclasses.asdict(args), default=str))
