"""`clsdp report` and `clsdp report compare` reproduce the committed reports byte for byte."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

import tyro

from clsdp.evaluation.comparison import SCHEMA, make_comparison
from clsdp.evaluation.report import REPORT_SCHEMA, ReportArgs, make_report

ROOT = Path(__file__).resolve().parents[2]
REPORT = Path("docs/results/quickstart_report")


def test_committed_report_is_reproduced(tmp_path):
    """The committed example report is what its recorded command writes (its results file predates the
    provenance rule, so the command takes it with --allow-incomplete and the report lists it)."""
    command = json.loads((ROOT / REPORT).with_suffix(".json").read_text())["command"]
    assert shlex.split(command)[:3] == ["clsdp", "report", "--results"] and "--allow-incomplete" in command
    # The committed command line (the report quotes it), run in a copy of docs/ so it overwrites the copy.
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    subprocess.run(["cp", "-r", str(ROOT / "docs"), str(tmp_path / "docs")], check=True)
    subprocess.run([sys.executable, "-m", "clsdp.cli", *shlex.split(command)[1:]], cwd=tmp_path, env=env, check=True,
                   capture_output=True)
    for suffix in (".md", ".json"):
        assert (tmp_path / REPORT).with_suffix(suffix).read_text() == (ROOT / REPORT).with_suffix(suffix).read_text()


def test_every_committed_report_is_reproduced(tmp_path, monkeypatch):
    """Every committed `clsdp report` output (Table II of the benchmark, its training seeds, the variants) is
    what its recorded command writes from the committed results files."""
    monkeypatch.chdir(ROOT)
    found = [p for p in sorted(Path("docs").rglob("*.json")) if json.loads(p.read_text()).get("schema") == REPORT_SCHEMA]
    assert len(found) >= 5, found
    for path in found:
        command = json.loads(path.read_text())["command"]
        argv = shlex.split(command)
        args = tyro.cli(ReportArgs, args=argv[2:])
        assert args.out == path.with_suffix("")
        out = tmp_path / path.stem
        make_report(args.results, out, args.key, command, args.attention, args.allow_incomplete)
        for suffix in (".md", ".json"):
            assert out.with_name(out.name + suffix).read_text() == path.with_suffix(suffix).read_text(), path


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
        arms = int(argv[argv.index("--arms") + 1]) if "--arms" in argv else None
        make_comparison(results, out, command, common_seeds="--common-seeds" in argv, arms=arms)
        for suffix in (".md", ".json"):
            assert out.with_name(out.name + suffix).read_text() == path.with_suffix(suffix).read_text()
