"""`clsdp report seeds`: runs named by training seed, mean / sd / range, pairs of methods, bad input."""

import json
import re
from pathlib import Path

import pytest

from clsdp.evaluation.commands import seed_study_command
from clsdp.evaluation.results import Episode, EvalResults, Parameters, save_results
from clsdp.methods import METHODS
from clsdp.seeds import EVAL_SEED_START


def _run(folder: Path, method: str, training_seed: int | None, wins: int, n: int = 10, first_seed: int = 0) -> Path:
    """One training's results file, as `clsdp benchmark` writes it (config.benchmark.seed), or without it."""
    episodes = tuple(Episode(seed=EVAL_SEED_START + first_seed + k, instruction="lift", success_once=k < wins,
                             success_at_end=False, length=9, success_original_once=k <= wins,
                             first_steps={"success": 4} if k < wins else {}) for k in range(n))
    config = {} if training_seed is None else {"benchmark": {"name": "cpu", "seed": training_seed}}
    path = folder / f"LiftBarrier_{method}.json"
    save_results(EvalResults(task="LiftBarrier", num_agents=2, method=method, method_label=METHODS[method].label,
                             preset="cpu", encoder="e", checkpoint=f"runs/{method}_{training_seed}", config=config,
                             commit="c", instruction_split="heldout", parameters=Parameters(1, 0),
                             episodes=episodes), path)
    return path


def test_runs_means_and_pairs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for seed, (ours, plain) in zip((0, 2, 10), [(9, 5), (7, 8), (8, 5)], strict=True):
        folder = tmp_path / (f"cpu_seed{seed}" if seed else "cpu")
        _run(folder, "clsdp", seed, ours)
        _run(folder, "wo_cls", seed, plain)
    out = tmp_path / "study"
    seed_study_command(["--results", str(tmp_path / "cpu"), str(tmp_path / "cpu_seed10"), str(tmp_path / "cpu_seed2"),
                        "--out", str(out)])
    assert "6 runs in 2 cells" in capsys.readouterr().out
    study = json.loads(out.with_suffix(".json").read_text())
    clsdp, wo_cls = study["groups"]
    assert (clsdp["method"], [r["name"] for r in clsdp["runs"]]) == ("clsdp", ["seed 0", "seed 2", "seed 10"])
    assert [r["percent"] for r in clsdp["runs"]] == [90.0, 70.0, 80.0]
    assert clsdp["mean"] == pytest.approx(80.0) and clsdp["sd"] == pytest.approx(10.0)
    assert clsdp["original_mean"] == pytest.approx(90.0)  # one more episode each under RoboFactory's check
    assert wo_cls["mean"] == pytest.approx(60.0)
    # 9 run pairs against w/o CLS's 50, 80, 50: 90 beats all three, 80 beats two and ties one (half), 70 beats two.
    (pair,) = study["pairs"]
    assert (pair["first"], pair["second"], pair["run_pairs"]) == ("clsdp", "wo_cls", 9)
    assert pair["mean_difference"] == pytest.approx(20.0) and pair["first_wins"] == pytest.approx(7.5 / 9)
    markdown = out.with_suffix(".md").read_text()
    assert "| LiftBarrier | CLS-DP (ours) | 3 | 80.0 | 10.0 | 70-90 | 90.0 |" in markdown
    assert "| +20.0 | 83% | 9 |" in markdown
    before = markdown
    seed_study_command(["--results", str(tmp_path / "cpu"), str(tmp_path / "cpu_seed10"), str(tmp_path / "cpu_seed2"),
                        "--out", str(out)])
    assert out.with_suffix(".md").read_text() == before  # deterministic


def test_a_run_without_a_benchmark_seed_is_named_by_its_checkpoint(tmp_path: Path) -> None:
    _run(tmp_path / "a", "dp", None, 3)
    _run(tmp_path / "b", "dp", 0, 4)
    seed_study_command(["--results", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "s")])
    (group,) = json.loads((tmp_path / "s.json").read_text())["groups"]
    assert sorted(r["name"] for r in group["runs"]) == ["runs/dp_None", "seed 0"]


@pytest.mark.parametrize(("second", "match"), [
    (dict(training_seed=0, wins=2), r"b/LiftBarrier_clsdp.json: the same run \(seed 0\) as .*a/LiftBarrier_clsdp.json"),
    (dict(training_seed=1, wins=2, first_seed=5), r"b/LiftBarrier_clsdp.json: evaluated on other seeds than"),
])
def test_bad_input_names_the_file_and_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                     second: dict, match: str) -> None:
    _run(tmp_path / "a", "clsdp", 0, 3)
    _run(tmp_path / "b", "clsdp", **second)
    with pytest.raises(SystemExit) as info:
        seed_study_command(["--results", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "s")])
    assert info.value.code == 2
    error = capsys.readouterr().err
    assert error.startswith("clsdp report seeds: error: ") and error.count("\n") == 1
    assert re.search(match, error), error
    assert not list(tmp_path.glob("s.*"))
