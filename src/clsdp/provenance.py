"""Where a result came from: the checkout's commit, recorded in results, reports and exports, and the
package's code version (its git tree), which names an evaluation's journal."""

from __future__ import annotations

import dataclasses
import datetime
import json
import platform
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

PROGRAM = "clsdp"
"""The command-line program, as recorded command lines spell it."""
CPUINFO = Path("/proc/cpuinfo")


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


def run_provenance(args: Any) -> dict[str, Any]:
    """{"command", "config", "commit"} of a run from its args dataclass (command: None outside the CLI)."""
    return {"command": shlex.join([PROGRAM, *sys.argv[1:]]) if Path(sys.argv[0]).name == PROGRAM else None,
            "config": args_config(args), "commit": git_commit()}


def measurement_provenance(args: Any) -> dict[str, Any]:
    """A benchmark measurement's provenance: the run's, plus the day and the machine it was measured on."""
    return {**run_provenance(args), "date": datetime.date.today().isoformat(),
            "cpu": cpu_model()}


def cpu_model(cpuinfo: Path = CPUINFO) -> str:
    """The CPU's model name from /proc/cpuinfo, else platform's processor or machine name."""
    try:
        for line in cpuinfo.read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name" and value.strip():
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"
