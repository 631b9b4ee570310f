"""`clsdp diagnose open-loop` on the geometry methods: the windows their spec names (point clouds,
depth, cameras; every view with the own action), and a non-diffusion method measured with its
default inference only. Policies come from a tiny synthetic `run_training`; windows from the real
LiftBarrier geometry store."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from clsdp.diagnostics.measure import OpenLoopArgs, run_open_loop
from clsdp.diagnostics.policies import policies_with_windows
from clsdp.methods import get_method
from clsdp.training.train import TrainJob, run_training
from helpers.geometry_store import IMAGE_SIZE, GeometryStore


def _train(method: str, out: Path) -> None:
    """One step on synthetic windows at the store's image size (a dataset refuses a larger one)."""
    sizes = tuple(f"{model}.dims.image_size={IMAGE_SIZE}" for model in ("action_expert", "contextualizer"))
    run_training(TrainJob(stage="action-expert", method=method, out=out, synthetic=True, synthetic_samples=4,
                          batch_size=2, steps=1, warmup_steps=0, checkpoint_every=1, log_every=1, override=sizes))


@pytest.mark.parametrize(("method", "policies"), [("dense_3d", {"joint"}), ("gaudp_lite_local", {"agent0", "agent1"})])
def test_open_loop_reads_the_windows_of_the_method_s_data_view(
        tmp_path: Path, liftbarrier_geometry_store: GeometryStore, method: str, policies: set[str]) -> None:
    _train(method, tmp_path / "run")
    spec = get_method(method)
    for policy in policies_with_windows(tmp_path / "run", liftbarrier_geometry_store.store):
        assert set(policy.splits) == {"train", "val"}
        sample = policy.splits["val"][0]
        assert set(spec.dataset_keys) <= set(sample)

    report = run_open_loop(OpenLoopArgs(checkpoint=tmp_path / "run", dataset=liftbarrier_geometry_store.store,
                                        samplers=("default", "ddim:2"), episodes=1, out=tmp_path / "diag"))
    assert set(report["policies"]) == policies
    expected = {"default/train", "default/val"} | (set() if method == "dense_3d" else {"ddim:2/train", "ddim:2/val"})
    for rows in report["policies"].values():
        assert set(rows) == expected and all(row["open_loop/windows"] > 0 for row in rows.values())
    written = json.loads((tmp_path / "diag" / "open_loop.json").read_text())
    if method == "dense_3d":
        assert "not a diffusion model" in written["notes"]["joint"] and "ddim:2" in written["notes"]["joint"]
    else:
        assert written["notes"] == {}


def test_a_window_error_is_not_mistaken_for_a_missing_split(tmp_path: Path,
                                                            liftbarrier_geometry_store: GeometryStore) -> None:
    run_training(TrainJob(stage="action-expert", method="dense_3d", out=tmp_path, synthetic=True, synthetic_samples=4,
                          batch_size=2, steps=1, warmup_steps=0, checkpoint_every=1, log_every=1))  # preset's 64 px
    with pytest.raises(ValueError, match="exceeds the stored"):
        next(policies_with_windows(tmp_path, liftbarrier_geometry_store.store))
