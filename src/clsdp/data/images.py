"""Image resizing shared by the dataset build and the windowed datasets. Reads and writes nothing."""

from __future__ import annotations

import cv2
import numpy as np


def resize_frames(frames: np.ndarray, size: int) -> np.ndarray:
    """(n, H, W, 3) uint8 -> (n, size, size, 3) uint8 with cv2 INTER_AREA (area averaging).

    Non-square frames are squashed to a square, not cropped. Frames already at the size are
    returned unchanged.
    """
    if frames.shape[1:3] == (size, size):
        return frames
    out = np.empty((frames.shape[0], size, size, frames.shape[3]), dtype=frames.dtype)
    for k, frame in enumerate(frames):
        out[k] = cv2.resize(frame, (size, size), interpolation=cv2.INTER_AREA)
    return out
