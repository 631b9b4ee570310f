"""`clsdp bench step-costs`: ratios to the right baseline, a file the benchmark's cost model reads back,
clear refusals."""

import json
from pathlib import Path

import pytest

from clsdp.benchmark.cost import StepCosts, step_costs
from clsdp.config import ExperimentConfig
from clsdp.methods import METHODS, get_method
from clsdp.provenance import git_commit
from clsdp.speed import step_costs as step_costs_module
from clsdp.speed.commands import step_costs_command
from clsdp.speed.step_costs import PRIOR_VIEW, SCHEMA, measure_step_costs, timeable


def test_ratios_are_to_each_methods_own_baseline_and_the_cost_model_reads_them(
        tiny_cfg: ExperimentConfig, tmp_path: Path) -> None:
    out = measure_step_costs(("dense_2d", "gaudp_lite_local"), "dp", "wo_cls", rounds=2, steps=1, warmup=0,
                             samples=8, config=tiny_cfg, prior_frames=4)
    assert out["schema"] == SCHEMA
    seconds = out["measured"]["seconds_per_step"]
    assert set(seconds) == {"dp", "wo_cls", "dense_2d", "gaudp_lite_local", PRIOR_VIEW}
    assert all(len(v) == 2 and min(v) > 0 for v in seconds.values())
    assert set(out["train_step_ratio"]) == {"dense_2d", "gaudp_lite_local"}  # baselines are not listed
    per_round = sorted(s / b for s, b in zip(seconds["gaudp_lite_local"], seconds["wo_cls"], strict=True))
    assert out["train_step_ratio"]["gaudp_lite_local"] == pytest.approx(sum(per_round) / 2, abs=0.01)
    path = tmp_path / "step_costs.json"
    path.write_text(json.dumps(out))
    prior_rounds = sorted(s / b for s, b in zip(seconds[PRIOR_VIEW], seconds["wo_cls"], strict=True))
    assert out["shifted_prior_view_ratio"] == pytest.approx(sum(prior_rounds) / 2, rel=0.01)
    assert step_costs.__wrapped__(path) == StepCosts(out["train_step_ratio"], out["shifted_prior_view_ratio"])


def test_the_command_writes_its_provenance_beside_ratios_the_cost_model_reads(
        tiny_cfg: ExperimentConfig, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = step_costs_module.measure_step_costs
    monkeypatch.setattr(step_costs_module, "measure_step_costs",
                        lambda *args, **kwargs: real(*args, **kwargs, samples=8, config=tiny_cfg))
    path = tmp_path / "benchmarks" / "step_costs.json"
    step_costs_command(["--methods", "dense_2d", "--rounds", "1", "--steps", "1", "--warmup", "0",
                        "--prior-frames", "4", "--out", str(path)])
    written = json.loads(path.read_text())
    assert written["commit"] == git_commit() and written["date"] and written["cpu"]
    assert written["config"]["methods"] == ["dense_2d"] and written["config"]["out"] == str(path)
    assert step_costs.__wrapped__(path) == StepCosts(written["train_step_ratio"], written["shifted_prior_view_ratio"])


def test_a_step_costs_file_without_a_measured_prior_view_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "step_costs.json"
    path.write_text(json.dumps({"schema": SCHEMA, "train_step_ratio": {"dp3": 1.5}, "shifted_prior_view_ratio": 0}))
    with pytest.raises(ValueError, match="step_costs.json: shifted_prior_view_ratio must be a number > 0"):
        step_costs.__wrapped__(path)
    path.write_text(json.dumps({"schema": SCHEMA, "train_step_ratio": {"dp3": 1.5}}))
    with pytest.raises(ValueError, match="step_costs.json: shifted_prior_view_ratio must be a number > 0"):
        step_costs.__wrapped__(path)


def test_all_times_every_method_trained_from_scratch_and_refuses_the_others(tiny_cfg: ExperimentConfig) -> None:
    assert not timeable(get_method("clsdp"))  # its action-expert is built from a trained contextualizer
    assert not timeable(get_method("state_dp"))  # a diagnostic
    assert {"dp", "large_dp", "dense_3d", "dp3_xyzrgb", "gaudp_lite_global"} <= {
        m for m in METHODS if timeable(get_method(m))}
    with pytest.raises(ValueError, match="'clsdp' cannot be timed alone"):
        measure_step_costs(("clsdp",), "dp", "wo_cls", rounds=1, steps=1, warmup=0, config=tiny_cfg)


def test_the_command_names_an_unknown_method() -> None:
    with pytest.raises(SystemExit) as exit_info:  # one line, not a traceback
        step_costs_command(["--methods", "dp4"])
    message = str(exit_info.value.code)
    assert message.startswith("clsdp bench step-costs: ") and "unknown method 'dp4'" in message and "\n" not in message
