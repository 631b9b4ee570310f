"""`clsdp report compare`: rows named by their deployment settings, conditions, paired seeds, bad input."""

import dataclasses
import json
from pathlib import Path

import pytest

from clsdp.evaluation.commands import comparison_command
from clsdp.evaluation.results import Episode, EvalResults, Parameters, load_results, save_results
from clsdp.methods import METHODS
from clsdp.seeds import EVAL_SEED_START


def _results(path: Path, solved: set[int], *, task: str = "LiftBarrier", latent_from: str | None = None,
             seeds: range = range(10)) -> Path:
    """A CLS-DP results file solving the episodes `solved` (indices); `latent_from` as `clsdp eval` records it."""
    episodes = tuple(Episode(seed=EVAL_SEED_START + k, instruction="lift", success_once=k in solved,
                             success_at_end=False, length=9, success_original_once=k in solved or k == 9,
                             first_steps={"lifted": 3, **({"success": 5} if k in solved else {})})
                     for k in seeds)
    config = {} if latent_from is None else {"latent_from": latent_from}
    save_results(EvalResults(task=task, num_agents=2, method="clsdp", method_label=METHODS["clsdp"].label,
                             preset="cpu", encoder="e", checkpoint="runs/clsdp", config=config, commit="c",
                             instruction_split="heldout", parameters=Parameters(1, 0), episodes=episodes), path)
    return path


def test_rows_conditions_and_pairs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    deployed = _results(tmp_path / "cell.json", {0, 1})
    zero = _results(tmp_path / "analysis" / "z0.json", {1, 2, 3, 4, 5, 6, 7, 8}, latent_from="zero")
    out = tmp_path / "cmp"
    comparison_command(["--results", str(zero), str(deployed), "--out", str(out)])
    assert "LiftBarrier: 2 runs" in capsys.readouterr().out
    data = json.loads(out.with_suffix(".json").read_text())
    first, second = data["rows"]  # the order given, not sorted by path
    assert first["name"] == "CLS-DP (ours), latent_from=zero" and second["name"] == "CLS-DP (ours)"
    assert (first["success"]["successes"], second["success"]["successes"]) == (8, 2)
    assert (first["original"]["successes"], second["original"]["successes"]) == (9, 3)
    (pair,) = data["pairs"]
    assert (pair["first"], pair["second"], pair["only_first"], pair["only_second"], pair["both"]) == (1, 2, 7, 1, 1)
    assert pair["p_value"] == pytest.approx(18 / 256)  # two-sided exact binomial, 7 of 8 discordant
    markdown = out.with_suffix(".md").read_text()
    assert "| lifted | 10/10 (3) | 10/10 (3) |" in markdown
    assert "| success | 8/10 (5) | 2/10 (5) |" in markdown
    none_solved = _results(tmp_path / "none.json", set())
    comparison_command(["--results", str(zero), str(none_solved), "--out", str(tmp_path / "cmp_none")])
    assert "| success | 8/10 (5) | - |" in (tmp_path / "cmp_none.md").read_text()  # absent: never held or not recorded
    assert "| #1 | #2 | 7 | 1 | 1 | 0.07 |" in markdown
    before = markdown
    comparison_command(["--results", str(zero), str(deployed), "--out", str(out)])
    assert out.with_suffix(".md").read_text() == before  # deterministic


def test_the_failed_episodes_and_the_conditions_met_at_reset_are_counted(tmp_path: Path) -> None:
    solved = _results(tmp_path / "a.json", {0, 1, 2})
    results = load_results(solved)
    at_reset = tuple(dataclasses.replace(e, first_steps={**e.first_steps, "lifted": 1}) if e.seed % 2 else e
                     for e in results.episodes)  # odd seeds: lifted from the first step
    save_results(dataclasses.replace(results, episodes=at_reset), solved)
    none = _results(tmp_path / "b.json", set())
    out = tmp_path / "cmp"
    comparison_command(["--results", str(solved), str(none), "--out", str(out)])
    markdown = out.with_suffix(".md").read_text()
    conditions, failed = markdown.split("## Conditions in the failed episodes")
    assert "| lifted | 10/10 (2; 5 from step 1) | 10/10 (3) |" in conditions
    assert "| failed episodes | 7 | 10 |" in failed
    assert "| lifted | 7/7 (1; 4 from step 1) | 10/10 (3) |" in failed  # failed: seeds 3..9, four of them odd
    assert "| success |" not in failed.split("## Pairs")[0]  # it held in no failed episode
    first = json.loads(out.with_suffix(".json").read_text())["rows"][0]
    assert first["failures"] == 7 and first["failed_conditions"][0]["from_first_step"] == 4


def test_two_files_of_one_method_and_settings_are_told_apart_by_folder(tmp_path: Path) -> None:
    new, old = _results(tmp_path / "benchmark" / "cell.json", {0}), _results(tmp_path / "archived" / "cell.json", set())
    out = tmp_path / "cmp"
    comparison_command(["--results", str(new), str(old), "--out", str(out)])
    names = [row["name"] for row in json.loads(out.with_suffix(".json").read_text())["rows"]]
    assert names == ["CLS-DP (ours) [benchmark]", "CLS-DP (ours) [archived]"]
    other = _results(tmp_path / "benchmark" / "other.json", set())
    comparison_command(["--results", str(new), str(other), "--out", str(out)])
    names = [row["name"] for row in json.loads(out.with_suffix(".json").read_text())["rows"]]
    assert names == ["CLS-DP (ours) [cell]", "CLS-DP (ours) [other]"]


@pytest.mark.parametrize(("other", "message"), [
    ({"task": "PlaceFood"}, "task 'PlaceFood'"),
    ({"seeds": range(1, 11)}, "other seeds than"),
    ({"seeds": range(10, 20), "common": True}, "no seed in common"),
])
def test_files_that_cannot_be_compared(tmp_path: Path, capsys: pytest.CaptureFixture[str], other: dict,
                                       message: str) -> None:
    other = dict(other)
    common = ["--common-seeds"] if other.pop("common", False) else []
    a = _results(tmp_path / "a.json", {0})
    b = _results(tmp_path / "b.json", {0}, **other)
    with pytest.raises(SystemExit):
        comparison_command(["--results", str(a), str(b), "--out", str(tmp_path / "cmp"), *common])
    error = capsys.readouterr().err
    assert f"{b}:" in error and message in error
    assert not list(tmp_path.glob("cmp*"))


def test_one_file_or_the_same_file_twice_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a = _results(tmp_path / "a.json", {0})
    with pytest.raises(SystemExit):
        comparison_command(["--results", str(a), "--out", str(tmp_path / "cmp")])
    assert "two or more results files, found 1" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        comparison_command(["--results", str(a), str(a), "--out", str(tmp_path / "cmp")])
    assert "given twice" in capsys.readouterr().err


def test_common_seeds_compares_a_shorter_run_on_the_seeds_it_has(tmp_path: Path) -> None:
    """A 4-episode run beside a 10-episode one: 4 seeds compared, and the report says so."""
    cell = _results(tmp_path / "cell.json", {0, 1, 6, 7})
    variant = _results(tmp_path / "variant.json", {2, 3}, seeds=range(4), latent_from="mean")
    out = tmp_path / "cmp"
    comparison_command(["--results", str(cell), str(variant), "--out", str(out), "--common-seeds"])
    data = json.loads(out.with_suffix(".json").read_text())
    assert "--common-seeds" in data["command"]
    assert [r["success"]["successes"] for r in data["rows"]] == [2, 2]  # seeds 6 and 7 are not compared
    assert [r["success"]["episodes"] for r in data["rows"]] == [4, 4]
    assert [r["episodes_in_file"] for r in data["rows"]] == [10, 4]
    assert data["pairs"][0]["only_first"] == 2 and data["pairs"][0]["only_second"] == 2
    assert "Compared on the 4 seeds every file has (#1 has 10 episodes)." in out.with_suffix(".md").read_text()


def test_a_stacking_comparison_shows_its_handovers(tmp_path: Path) -> None:
    def stacking(path: Path, b_over_goal: int) -> Path:
        episodes = tuple(Episode(seed=EVAL_SEED_START + k, instruction="stack", success_once=False,
                                 success_at_end=False, length=500, success_original_once=False,
                                 first_steps={"cubeA_grasped": 30, "cubeA_lifted": 40, "cubeA_over_goal": 90,
                                              "cubeA_placed": 120, "cubeB_over_goal": b_over_goal})
                         for k in range(3))
        save_results(EvalResults(task="TwoRobotsStackCube", num_agents=2, method="clsdp",
                                 method_label=METHODS["clsdp"].label, preset="cpu", encoder="e", checkpoint="runs/clsdp",
                                 config={}, commit="c", instruction_split="heldout", parameters=Parameters(1, 0),
                                 episodes=episodes), path)
        return path

    out = tmp_path / "cmp"
    comparison_command(["--results", str(stacking(tmp_path / "a" / "x.json", 100)),
                        str(stacking(tmp_path / "b" / "x.json", 150)), "--out", str(out)])
    text = out.with_suffix(".md").read_text()
    assert "## Hand-overs" in text
    assert "| 1 | cubeA -> cubeB | 3/3 | 3 | 0 (–) | 0 |" in text  # B over the goal before A was placed
    assert "| 2 | cubeA -> cubeB | 3/3 | 0 | 3 (30) | 0 |" in text
    assert "| cubeB over the goal too early | 3 | 0 |" in text and "| cubeB not placed | 0 | 3 |" in text
    assert json.loads(out.with_suffix(".json").read_text())["rows"][1]["stops"]["cubeB not placed"] == 3
    lift = tmp_path / "lift"
    comparison_command(["--results", str(_results(tmp_path / "l1.json", {0})), str(_results(tmp_path / "l2.json", {1})),
                        "--out", str(lift)])
    assert "Hand-overs" not in lift.with_suffix(".md").read_text()  # not a turn-taking task


def test_arms_pooled_over_trainings(tmp_path: Path) -> None:
    """Two trainings of two arms, given training by training: summed discordant seeds, McNemar on the sums,
    wins per training."""
    base_0, lever_0 = _results(tmp_path / "b0.json", {0}), _results(tmp_path / "l0.json", {0, 1, 2, 3})
    base_1, lever_1 = _results(tmp_path / "b1.json", {0, 1, 5}), _results(tmp_path / "l1.json", {1, 2})
    out = tmp_path / "cmp"
    comparison_command(["--results", *map(str, (base_0, lever_0, base_1, lever_1)), "--out", str(out), "--arms", "2"])
    data = json.loads(out.with_suffix(".json").read_text())
    assert [a["successes"] for a in data["pooled"]["arms"]] == [[1, 3], [4, 2]]
    (pair,) = data["pooled"]["pairs"]
    # training 0: only the lever solves 1, 2, 3; training 1: only the base 0 and 5, only the lever 2
    assert (pair["only_first"], pair["only_second"], pair["first_wins"], pair["second_wins"]) == (2, 4, 1, 1)
    assert pair["p_value"] == pytest.approx(44 / 64)  # two-sided exact binomial, 2 of 6 discordant
    markdown = out.with_suffix(".md").read_text()
    assert "| 2 | CLS-DP (ours) [l0] | 6/20 (30.0 %) | 4/10, 2/10 |" in markdown
    assert "--arms 2" in markdown.splitlines()[2]
    with pytest.raises(SystemExit):
        comparison_command(["--results", *map(str, (base_0, lever_0, base_1)), "--out", str(tmp_path / "x"),
                            "--arms", "2"])
    assert not (tmp_path / "x.md").exists()
