"""`clsdp bench latency` and `clsdp bench train` at tiny sizes: the expected keys and definitions, windows
with every key a method's policy reads (point clouds, depth, cameras), no sampler for a non-diffusion method."""

import json

import pytest

from clsdp.config import ExperimentConfig
from clsdp.constants import AGENT_ID, OBS_CAMERA_POSE, OBS_DEPTH, OBS_GLOBAL_POINT_CLOUD, OBS_STATE, POINT_CLOUD_POINTS
from clsdp.methods import get_method
from clsdp.speed.latency import NOT_DIFFUSION, run_latency, synthetic_window, untrained_policy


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


@pytest.mark.parametrize("method", ["dense_2d", "dp3_xyz", "gaudp_lite_local", "gaudp_lite_shared"])
def test_latency_bench_times_every_key_a_policy_reads(tiny_cfg: ExperimentConfig, method: str) -> None:
    spec = get_method(method)
    out = run_latency(agents=(2,), sampler="ddim", steps=2, repeats=1, warmup=0, config=tiny_cfg, methods=(method,))
    (row,) = out["rows"]
    assert row["per_chunk_ms"] > 0
    assert row["sampler"] == ("ddim 2" if spec.samples_by_diffusion else NOT_DIFFUSION)
    assert row["team_compute_ms"] == pytest.approx(row["per_chunk_ms"] * (1 if spec.centralized else 2))


def test_synthetic_windows_are_laid_out_as_the_team_hands_them_over(tiny_cfg: ExperimentConfig) -> None:
    d = tiny_cfg.with_dims(num_agents=3).dims
    dp3 = untrained_policy(get_method("dp3_xyz"), tiny_cfg.with_dims(num_agents=3), "ddim", 2)
    window = synthetic_window(get_method("dp3_xyz"), dp3, d)
    assert set(window) == set(dp3.observation_keys)
    assert window[OBS_GLOBAL_POINT_CLOUD].shape == (1, d.history, POINT_CLOUD_POINTS, 6)
    assert window[OBS_STATE].shape == (1, d.history, 3, d.state_dim)
    spec = get_method("gaudp_lite_shared")
    shared = untrained_policy(spec, tiny_cfg.with_dims(num_agents=3), "ddim", 2)
    window = synthetic_window(spec, shared, d)
    assert window[OBS_DEPTH].shape == (1, d.history, 3, 1, d.image_size, d.image_size)
    assert window[OBS_CAMERA_POSE].shape == (1, d.history, 3, 4, 4) and window[AGENT_ID].shape == (1, d.history)
    spec = get_method("gaudp_lite_local")
    window = synthetic_window(spec, untrained_policy(spec, tiny_cfg.with_dims(num_agents=3), "ddim", 2), d)
    assert window[OBS_DEPTH].shape == (1, d.history, 1, d.image_size, d.image_size)  # its own camera only
    assert window[OBS_CAMERA_POSE].shape == (1, d.history, 4, 4) and AGENT_ID not in window


def test_bench_train_prints_json(capsys: pytest.CaptureFixture[str]) -> None:
    from clsdp.speed.commands import train_command as run

    run(["--batch-size", "2", "--train-steps", "1", "--warmup-steps", "0", "--ddim-steps", "2", "--repeats", "1", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["train_samples_per_s"] > 0 and out["ddim2_ms_per_chunk"] > 0
