"""Small pose helpers for top-down grasps (SAPIEN poses, wxyz quaternions, world frame)."""

from __future__ import annotations

import numpy as np
import sapien

DOWN = np.array([0.0, 0.0, -1.0])


def grasp_pose(center: np.ndarray, closing: np.ndarray, approaching: np.ndarray = DOWN) -> sapien.Pose:
    """TCP pose with its z axis along `approaching` and the fingers closing along `closing`.

    Follows the Panda TCP convention (x = closing x approaching, y = closing, z = approaching).
    """
    approaching = approaching / np.linalg.norm(approaching)
    closing = closing - approaching * (closing @ approaching)
    closing = closing / np.linalg.norm(closing)
    rotation = np.stack([np.cross(closing, approaching), closing, approaching], axis=1)
    matrix = np.eye(4)
    matrix[:3, :3] = rotation
    matrix[:3, 3] = center
    return sapien.Pose(matrix)


def closest_closing_axis(candidates: list[np.ndarray], current_closing: np.ndarray) -> np.ndarray:
    """The candidate (or its negative) nearest to the TCP's current closing axis.

    Fingers are symmetric, so a closing axis and its negative give the same grasp; picking the
    nearer one avoids a needless half-turn of the wrist.
    """
    best = max((s * c for c in candidates for s in (1.0, -1.0)), key=lambda c: float(c @ current_closing))
    return best / np.linalg.norm(best)


def shifted(pose: sapien.Pose, dx: float = 0.0, dy: float = 0.0, dz: float = 0.0) -> sapien.Pose:
    """`pose` translated in the world frame, orientation kept."""
    return sapien.Pose(p=pose.p + np.array([dx, dy, dz]), q=pose.q)
