"""The summary `clsdp quickstart` ends with, from results files written by hand (the whole run is
tests/test_quickstart_slow.py)."""

from __future__ import annotations

import json
from pathlib import Path

from clsdp.quickstart import QuickstartArgs, QuickstartOutputs, summary_lines
from clsdp.seeds import EVAL_SEED_START


def _results(path: Path, successes: list[bool]) -> Path:
    episodes = [{"seed": EVAL_SEED_START + i, "instruction": "lift", "success_once": s, "success_at_end": s,
                 "length": 3, "success_original_once": s, "first_steps": {"success": 3} if s else {}}
                for i, s in enumerate(successes)]
    data = {"schema": "clsdp.eval/2", "task": "LiftBarrier", "num_agents": 2, "method": "clsdp",
            "method_label": "CLS-DP (ours)", "preset": "cpu", "encoder": "e", "checkpoint": "runs", "config": {},
            "commit": "c", "instruction_split": "heldout", "parameters": {"deployment": 1, "training_only": 0},
            "seed_split": "eval", "episodes": episodes}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))
    return path


def test_the_summary_gives_both_teams_success_the_paths_and_the_minutes(tmp_path: Path) -> None:
    tiny = _results(tmp_path / "results" / "LiftBarrier_clsdp.json", [False, True, False, False])
    shipped = _results(tmp_path / "pretrained" / "LiftBarrier_clsdp.json", [True] * 4)
    outputs = QuickstartOutputs(report=tmp_path / "report.md", results=tiny, runs=tmp_path / "runs",
                                dataset=tmp_path / "LiftBarrier.zarr", pretrained=Path("pretrained/LiftBarrier_clsdp"),
                                pretrained_results=shipped, minutes={"demos": 1.25, "evaluation": 3.0})
    lines = summary_lines(outputs, QuickstartArgs(out=tmp_path))
    assert lines[0] == "clsdp quickstart: done in 4.2 min (demos 1.2, evaluation 3.0)"
    assert lines[1].endswith("at 64 px; not a result): 1/4 held-out episodes succeed, 25% [5, 70] (Wilson 95%)")
    assert lines[2] == ("  shipped CLS-DP (ours) team (pretrained/LiftBarrier_clsdp): 4/4 held-out episodes succeed, "
                        "100% [51, 100] (Wilson 95%)")
    assert lines[3] == f"  report: {tmp_path / 'report.md'}"
    assert lines[4] == (f"  videos: {tmp_path / 'results/videos/LiftBarrier_clsdp'} (tiny run), "
                        f"{tmp_path / 'pretrained/videos/LiftBarrier_clsdp'} (shipped team)")
    without = summary_lines(QuickstartOutputs(**{**vars(outputs), "pretrained": None, "pretrained_results": None}),
                            QuickstartArgs(out=tmp_path, pretrained_episodes=0))
    assert without[2] == "  shipped team: skipped (--pretrained-episodes 0)" and "(shipped team)" not in without[4]
