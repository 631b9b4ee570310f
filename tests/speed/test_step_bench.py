"""`clsdp bench step`: the real training step on a store, today's package beside a baseline commit's."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from clsdp.cli import main
from clsdp.data.build import BuildConfig, build_dataset
from clsdp.speed.step import StepBenchArgs, StepBenchError, bench_step, export_tree, step_markdown
from clsdp.speed.step_worker import PHASES
from helpers.demo_files import write_demo_file

TINY = ("stage2.batch_size=4",)
"""A batch the 12-sample store holds."""


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("step_bench")
    out = root / "dataset.zarr"
    build_dataset(BuildConfig(demos=(write_demo_file(root / "demos"),), out=out, image_size=64, val_ratio=0.0))
    return out


def test_steps_today_and_a_baseline_side_by_side_by_phase(store: Path, tmp_path: Path) -> None:
    out = tmp_path / "step.json"
    main(["bench", "step", "--dataset", str(store), "--method", "wo_cls", "--override", *TINY, "--baseline", "HEAD",
          "--steps", "2", "--rounds", "2", "--out", str(out), "--json"])
    result = json.loads(out.read_text())
    current, baseline = result["sides"]["current"], result["sides"]["baseline"]
    assert current["package"] == "src/clsdp (this checkout)" and baseline["package"] == "HEAD:src/clsdp"
    assert "clsdp-baseline-" not in out.read_text() and str(Path(__file__).parents[2]) not in out.read_text()
    for side in (current, baseline):
        assert set(side["median_s"]) == set(PHASES) and side["timed_steps"] == 4  # 2 rounds of 2 steps
        assert side["batch_size"] == 4 and side["train_samples"] == 12 and side["image_size"] == 64
        assert side["step_s"] > 0 and side["samples_per_s"] == pytest.approx(4 / side["step_s"])
    assert result["speedup"]["step"] == pytest.approx(baseline["step_s"] / current["step_s"], rel=2e-3)
    assert len(result["baseline_commit"]) == 40 and result["date"] and result["cpu"]
    assert result["command"] is None or result["command"].startswith("clsdp bench step")
    table = out.with_suffix(".md").read_text()
    assert table == step_markdown(result)
    step_row = f"| step | {1000 * baseline['step_s']:.1f} | {1000 * current['step_s']:.1f} | {result['speedup']['step']:.2f}x |"
    assert step_row in table and result["baseline_commit"][:12] in table


def test_parallel_workers_step_each_block_together(store: Path) -> None:
    """Two workers (agents 0 and 1), as a task's trainings run side by side: both agents' steps are timed."""
    result = bench_step(StepBenchArgs(dataset=store, method="wo_cls", override=TINY, steps=2, rounds=1, parallel=2))
    assert result["parallel"] == 2 and result["sides"]["current"]["timed_steps"] == 4  # 1 round, 2 steps, 2 workers
    assert "agents 0-1 side by side" in step_markdown({**result, "date": "d", "cpu": "c"})
    with pytest.raises(StepBenchError, match="--parallel"):
        bench_step(StepBenchArgs(dataset=store, parallel=0))


def test_refuses_what_it_cannot_time(tmp_path: Path, store: Path) -> None:
    with pytest.raises(StepBenchError, match="--dataset .*no such folder"):
        bench_step(StepBenchArgs(dataset=tmp_path / "missing"))
    with pytest.raises(StepBenchError, match="--steps"):
        bench_step(StepBenchArgs(dataset=store, steps=0))
    with pytest.raises(StepBenchError, match="--baseline no-such-rev: not a revision"):
        export_tree("no-such-rev", tmp_path)
