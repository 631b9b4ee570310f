"""`clsdp.envs.video`: cameras tiled left to right, videos written whole or not at all, and `clsdp rollout`."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest
import torch
from imageio.core.format import Format

from clsdp.envs.base import camera_uids
from clsdp.envs.commands import rollout_command as run
from clsdp.envs.video import tile_cameras, write_video


def _obs(*colours: int, hw: tuple[int, int] = (8, 6)) -> dict:
    """Fake rgb observations of 2 envs: camera k is uniformly `colours[k]` in env 0."""
    return {"sensor_data": {f"cam{k}": {"rgb": torch.full((2, *hw, 3), c, dtype=torch.uint8)}
                            for k, c in enumerate(colours)}}


def test_tile_puts_the_first_envs_cameras_side_by_side_in_the_given_order() -> None:
    tiled = tile_cameras(_obs(10, 20, 30), ["cam2", "cam0"])
    assert tiled.shape == (8, 12, 3) and tiled.dtype == np.uint8
    assert (tiled[:, :6] == 30).all() and (tiled[:, 6:] == 10).all()


def test_video_is_written_whole(tmp_path: Path) -> None:
    frames = [np.full((16, 32, 3), 40 * k, np.uint8) for k in range(5)]
    path = tmp_path / "videos" / "a.mp4"
    write_video(path, frames, fps=10)
    read = imageio.mimread(path)
    assert len(read) == 5 and read[0].shape == (16, 32, 3)
    assert [p.name for p in path.parent.iterdir()] == ["a.mp4"]


@pytest.mark.parametrize("frames, message", [
    ([], "a.mp4: no frames to write"),
    ([np.zeros((16, 32, 3), np.uint8), np.zeros((8, 8, 3), np.uint8)], r"a.mp4: frame 1 has shape \(8, 8, 3\)"),
    ([np.zeros((16, 32), np.uint8)], r"a.mp4: frame 0 has shape \(16, 32\)"),
])
def test_bad_frames_are_refused_and_nothing_is_written(tmp_path: Path, frames: list, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        write_video(tmp_path / "a.mp4", frames)
    assert list(tmp_path.iterdir()) == []


def test_a_writer_failing_mid_video_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    frames = [np.zeros((16, 32, 3), np.uint8)] * 3
    real = Format.Writer.append_data
    calls = []

    def fail_on_third(writer, frame, *args):
        calls.append(1)
        if len(calls) == 3:
            raise OSError("disk full")
        return real(writer, frame, *args)

    monkeypatch.setattr(Format.Writer, "append_data", fail_on_third)
    with pytest.raises(OSError, match="disk full"):
        write_video(tmp_path / "a.mp4", frames)
    assert list(tmp_path.iterdir()) == []


def test_rollout_command_writes_the_tiled_video_and_each_camera(tmp_path: Path) -> None:
    run(["--task", "LiftBarrier", "--steps", "3", "--camera-height", "24", "--camera-width", "32", "--out", str(tmp_path)])
    video = imageio.mimread(tmp_path / "LiftBarrier_seed0.mp4")
    cameras = camera_uids(2)  # both agents' head cameras, then the global one
    assert len(video) == 4 and video[0].shape == (24, 32 * len(cameras), 3)
    assert sorted(p.name for p in tmp_path.glob("*.png")) == sorted(f"LiftBarrier_seed0_{c}.png" for c in cameras)


@pytest.mark.parametrize("options, message", [
    (["--camera-height", "0"], "camera_size must be positive (height, width), got (0, 32)"),
    (["--render-profile", "bogus"], "render_profile must be one of ('fast', 'stock'), got 'bogus'"),
    (["--task", "LiftBarier"], "unknown task 'LiftBarier'; choose one of: LiftBarrier,"),
])
def test_rollout_command_refuses_bad_options_in_one_line(tmp_path: Path, options: list[str], message: str) -> None:
    out = tmp_path / "rollout"
    with pytest.raises(SystemExit) as caught:
        run(["--camera-width", "32", *options, "--out", str(out)])
    error = str(caught.value.code)
    assert error.startswith(f"clsdp rollout: error: {message}") and "\n" not in error
    assert not out.exists()
