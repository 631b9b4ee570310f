"""`clsdp report robustness`: curves of success against a fault's size, paired with the clean run; bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from clsdp.evaluation.commands import robustness_command
from clsdp.evaluation.results import Episode, EvalResults, Parameters, save_results
from clsdp.methods import METHODS
from clsdp.seeds import EVAL_SEED_START


def _run(path: Path, method: str, solved: set[int], perturb: str | None = None, n: int = 10, task: str = "LiftBarrier") -> Path:
    """A results file solving the episodes `solved` (indices), evaluated with `--perturb perturb`."""
    episodes = tuple(Episode(seed=EVAL_SEED_START + k, instruction="lift", success_once=k in solved,
                             success_at_end=False, length=9, success_original_once=k in solved,
                             first_steps={"success": 4} if k in solved else {}) for k in range(n))
    config = {} if perturb is None else {"perturb": perturb}
    save_results(EvalResults(task=task, num_agents=2, method=method, method_label=METHODS[method].label,
                             preset="cpu", encoder="e", checkpoint=f"runs/{method}", config=config, commit="c",
                             instruction_split="heldout", parameters=Parameters(1, 0), episodes=episodes), path)
    return path


def test_curves_start_from_the_clean_run_and_pair_every_point_with_it(tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    r = tmp_path / "r"
    _run(r / "clsdp.json", "clsdp", set(range(9)))
    _run(r / "clsdp_k20.json", "clsdp", set(range(6)), "camera_black:agent=1,start=30,steps=20")
    _run(r / "clsdp_k40.json", "clsdp", {0, 1, 9}, "camera_black:agent=1,start=30,steps=40")
    _run(r / "dp.json", "dp", set(range(8)))
    _run(r / "dp_k40.json", "dp", set(range(2)), "camera_black:agent=1,start=30,steps=40")
    _run(r / "dp_d2.json", "dp", set(range(8)), "action_delay:agent=0,steps=2")
    out = tmp_path / "robust"
    robustness_command(["--results", str(r), "--out", str(out)])
    assert "3 curves" in capsys.readouterr().out
    data = json.loads(out.with_suffix(".json").read_text())
    curves = {(c["method"], c["fault"]): c["points"] for c in data["curves"]}
    assert set(curves) == {("clsdp", "camera_black:agent=1,start=30"), ("dp", "camera_black:agent=1,start=30"),
                           ("dp", "action_delay:agent=0")}
    black = curves["clsdp", "camera_black:agent=1,start=30"]
    assert [(p["steps"], p["cell"]["successes"]) for p in black] == [(0, 9), (20, 6), (40, 3)]
    assert (black[2]["only_clean"], black[2]["only_perturbed"]) == (7, 1)  # seeds 2-8 lost, seed 9 gained
    assert black[2]["p_value"] == pytest.approx(0.0703125)  # exact McNemar, 1 of 8 discordant
    markdown = out.with_suffix(".md").read_text()
    assert "## camera_black:agent=1,start=30" in markdown and "| method | K = 0 | K = 20 | K = 40 |" in markdown
    assert "| DP | 80 % (8/10, 49-94) | - | 20 % (2/10, 6-51); 6/0, p = 0.031 |" in markdown  # DP has no K = 20 run
    assert out.with_suffix(".png").read_bytes()[:4] == b"\x89PNG"
    before = markdown
    robustness_command(["--results", str(r), "--out", str(out)])
    assert out.with_suffix(".md").read_text() == before  # deterministic


@pytest.mark.parametrize(("files", "says"), [
    ([("a.json", "clsdp", None, "LiftBarrier"), ("b.json", "clsdp", "camera_black:agent=0,start=1,steps=2", "PlaceFood")],
     "a robustness report is one task"),
    ([("a.json", "clsdp", "camera_black:agent=0,start=1,steps=2", "LiftBarrier")], "no unperturbed one"),
    ([("a.json", "clsdp", None, "LiftBarrier"), ("b.json", "clsdp", None, "LiftBarrier")], "a second unperturbed run"),
    ([("a.json", "clsdp", None, "LiftBarrier")], "no results file was evaluated with --perturb"),
    ([("a.json", "clsdp", None, "LiftBarrier"), ("b.json", "clsdp", "camera_black:agent=0,steps=x", "LiftBarrier")],
     "b.json: config.perturb"),
])
def test_bad_sets_of_files_are_refused_naming_the_file(files, says, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    for name, method, perturb, task in files:
        _run(tmp_path / "r" / name, method, {0}, perturb, task=task)
    out = tmp_path / "robust"
    with pytest.raises(SystemExit):
        robustness_command(["--results", str(tmp_path / "r"), "--out", str(out)])
    assert says in capsys.readouterr().err
    assert not out.with_suffix(".md").exists()
