"""Results files (round trip, validation) and `clsdp report`: determinism, cell values, bad input."""

import copy
import json
from pathlib import Path

import pytest

from clsdp.evaluation.commands import report_command as run
from clsdp.evaluation.report import REFERENCE_METHOD, method_order
from clsdp.evaluation.results import (
    SCHEMA,
    EvalResults,
    ResultsFileError,
    load_results,
    load_results_files,
    save_results,
)
from clsdp.methods import METHODS
from clsdp.seeds import EVAL_SEED_START, VAL_SEED_START

OFFLINE = "offline-minilm-l6(frozen)+scratch-resnet18gn-w16(trained)"


def _results(task: str, method: str, successes: int, n: int, num_agents: int = 2, training_only: int = 0) -> dict:
    labels = {"clsdp": "CLS-DP (ours)", "dp": "DP"}
    return {
        "schema": SCHEMA, "task": task, "num_agents": num_agents, "method": method,
        "method_label": labels.get(method, method), "preset": "cpu", "encoder": OFFLINE,
        "checkpoint": f"runs/{method}/{task}", "commit": "abc1234",
        "config": {"horizon": 16, "command": f"clsdp eval --task {task} --method {method}"},
        "dataset_fingerprint": "f" * 16, "trained_config": {"stage2": {"seed": 0}}, "trained_task": task,
        "instruction_split": "heldout", "seed_split": "eval",
        "parameters": {"deployment": 2_000_000, "training_only": training_only},
        "episodes": [{"seed": EVAL_SEED_START + i, "instruction": "lift the barrier together",
                      "success_once": i < successes, "success_at_end": i < successes - 1, "length": 100 + i,
                      "success_original_once": i < successes + 1,
                      "first_steps": {"both_reached": 10 + i, **({"success": 50 + i} if i < successes else {})}}
                     for i in range(n)],
    }


def _write(path: Path, data: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))
    return path


@pytest.fixture
def results_dir(tmp_path: Path) -> Path:
    root = tmp_path / "runs"
    _write(root / "clsdp" / "LiftBarrier.json", _results("LiftBarrier", "clsdp", 5, 10, training_only=500_000))
    _write(root / "dp" / "LiftBarrier.json", _results("LiftBarrier", "dp", 0, 10))
    _write(root / "dp" / "train_config.json", {"lr": 1e-4})  # not a results file: skipped
    return root


def test_save_and_load_round_trip(tmp_path: Path) -> None:
    results = EvalResults.from_dict(_results("TakePhoto", "dp", 3, 4, num_agents=4))
    save_results(results, tmp_path / "r.json")
    assert load_results(tmp_path / "r.json") == results
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]  # no temp file left behind


def test_the_trained_config_is_optional_and_round_trips(tmp_path: Path) -> None:
    """Files written before results recorded the training config load with None; a recorded one
    comes back as written; another type is refused, naming the file and the field."""
    data = _results("LiftBarrier", "clsdp", 1, 2)
    del data["trained_config"]
    assert load_results(_write(tmp_path / "old.json", data)).trained_config is None
    assert load_results(_write(tmp_path / "null.json", {**data, "trained_config": None})).trained_config is None
    trained = {"method": "clsdp", "action_expert": {"latent_image_shift": 4}}
    results = EvalResults.from_dict({**data, "trained_config": trained})
    save_results(results, tmp_path / "new.json")
    assert load_results(tmp_path / "new.json").trained_config == trained
    with pytest.raises(ResultsFileError, match=r"bad\.json: trained_config: expected dict, got str"):
        load_results(_write(tmp_path / "bad.json", {**data, "trained_config": "cpu"}))


def test_report_is_deterministic_and_has_the_right_cells(results_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "docs" / "report"
    argv = ["--results", str(results_dir), "--out", str(out)]
    run(argv)
    first = {s: out.with_name(out.name + s).read_bytes() for s in (".md", ".json")}
    run(argv)
    assert {s: out.with_name(out.name + s).read_bytes() for s in (".md", ".json")} == first
    assert out.with_name("report.png").read_bytes().startswith(b"\x89PNG")

    md = first[".md"].decode()
    # 5/10: Wilson 95% [23.66, 76.34]; 0/10: [0, 27.75]. Other tasks have no results.
    assert "| CLS-DP (ours) | 50.0 [23.7, 76.3] | – | – | – | – | – | 50.0 (1/6 tasks) |" in md
    assert "| DP | 0.0 [0.0, 27.8] | – |" in md
    assert md.index("| CLS-DP (ours) |") < md.index("| DP |")
    # Table III, 2 agents: 50% / 2.0M = 25; +K counts 0.5M training-only parameters: 50 / 2.5 = 20.
    assert "| CLS-DP (ours) | 50.0 (1/3 tasks) | 2.00 | 25.000 | – | – | – | – | – | – |" in md
    assert "| CLS-DP (ours) +K | 50.0 (1/3 tasks) | 2.50 | 20.000 |" in md
    assert "| DP +K |" not in md
    assert "**Not comparable to the paper:**" in md and OFFLINE in md
    assert f"Seeds: {EVAL_SEED_START}–{EVAL_SEED_START + 9}." in md and "Episodes per cell: 10." in md
    assert "train_config.json" not in md

    report = json.loads(first[".json"])
    cell = report["table_ii"][0]["cells"]["LiftBarrier"]
    assert (cell["successes"], cell["episodes"]) == (5, 10)
    assert cell["wilson95_low"] == pytest.approx(23.66, abs=0.01)
    assert cell["wilson95_high"] == pytest.approx(76.34, abs=0.01)


def test_paired_section_sets_clsdp_against_each_method_on_shared_seeds(results_dir: Path, tmp_path: Path) -> None:
    _write(results_dir / "large_dp" / "LiftBarrier.json", _results("LiftBarrier", "large_dp", 6, 10))
    other_seeds = _results("LiftBarrier", "wo_cls", 5, 10)
    other_seeds["episodes"] = [dict(e, seed=e["seed"] + 100) for e in other_seeds["episodes"]]
    _write(results_dir / "wo_cls" / "LiftBarrier.json", other_seeds)
    out = tmp_path / "paired"
    run(["--results", str(results_dir), "--out", str(out)])
    md = out.with_name("paired.md").read_text()
    section = md[md.index("seed by seed"):md.index("## Progress")]
    # CLS-DP solves seeds 0-4, DP none: 5 only CLS-DP, p = 2 / 2**5; LargeDP solves 0-5: 0 against 1, p = 1.
    # Holm over the two pairs: 2 x 0.0625, and max(that, 1 x 1).
    assert "| LiftBarrier | DP | 50.0 | 0.0 | 5 | 0 | 0.062 | 0.12 | no significant difference |" in section
    assert "| LiftBarrier | large_dp | 50.0 | 60.0 | 0 | 1 | 1 | 1 | no significant difference |" in section
    assert "wo_cls" not in section  # other seeds: not paired
    assert ("Over 2 pairs, with Holm's correction: ahead in 0, behind in 0, no significant difference in 2. "
            "Per pair at p < 0.05, uncorrected: ahead in 0, behind in 0, no significant difference in 2.") in section
    assert md.index("## Table III") < md.index("## CLS-DP (ours) against each method") < md.index("## Progress")
    paired = json.loads(out.with_name("paired.json").read_text())["paired"]
    assert paired[0] == {"task": "LiftBarrier", "reference": "clsdp", "method_label": "DP", "reference_percent": 50.0,
                         "method_percent": 0.0, "only_reference": 5, "only_method": 0, "both": 0,
                         "p_value": pytest.approx(0.0625), "p_holm": pytest.approx(0.125),
                         "verdict": "no significant difference", "verdict_uncorrected": "no significant difference"}


def test_paired_verdicts_need_p_below_the_threshold(tmp_path: Path) -> None:
    root = tmp_path / "runs"
    _write(root / "clsdp.json", _results("LiftBarrier", "clsdp", 0, 10))
    _write(root / "dp.json", _results("LiftBarrier", "dp", 10, 10))
    _write(root / "large_dp.json", _results("LiftBarrier", "large_dp", 0, 10))
    out = tmp_path / "verdicts"
    run(["--results", str(root), "--out", str(out)])
    md = out.with_name("verdicts.md").read_text()
    assert "| LiftBarrier | DP | 0.0 | 100.0 | 0 | 10 | 0.002 | 0.0039 | behind |" in md
    assert "with Holm's correction: ahead in 0, behind in 1, no significant difference in 1." in md
    flipped = tmp_path / "flipped"
    _write(flipped / "clsdp.json", _results("LiftBarrier", "clsdp", 10, 10))
    _write(flipped / "dp.json", _results("LiftBarrier", "dp", 0, 10))
    run(["--results", str(flipped), "--out", str(out)])
    flipped_md = out.with_name("verdicts.md").read_text()
    assert "| 10 | 0 | 0.002 | 0.002 | ahead |" in flipped_md  # one pair: Holm leaves its p as it is
    assert "over the 1 pair:" in flipped_md and "Over 1 pair, with Holm's correction: ahead in 1," in flipped_md


def test_holm_correction_can_take_back_a_per_pair_verdict(tmp_path: Path) -> None:
    root = tmp_path / "runs"
    _write(root / "clsdp.json", _results("LiftBarrier", "clsdp", 6, 10))
    _write(root / "dp.json", _results("LiftBarrier", "dp", 0, 10))  # 6 seeds only CLS-DP's: p = 2 / 2**6
    _write(root / "large_dp.json", _results("LiftBarrier", "large_dp", 6, 10))  # the same seeds: p = 1
    out = tmp_path / "holm"
    run(["--results", str(root), "--out", str(out)])
    assert "| LiftBarrier | DP | 60.0 | 0.0 | 6 | 0 | 0.031 | 0.062 | no significant difference |" in (
        out.with_name("holm.md").read_text())
    dp = json.loads(out.with_name("holm.json").read_text())["paired"][0]
    assert (dp["verdict"], dp["verdict_uncorrected"]) == ("no significant difference", "ahead")


def test_exactly_one_method_is_the_reference() -> None:
    assert [name for name, spec in METHODS.items() if spec.reference] == [REFERENCE_METHOD] == ["clsdp"]


def test_no_paired_section_without_clsdp(tmp_path: Path) -> None:
    root = tmp_path / "runs"
    _write(root / "dp.json", _results("LiftBarrier", "dp", 3, 10))
    _write(root / "large_dp.json", _results("LiftBarrier", "large_dp", 4, 10))
    out = tmp_path / "none"
    run(["--results", str(root), "--out", str(out)])
    assert "seed by seed" not in out.with_name("none.md").read_text()
    assert "paired" not in json.loads(out.with_name("none.json").read_text())


def test_success_at_end_key(results_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "end"
    run(["--results", str(results_dir), "--out", str(out), "--key", "success_at_end"])
    cell = json.loads(out.with_name("end.json").read_text())["table_ii"][0]["cells"]["LiftBarrier"]
    assert cell["successes"] == 4


def test_method_order() -> None:
    got = method_order(["zeta", "dp", "clsdp", "alpha", "large_dp", "dp"])
    assert got == ["clsdp", "dp", "large_dp", "alpha", "zeta"]


def _break(data: dict, how: str) -> dict:
    data = copy.deepcopy(data)
    if how == "missing field":
        del data["encoder"]
    elif how == "wrong type":
        data["episodes"][2]["success_once"] = "yes"
    elif how == "empty episodes":
        data["episodes"] = []
    elif how == "unknown task":
        data["task"] = "JuggleCubes"
    return data


@pytest.mark.parametrize(("how", "names"), [("missing field", "'encoder'"),
                                            ("wrong type", "episodes[2].success_once"),
                                            ("empty episodes", "episodes"),
                                            ("unknown task", "JuggleCubes")])
def test_bad_input_exits_2_naming_file_and_field(results_dir: Path, tmp_path: Path, how: str, names: str,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    bad = _write(results_dir / "bad.json", _break(_results("PlaceFood", "clsdp", 1, 3), how))
    out = tmp_path / "out" / "report"
    with pytest.raises(SystemExit) as exit_info:
        run(["--results", str(results_dir), "--out", str(out)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bad) in err and names in err
    assert not (tmp_path / "out").exists()


def test_duplicate_task_method_is_an_error(results_dir: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    again = _write(tmp_path / "again.json", _results("LiftBarrier", "dp", 3, 10))
    with pytest.raises(SystemExit) as exit_info:
        run(["--results", str(results_dir), str(again), "--out", str(tmp_path / "report")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "second result for (LiftBarrier, dp)" in err and "again.json" in err
    assert not list(tmp_path.glob("report*"))


def test_loader_validates_consistency(tmp_path: Path) -> None:
    wrong_agents = _write(tmp_path / "a.json", _results("TakePhoto", "dp", 1, 2, num_agents=2))
    with pytest.raises(ResultsFileError, match=r"a\.json: num_agents: TakePhoto has 4 agents"):
        load_results(wrong_agents)
    data = _results("LiftBarrier", "dp", 1, 2)
    data["episodes"][1]["seed"] = data["episodes"][0]["seed"]
    with pytest.raises(ResultsFileError, match="appears more than once"):
        load_results(_write(tmp_path / "b.json", data))
    data = _results("LiftBarrier", "dp", 1, 2)
    data["episodes"][0]["success_once"] = False  # success at the end implies success once
    data["episodes"][0]["success_at_end"] = True
    with pytest.raises(ResultsFileError, match=r"episodes\[0\]: success_at_end"):
        load_results(_write(tmp_path / "c.json", data))
    _write(tmp_path / "d" / "x.json", {**_results("LiftBarrier", "dp", 1, 2), "schema": "clsdp.eval/3"})
    with pytest.raises(ResultsFileError, match="unsupported version"):
        load_results_files([tmp_path / "d"])
    other = _write(tmp_path / "e.json", {"lr": 1})
    with pytest.raises(ResultsFileError, match="not a results file"):
        load_results_files([other])


def test_version_1_files_load_with_the_new_fields_empty(tmp_path: Path) -> None:
    data = _results("LiftBarrier", "dp", 1, 2)
    data["schema"] = "clsdp.eval/1"
    del data["seed_split"]
    for episode in data["episodes"]:
        del episode["success_original_once"], episode["first_steps"]
    results = load_results(_write(tmp_path / "v1.json", data))
    assert results.schema == SCHEMA and results.seed_split == "eval"
    assert all(e.success_original_once is None and e.first_steps == {} for e in results.episodes)


def test_first_steps_are_validated(tmp_path: Path) -> None:
    data = _results("LiftBarrier", "dp", 1, 2)
    data["episodes"][0]["first_steps"]["success"] = 1000  # past the episode's length
    with pytest.raises(ResultsFileError, match=r"episodes\[0\]\.first_steps\.success: must be a step"):
        load_results(_write(tmp_path / "a.json", data))
    data = _results("LiftBarrier", "dp", 1, 2)
    del data["episodes"][0]["first_steps"]["success"]
    with pytest.raises(ResultsFileError, match="success_once disagrees"):
        load_results(_write(tmp_path / "b.json", data))


def test_report_refuses_training_seed_results(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = _results("LiftBarrier", "dp", 1, 2)
    episodes = [{**e, "seed": e["seed"] - EVAL_SEED_START} for e in data["episodes"]]
    _write(tmp_path / "r" / "a.json", {**data, "seed_split": "demo", "episodes": episodes})
    with pytest.raises(SystemExit):
        run(["--results", str(tmp_path / "r"), "--out", str(tmp_path / "out")])
    assert "evaluated on the demo (training) seeds" in capsys.readouterr().err
    assert not (tmp_path / "out.md").exists()


def test_an_episode_seed_outside_the_files_split_is_refused_on_load(tmp_path: Path) -> None:
    """A held-out file with a seed from the demo range (a training scene) is not held out."""
    data = _results("LiftBarrier", "dp", 1, 3)
    data["episodes"][2]["seed"] = 17
    with pytest.raises(ResultsFileError, match=r"episodes\[2\]\.seed: 17 is a demo seed, but the file's seed_split is 'eval'"):
        load_results(_write(tmp_path / "a.json", data))


def test_a_file_whose_policies_were_trained_on_another_task_is_refused(tmp_path: Path,
                                                                         capsys: pytest.CaptureFixture[str]) -> None:
    """A PlaceFood team's results filed under LiftBarrier (both have two arms) name both tasks."""
    data = _results("LiftBarrier", "dp", 1, 3)
    assert load_results(_write(tmp_path / "ok.json", {**data, "trained_task": "LiftBarrier"})).trained_task == "LiftBarrier"
    _write(tmp_path / "r" / "a.json", {**data, "trained_task": "PlaceFood"})
    with pytest.raises(SystemExit):
        run(["--results", str(tmp_path / "r"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert "trained_task: the policies were trained on 'PlaceFood' demos, but the file's task is 'LiftBarrier'" in err
    assert not (tmp_path / "out.md").exists()


def test_report_refuses_an_unknown_method(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _write(tmp_path / "r" / "a.json", _results("LiftBarrier", "my_dp", 1, 2))
    with pytest.raises(SystemExit):
        run(["--results", str(tmp_path / "r"), "--out", str(tmp_path / "out")])
    assert "method 'my_dp' is not a registered method" in capsys.readouterr().err
    assert not (tmp_path / "out.md").exists()


def _on_validation_seeds(data: dict) -> dict:
    episodes = [{**e, "seed": e["seed"] - EVAL_SEED_START + VAL_SEED_START} for e in data["episodes"]]
    return {**data, "seed_split": "val", "episodes": episodes}


def test_a_report_of_validation_seed_results_says_so_and_refuses_mixing_splits(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _write(tmp_path / "r" / "a.json", _on_validation_seeds(_results("LiftBarrier", "dp", 1, 2)))
    run(["--results", str(tmp_path / "r"), "--out", str(tmp_path / "out")])
    md = (tmp_path / "out.md").read_text()
    assert f"Seeds: {VAL_SEED_START}–{VAL_SEED_START + 1}. Validation seeds (recipe choices)" in md

    _write(tmp_path / "r" / "b.json", _results("LiftBarrier", "clsdp", 1, 2))
    with pytest.raises(SystemExit):
        run(["--results", str(tmp_path / "r"), "--out", str(tmp_path / "mixed")])
    assert "b.json: evaluated on the eval seeds, " in capsys.readouterr().err
    assert not (tmp_path / "mixed.md").exists()


def test_report_refuses_latent_analysis_results(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = _results("LiftBarrier", "clsdp", 1, 2)
    _write(tmp_path / "r" / "a.json", {**data, "config": {**data["config"], "latent_from": "zero"}})
    with pytest.raises(SystemExit):
        run(["--results", str(tmp_path / "r"), "--out", str(tmp_path / "out")])
    assert "a.json: deployed with latent_from='zero', an analysis" in capsys.readouterr().err
    assert not (tmp_path / "out.md").exists()


def test_report_refuses_perturbed_results(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = _results("LiftBarrier", "clsdp", 1, 2)
    fault = "camera_black:agent=1,start=60,steps=40"
    _write(tmp_path / "r" / "a.json", {**data, "config": {**data["config"], "perturb": fault}})
    with pytest.raises(SystemExit):
        run(["--results", str(tmp_path / "r"), "--out", str(tmp_path / "out")])
    assert f"a.json: evaluated with --perturb {fault!r}, a robustness analysis" in capsys.readouterr().err
    assert not (tmp_path / "out.md").exists()


def test_report_has_the_original_check_and_progress(results_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    run(["--results", str(results_dir), "--out", str(out)])
    data = json.loads(out.with_name("report.json").read_text())
    original = {row["method"]: row["cells"]["LiftBarrier"]["successes"] for row in data["table_ii_original"]}
    assert original == {"clsdp": 6, "dp": 1}  # success_original_once holds for one episode more
    progress = {p["method_label"]: {c["name"]: (c["reached"], c["median_first_step"]) for c in p["conditions"]}
                for p in data["progress"]}
    assert progress["CLS-DP (ours)"]["success"] == (5, 52.0)  # first steps 50..54
    assert progress["DP"]["both_reached"] == (10, 14.5)  # first steps 10..19
    assert "success" not in progress["DP"]
    md = out.with_name("report.md").read_text()
    assert "RoboFactory's original success checks" in md and "## Progress" in md
    assert "| LiftBarrier | DP | both_reached | 10/10 | 14 | 0 |" in md  # none met at reset (first steps 10..19)


def test_attention_results_add_their_section_only_when_given(results_dir: Path, tmp_path: Path) -> None:
    attention = tmp_path / "attention.json"
    attention.write_text(json.dumps({"schema": "clsdp.attention/2", "task": "LiftBarrier", "method_label": "CLS-DP (ours)",
                                     "seeds": 2, "instructions": 3, "delta": 0.2, "delta_per_token": 0.01, "agents": [
                                         {"text_mass": 0.6, "image_mass": 0.4}, {"text_mass": 0.6, "image_mass": 0.4}]}))
    plain, with_attention = tmp_path / "plain", tmp_path / "with"
    run(["--results", str(results_dir), "--out", str(plain)])
    run(["--results", str(results_dir), "--out", str(with_attention), "--attention", str(attention)])
    assert "## Text vs image attention" not in plain.with_suffix(".md").read_text()
    text = with_attention.with_suffix(".md").read_text()
    assert "| LiftBarrier | CLS-DP (ours) | 0.600 | 0.400 | +0.200 | +0.0100 | 2 x 3 |" in text and "--attention" in text
    assert json.loads(with_attention.with_suffix(".json").read_text())["attention"][0]["delta"] == 0.2
    attention.write_text("{}")
    with pytest.raises(SystemExit):
        run(["--results", str(results_dir), "--out", str(tmp_path / "bad"), "--attention", str(attention)])
    assert not (tmp_path / "bad.md").exists()


def test_a_stacking_cell_gets_its_handovers_and_other_tasks_none(tmp_path: Path) -> None:
    stacking = _results("TwoRobotsStackCube", "clsdp", 0, 3)
    for i, episode in enumerate(stacking["episodes"]):  # A placed at 100; B over the goal at 90, 130, never
        episode["length"] = 500
        episode["first_steps"] = {"cubeA_lifted": 40, "cubeA_placed": 100, **({"cubeB_over_goal": 90 + 40 * i}
                                                                            if i < 2 else {})}
    _write(tmp_path / "r" / "stack.json", stacking)
    _write(tmp_path / "r" / "lift.json", _results("LiftBarrier", "clsdp", 1, 3))
    run(["--results", str(tmp_path / "r"), "--out", str(tmp_path / "out")])
    text = (tmp_path / "out.md").read_text()
    assert "## Hand-overs" in text
    assert "| TwoRobotsStackCube | CLS-DP (ours) | cubeA -> cubeB | 3/3 | 1 | 1 (30) | 1 |" in text
    (row,) = json.loads((tmp_path / "out.json").read_text())["handovers"]
    assert row["task"] == "TwoRobotsStackCube" and row["handovers"][0]["median_delay"] == 30.0


def _without_provenance(data: dict) -> dict:
    """A file as the evaluations before the provenance rule wrote it: no command, fingerprint, trained
    config or task."""
    old = {k: v for k, v in data.items() if k not in ("dataset_fingerprint", "trained_config", "trained_task")}
    return {**old, "config": {k: v for k, v in data["config"].items() if k != "command"}}


def test_a_cell_without_its_provenance_is_refused_naming_the_file_and_what_it_lacks(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _write(tmp_path / "r" / "new.json", _results("LiftBarrier", "clsdp", 1, 3))
    _write(tmp_path / "r" / "old.json", _without_provenance(_results("LiftBarrier", "dp", 1, 3)))
    with pytest.raises(SystemExit):
        run(["--results", str(tmp_path / "r"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert f"{tmp_path / 'r' / 'old.json'}: no command, dataset_fingerprint, trained_config, trained_task, training_seed" in err
    assert "new.json" not in err and "--allow-incomplete" in err
    assert not (tmp_path / "out.md").exists()


def test_allow_incomplete_takes_the_old_cells_and_lists_them(tmp_path: Path) -> None:
    _write(tmp_path / "r" / "new.json", _results("LiftBarrier", "clsdp", 1, 3))
    old = _results("LiftBarrier", "dp", 1, 3)
    _write(tmp_path / "r" / "old.json", {**old, "commit": "unknown", "trained_config": {"stage2": {}}})
    run(["--results", str(tmp_path / "r"), "--out", str(tmp_path / "out"), "--allow-incomplete"])
    markdown = (tmp_path / "out.md").read_text()
    assert "--allow-incomplete" in markdown.splitlines()[2]  # the recorded command reproduces the report
    assert "## Cells without full provenance" in markdown
    assert f"| `{tmp_path / 'r' / 'old.json'}` | commit, training_seed |" in markdown
    data = json.loads((tmp_path / "out.json").read_text())
    assert data["incomplete_provenance"] == [{"file": str(tmp_path / "r" / "old.json"),
                                              "missing": ["commit", "training_seed"]}]
    assert [row["method"] for row in data["table_ii"]] == ["clsdp", "dp"]


def test_a_complete_report_has_no_provenance_section(results_dir: Path, tmp_path: Path) -> None:
    run(["--results", str(results_dir), "--out", str(tmp_path / "out")])
    assert "provenance" not in (tmp_path / "out.md").read_text().lower()
    assert "incomplete_provenance" not in json.loads((tmp_path / "out.json").read_text())


def _training(task: str, method: str, solved: set[int], seed: int, n: int = 10) -> dict:
    """One training (training seed `seed`) of a cell solving the episodes `solved` (indices)."""
    data = _results(task, method, 0, n)
    data["trained_config"] = {"stage2": {"seed": seed}}
    data["checkpoint"] = f"runs/{method}_seed{seed}/{task}"
    for i, episode in enumerate(data["episodes"]):
        episode.update(success_once=i in solved, success_at_end=i in solved, success_original_once=i in solved,
                       first_steps={"both_reached": 10, **({"success": 50} if i in solved else {})})
    return data


def test_a_cell_of_two_trainings_pools_them_and_pairs_training_with_training(tmp_path: Path) -> None:
    r = tmp_path / "r"
    _write(r / "seed0" / "clsdp.json", _training("LiftBarrier", "clsdp", set(range(8)), 0))
    _write(r / "seed1" / "clsdp.json", _training("LiftBarrier", "clsdp", set(range(6)), 1))
    _write(r / "seed0" / "dp.json", _training("LiftBarrier", "dp", {0, 1, 8}, 0))
    _write(r / "seed1" / "dp.json", _training("LiftBarrier", "dp", {0, 9}, 1))
    run(["--results", str(r), "--out", str(tmp_path / "out")])
    data = json.loads((tmp_path / "out.json").read_text())
    cell = next(row for row in data["table_ii"] if row["method"] == "clsdp")["cells"]["LiftBarrier"]
    assert (cell["successes"], cell["episodes"], cell["percent"]) == (14, 20, 70.0)  # the mean of 80 and 60
    assert [(t["training_seed"], t["successes"]) for t in cell["trainings"]] == [(0, 8), (1, 6)]
    (pair,) = data["paired"]
    # seed 0: only CLS-DP 2-7 (6), only DP 8 (1); seed 1: only CLS-DP 1-5 (5), only DP 9 (1)
    assert (pair["only_reference"], pair["only_method"], pair["trainings"]) == (11, 2, 2)
    assert pair["p_value"] == pytest.approx(0.0224609375)  # exact McNemar, 2 of 13 discordant
    md = (tmp_path / "out.md").read_text()
    assert "| CLS-DP (ours) | 70.0 [48.1, 85.5] (80 / 60) |" in md
    assert "- Episodes per training: 10; trainings per cell: 2." in md
    progress = next(p for p in data["progress"] if p["method_label"] == "CLS-DP (ours)")
    assert {c["name"]: c["episodes"] for c in progress["conditions"]}["success"] == 20  # both trainings' episodes


@pytest.mark.parametrize(("second", "says"), [
    (lambda: _training("LiftBarrier", "clsdp", {0}, 0), "a second result for (LiftBarrier, clsdp) with training seed 0"),
    (lambda: {**_training("LiftBarrier", "clsdp", {0}, 1), "episodes": _training("LiftBarrier", "clsdp", {0}, 1, n=8)["episodes"]},
     "evaluated on other seeds than"),
])
def test_two_files_of_one_training_or_trainings_on_other_seeds_are_refused(second, says: str, tmp_path: Path,
                                                                           capsys: pytest.CaptureFixture[str]) -> None:
    _write(tmp_path / "r" / "a.json", _training("LiftBarrier", "clsdp", {0}, 0))
    _write(tmp_path / "r" / "b.json", second())
    with pytest.raises(SystemExit):
        run(["--results", str(tmp_path / "r"), "--out", str(tmp_path / "out")])
    assert says in capsys.readouterr().err
    assert not (tmp_path / "out.md").exists()
