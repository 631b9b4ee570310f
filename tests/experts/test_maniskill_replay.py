"""A `clsdp demos` file replays to success with ManiSkill's own `replay_trajectory` tool.

Runs the documented command, ``python -m clsdp.experts.replay --traj-path <demo> --save-traj``, in a
subprocess on a copy of the demo (the tool writes its output next to its input) and checks the
trajectory it writes: success at the last step, and the recorded actions and joint states.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

from clsdp.constants import agent_camera, agent_uid
from clsdp.experts.demos import DemoConfig, demo_path

REPLAY_TIMEOUT_S = 180


def _copy_demo(h5_path: Path, folder: Path) -> Path:
    """Copy a demo's h5 and json sidecar into `folder`; returns the copy's h5 path."""
    for path in (h5_path, h5_path.with_suffix(".json")):
        shutil.copy(path, folder / path.name)
    return folder / h5_path.name


def test_maniskill_replay_tool_replays_a_demo_to_success(demos: tuple[DemoConfig, dict], tmp_path: Path) -> None:
    config, _ = demos
    demo = _copy_demo(demo_path(config.task_dir, 0), tmp_path)
    result = subprocess.run(
        [sys.executable, "-m", "clsdp.experts.replay", "--traj-path", str(demo), "--save-traj"],
        capture_output=True, text=True, timeout=REPLAY_TIMEOUT_S, env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Replayed 1 episodes, 1/1=100.00% demos saved" in result.stdout, result.stdout[-3000:]
    [replayed] = [p for p in tmp_path.glob(f"{demo.stem}.*.h5")]
    with h5py.File(demo, "r") as original, h5py.File(replayed, "r") as replay:
        assert bool(replay["traj_0/success"][-1])
        for key in ["actions", *(f"obs/agent/{agent_uid(i)}/qpos" for i in range(2))]:
            np.testing.assert_array_equal(replay[f"traj_0/{key}"][:], original[f"traj_0/{key}"][:], err_msg=key)
        rgb = f"traj_0/obs/sensor_data/{agent_camera(0)}/rgb"
        assert replay[rgb].shape == original[rgb].shape
