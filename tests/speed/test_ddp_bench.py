"""`clsdp bench ddp` at a tiny size: both settings timed on the same global batch, the DDP group really
formed, the speed-up the ratio of the medians, clear refusals, and the speed page's rows are the committed files."""

import json
from pathlib import Path

import pytest

from clsdp.config import ExperimentConfig
from clsdp.provenance import git_commit
from clsdp.speed import ddp as ddp_module
from clsdp.speed.commands import ddp_command
from clsdp.speed.ddp import DDPBenchArgs, bench_ddp

REPO = Path(__file__).resolve().parents[2]
SPEED_PAGE = REPO / "docs" / "usage" / "speed-benchmarks.md"
"""The `clsdp bench` page: its tables must be the committed measurements."""


def test_bench_ddp_times_one_process_and_a_real_gloo_group(
        tiny_cfg: ExperimentConfig, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = ddp_module.bench_ddp
    monkeypatch.setattr(ddp_module, "bench_ddp", lambda args: real(args, config=tiny_cfg))
    out = tmp_path / "bench" / "ddp.json"
    ddp_command(["--method", "dp", "--num-agents", "2", "--steps", "1", "--warmup", "0", "--rounds", "1",
                 "--out", str(out), "--json"])
    result = json.loads(out.read_text())
    seconds = result["median_step_s"]
    assert set(seconds) == {"one process", "DDP"} and all(s > 0 for s in seconds.values())
    assert result["speedup_ddp"] == round(seconds["one process"] / seconds["DDP"], 3)
    assert result["global_batch_size"] == tiny_cfg.stage2.batch_size == 16
    assert result["image_size"] == tiny_cfg.dims.image_size
    assert result["settings"]["DDP"] == "2 gloo processes x 1 torch thread, 8 samples each"
    assert result["commit"] == git_commit() and result["config"]["out"] == str(out)


def test_a_group_that_cannot_split_the_batch_is_refused(tiny_cfg: ExperimentConfig) -> None:
    with pytest.raises(ValueError, match="workers=1: DDP needs at least 2 processes"):
        bench_ddp(DDPBenchArgs(method="dp", workers=1), config=tiny_cfg)
    with pytest.raises(ValueError, match="batch of 16 does not split over 3 processes"):
        bench_ddp(DDPBenchArgs(method="dp", workers=3), config=tiny_cfg)
    with pytest.raises(SystemExit, match="clsdp bench ddp: workers=1"):
        ddp_command(["--workers", "1"])
@pytest.mark.parametrize("method", ["dp", "large_dp"])
def test_speed_page_ddp_row_is_the_committed_measurement(method: str) -> None:
    result = json.loads((REPO / "docs" / "results" / "bench_ddp" / f"{method}_4_agents.json").read_text())
    seconds = result["median_step_s"]
    row = (f"| {method}, {result['num_agents']} agents | {seconds['one process']:.3f} | {seconds['DDP']:.3f} | "
           f"{result['speedup_ddp']:.2f}x |")
    assert row in SPEED_PAGE.read_text(), f"{SPEED_PAGE.name}'s DDP row for {method} should read: {row}"
