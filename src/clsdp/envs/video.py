"""Camera tiling, mp4 and image writing shared by `clsdp rollout`, `clsdp render-compare` and evaluation videos.

`tile_cameras` puts the first env's images of some cameras side by side; `write_video` writes
such frames as an mp4 atomically (a reader never sees a half-written video).
"""

from __future__ import annotations

from collections.abc import Sequence
from contextlib import closing
from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from clsdp.atomic import atomic_output


def tile_cameras(obs: dict, cameras: Sequence[str]) -> np.ndarray:
    """(H, W * n, 3) uint8: the first env's RGB images of `cameras` (sensor uids), left to right."""
    return np.concatenate([obs["sensor_data"][c]["rgb"][0].cpu().numpy() for c in cameras], axis=1)


def write_video(path: Path, frames: Sequence[np.ndarray], fps: int = 20) -> None:
    """Write (H, W, 3) uint8 frames, all of one size, to the mp4 `path` atomically.

    Refuses an empty list or frames of different shapes (ValueError naming `path`) before writing.
    """
    if not frames:
        raise ValueError(f"{path}: no frames to write")
    for k, frame in enumerate(frames):
        if frame.shape != frames[0].shape or frame.ndim != 3 or frame.shape[2] != 3:
            raise ValueError(f"{path}: frame {k} has shape {frame.shape}; every frame must be (H, W, 3) "
                             f"like frame 0 {frames[0].shape}")
    # closing(): imageio's own `with` leaves the writer (and ffmpeg) running on an error, and ffmpeg
    # would then write the temporary after atomic_output removed it.
    with atomic_output(Path(path)) as tmp, closing(imageio.get_writer(tmp, fps=fps, macro_block_size=1)) as writer:
        for frame in frames:
            writer.append_data(frame)


def write_image(path: Path, image: np.ndarray) -> None:
    """Write one (H, W, 3) uint8 image (PNG by the suffix) to `path` atomically."""
    with atomic_output(Path(path)) as tmp:
        imageio.imwrite(tmp, image)
