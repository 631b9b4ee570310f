"""`clsdp bench latency` and `clsdp bench train` at tiny sizes: the expected keys and definitions."""

import json

import pytest

from clsdp.bench.latency import run_latency
from clsdp.config import ExperimentConfig


def test_latency_bench_reports_both_methods_per_agent_count(tiny_cfg: ExperimentConfig) -> None:
    out = run_latency(agents=(2, 3), sampler="ddim", steps=2, repeats=1, warmup=0, config=tiny_cfg)
    assert {"definitions", "rows", "per_agent_ratio_N3_over_N2", "sampler", "steps"} <= set(out)
    assert {(r["method"], r["agents"]) for r in out["rows"]} == {("clsdp", 2), ("clsdp", 3), ("dp", 2), ("dp", 3)}
    for row in out["rows"]:
        assert row["per_chunk_ms"] > 0 and row["per_agent_ms"] == row["per_chunk_ms"]
        team = row["per_chunk_ms"] * (row["agents"] if row["method"] == "clsdp" else 1)
        assert row["team_compute_ms"] == pytest.approx(team)
    params = {(r["method"], r["agents"]): r["deployed_parameters_per_policy"] for r in out["rows"]}
    assert params[("clsdp", 2)] == params[("clsdp", 3)]  # one agent's policy does not grow with N
    assert params[("dp", 3)] > params[("dp", 2)]  # one more camera encoder and a wider joint action
    assert set(out["per_agent_ratio_N3_over_N2"]) == {"clsdp", "dp"}


def test_bench_train_prints_json(capsys: pytest.CaptureFixture[str]) -> None:
    from clsdp.bench.commands import train_command as run

    run(["--batch-size", "2", "--train-steps", "1", "--warmup-steps", "0", "--ddim-steps", "2", "--repeats", "1", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["train_samples_per_s"] > 0 and out["ddim2_ms_per_chunk"] > 0
