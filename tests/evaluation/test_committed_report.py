"""`clsdp report` on the committed example results reproduces the committed report byte for byte."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = Path("docs/results/quickstart")
REPORT = Path("docs/results/quickstart_report")


def test_committed_report_is_reproduced(tmp_path):
    command = [sys.executable, "-m", "clsdp.cli", "report", "--results", str(RESULTS), "--out", str(REPORT)]
    # The committed command line (the report quotes it), run in a copy of docs/ so it overwrites the copy.
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    subprocess.run(["cp", "-r", str(ROOT / "docs"), str(tmp_path / "docs")], check=True)
    subprocess.run(command, cwd=tmp_path, env=env, check=True, capture_output=True)
    for suffix in (".md", ".json"):
        assert (tmp_path / REPORT).with_suffix(suffix).read_text() == (ROOT / REPORT).with_suffix(suffix).read_text()
