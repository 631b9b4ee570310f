"""`clsdp demos depth`: recorded demos re-rendered with depth from their env states, no re-planning.

Uses the session fixture `liftbarrier_geometry_store` (tests/helpers/geometry_store.py), whose
demo files were replayed with `clsdp.experts.depth_replay.replay_file`.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from clsdp.cli import main
from clsdp.constants import agent_camera
from clsdp.data.demo_files import DemoFileError, inspect_demo_file
from clsdp.envs.base import camera_uids
from clsdp.experts.depth_replay import replay_file
from helpers.geometry_store import CAMERA_SIZE, GeometryStore


def test_depth_files_are_the_recordings_plus_depth(liftbarrier_geometry_store: GeometryStore) -> None:
    for source, replayed in zip(liftbarrier_geometry_store.demos, liftbarrier_geometry_store.depth_demos, strict=True):
        info = inspect_demo_file(replayed)
        assert info.has_depth and replayed.name == source.name
        with h5py.File(source, "r") as a, h5py.File(replayed, "r") as b:
            cameras = camera_uids(info.num_agents, global_camera=False)  # as recorded: the env kwargs are replayed
            assert set(a["traj_0/obs/sensor_data"]) == set(b["traj_0/obs/sensor_data"]) == set(cameras)
            for camera in cameras:
                rgb = f"traj_0/obs/sensor_data/{camera}/rgb"
                np.testing.assert_array_equal(b[rgb][:], a[rgb][:])  # the recorded frames are kept
                depth = b[f"traj_0/obs/sensor_data/{camera}/depth"]
                assert depth.shape == (info.episodes[0].num_steps + 1, CAMERA_SIZE, CAMERA_SIZE, 1)
                assert depth.dtype == np.int16 and 100 < np.median(depth[:]) < 3000  # millimetres
            np.testing.assert_array_equal(b["traj_0/actions"][:], a["traj_0/actions"][:])
        original, sidecar = (json.loads(p.with_suffix(".json").read_text()) for p in (source, replayed))
        assert sidecar["episodes"] == original["episodes"]  # instruction fields included
        assert sidecar["env_info"]["env_kwargs"]["obs_mode"] == "rgb+depth"


def test_rerendered_rgb_equals_the_recording(liftbarrier_geometry_store: GeometryStore) -> None:
    """Setting each recorded env state reproduces the recorded frames (a few edge pixels of lavapipe aside)."""
    assert liftbarrier_geometry_store.rgb_mismatch < 1e-3


def test_a_finished_file_is_skipped_and_a_changed_recording_is_refused_by_its_env(
    liftbarrier_geometry_store: GeometryStore, tmp_path: Path
) -> None:
    source = liftbarrier_geometry_store.demos[1]
    out = liftbarrier_geometry_store.depth_demos[1].parent
    assert replay_file({}, source, out).skipped  # re-running resumes; needs no env
    for path in (source, source.with_suffix(".json")):
        shutil.copy(path, tmp_path / path.name)
    changed = tmp_path / source.name
    with h5py.File(changed, "r+") as f:
        f[f"traj_0/obs/sensor_data/{agent_camera(0)}/rgb"][...] = 0  # a recording the env does not reproduce
    envs: dict = {}
    with pytest.raises(DemoFileError, match="re-rendered RGB values differ from the recording"):
        replay_file(envs, changed, tmp_path / "out")
    assert not list((tmp_path / "out").iterdir())  # nothing half-written
    [env] = envs.values()
    box = inspect_demo_file(liftbarrier_geometry_store.depth_demos[1]).workspace
    np.testing.assert_array_equal(np.asarray(box, np.float32), env.unwrapped.workspace_box)  # the json holds the env's
    env.close()


@pytest.mark.parametrize(("args", "fragment"), [
    (["--workers", "0"], "workers must be >= 1"),
    (["--out", "{demos}"], "holds the input"),
])
def test_bad_options_print_one_error_line(liftbarrier_geometry_store: GeometryStore, args: list[str], fragment: str,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    demos = str(liftbarrier_geometry_store.demos[0].parent)
    argv = ["demos", "depth", "--demos", demos, "--out", str(Path(demos).parent / "unused"),
            *(a.format(demos=demos) for a in args)]
    with pytest.raises(SystemExit) as caught:
        main(argv)
    assert str(caught.value).startswith("clsdp demos depth: error: ") and fragment in str(caught.value)
    assert not (Path(demos).parent / "unused").exists()
