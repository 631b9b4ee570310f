"""`clsdp report` and `clsdp report compare` reproduce the committed reports byte for byte."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

from clsdp.evaluation.comparison import SCHEMA, make_comparison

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


def test_committed_comparisons_are_reproduced(tmp_path, monkeypatch):
    """Every committed `clsdp report compare` output is what its recorded command writes."""
    monkeypatch.chdir(ROOT)
    found = [p for p in sorted(Path("docs").rglob("*.json")) if json.loads(p.read_text()).get("schema") == SCHEMA]
    assert found, "no committed comparison"
    for path in found:
        command = json.loads(path.read_text())["command"]
        argv = shlex.split(command)
        results = [Path(a) for a in argv[argv.index("--results") + 1:argv.index("--out")]]
        assert Path(argv[argv.index("--out") + 1]) == path.with_suffix("")
        out = tmp_path / path.stem
        make_comparison(results, out, command, common_seeds="--common-seeds" in argv)
        for suffix in (".md", ".json"):
            assert out.with_name(out.name + suffix).read_text() == path.with_suffix(suffix).read_text()
