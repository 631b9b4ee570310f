"""clsdp.geometry against hand-made cameras: unprojection round trip, clouds, sampling, resizing."""

from __future__ import annotations

import numpy as np
import pytest

from clsdp.constants import POINT_CLOUD_POINTS
from clsdp.geometry import (
    agent_clouds,
    camera_from_sensor,
    camera_point_cloud,
    farthest_point_sample,
    global_cloud,
    project_points,
    resize_depth,
    scale_intrinsic,
    unproject_depth,
)

K = np.array([[40.0, 0.0, 15.5], [0.0, 40.0, 11.5], [0.0, 0.0, 1.0]])
"""A 24 x 32 (H x W) camera with its principal point at the image centre (integer pixel centres)."""


def _look_down_pose(height: float) -> np.ndarray:
    """OpenCV cam2world of a camera `height` m above the origin looking straight down (x right = world x)."""
    pose = np.eye(4)
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])  # camera z (forward) = world -z, camera y (down) = world -y
    pose[2, 3] = height
    return pose


def test_unprojection_round_trips_through_projection() -> None:
    rng = np.random.default_rng(0)
    pose = _look_down_pose(2.0)
    pose[:3, 3] += [0.3, -0.2, 0.0]
    depth = rng.uniform(0.5, 3.0, size=(24, 32))
    xyz = unproject_depth(depth, K, pose)  # (H*W, 3)
    uv, z = project_points(xyz, K, pose)
    v, u = np.mgrid[0:24, 0:32]
    np.testing.assert_allclose(uv, np.stack([u.ravel(), v.ravel()], 1), atol=1e-4)
    np.testing.assert_allclose(z, depth.ravel(), rtol=1e-5)


def test_a_flat_floor_unprojects_to_its_plane_and_the_centre_pixel_below_the_camera() -> None:
    xyz = unproject_depth(np.full((24, 32), 2.0), K, _look_down_pose(2.0)).reshape(24, 32, 3)
    np.testing.assert_allclose(xyz[..., 2], 0.0, atol=1e-6)
    centre = xyz[11:13, 15:17].mean(axis=(0, 1))  # the 4 pixels around the principal point (15.5, 11.5)
    np.testing.assert_allclose(centre, [0.0, 0.0, 0.0], atol=1e-6)
    assert xyz[0, -1, 0] > 0 and xyz[0, -1, 1] > 0  # top-right pixel: +x (right) and +y (image up = world +y)


def test_camera_cloud_drops_no_return_pixels_and_the_outside_of_the_box() -> None:
    depth = np.full((24, 32), 1.5)
    depth[:, :4] = 0.0  # no return
    depth[:, 28:] = 1.0  # 1 m above the floor: above the box, which ends at z = 0.6
    rgb = np.full((24, 32, 3), 255, np.uint8)
    box = np.array([[-5.0, -5.0, 0.4], [5.0, 5.0, 0.6]])
    cloud = camera_point_cloud(depth, rgb, K, _look_down_pose(2.0), box)
    assert cloud.shape == (24 * 24, 6) and cloud.dtype == np.float32
    np.testing.assert_allclose(cloud[:, 2], 0.5, atol=1e-6)
    np.testing.assert_array_equal(cloud[:, 3:], 1.0)


def test_farthest_point_sample_counts_pads_and_is_deterministic() -> None:
    points = np.random.default_rng(1).uniform(size=(2000, 6)).astype(np.float32)
    sample = farthest_point_sample(points, 64)
    assert sample.shape == (64, 6) and len(np.unique(sample, axis=0)) == 64
    np.testing.assert_array_equal(sample, farthest_point_sample(points, 64))
    assert {tuple(p) for p in sample} <= {tuple(p) for p in points}
    padded = farthest_point_sample(points[:5], 12)  # fewer points than asked: repeated in order
    np.testing.assert_array_equal(padded, points[np.arange(12) % 5])
    np.testing.assert_array_equal(farthest_point_sample(points[:0], 8), np.zeros((8, 6), np.float32))


def test_farthest_point_sample_spreads_over_separated_clusters() -> None:
    rng = np.random.default_rng(2)
    clusters = [rng.normal(centre, 0.01, size=(500, 3)) for centre in ([0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1])]
    sample = farthest_point_sample(np.concatenate(clusters).astype(np.float32), 8)
    nearest = np.argmin(np.linalg.norm(sample[:, None] - np.eye(4, 3)[[3, 0, 1, 2]][None], axis=-1), axis=1)
    assert set(nearest.tolist()) == {0, 1, 2, 3}


def test_agent_and_global_clouds_have_the_contract_shapes() -> None:
    depth = np.full((2, 24, 32), 1.5)
    rgb = np.zeros((2, 24, 32, 3), np.uint8)
    pose = np.stack([_look_down_pose(2.0), _look_down_pose(2.0)])
    pose[1, 0, 3] = 5.0  # the second camera looks at another patch of floor
    clouds = agent_clouds(depth, rgb, np.stack([K, K]), pose, np.array([[-9.0, -9.0, 0.0], [9.0, 9.0, 1.0]]))
    assert clouds.shape == (2, POINT_CLOUD_POINTS, 6) and clouds.dtype == np.float32
    union = global_cloud(clouds)
    assert union.shape == (POINT_CLOUD_POINTS, 6)
    assert (union[:, 0] > 2.5).any() and (union[:, 0] < 2.5).any()  # both cameras' patches


@pytest.mark.parametrize("size", [8, 12, 48])
def test_scaled_intrinsic_matches_the_nearest_resized_depth(size: int) -> None:
    """A point seen at a pixel of the resized depth unprojects to the same world point as in the original."""
    depth = np.random.default_rng(3).uniform(1.0, 2.0, size=(24, 32))
    small = resize_depth(depth, size)
    assert small.shape == (size, size)
    pose = _look_down_pose(2.0)
    big_xyz = unproject_depth(depth, K, pose).reshape(24, 32, 3)
    small_xyz = unproject_depth(small, scale_intrinsic(K, (24, 32), size), pose).reshape(size, size, 3)
    rows = ((np.arange(size) + 0.5) * 24 / size).astype(int)
    cols = ((np.arange(size) + 0.5) * 32 / size).astype(int)
    np.testing.assert_array_equal(small, depth[rows][:, cols])
    # the resized pixel's centre lies within half an original pixel of the sampled one
    ray_error = np.abs(small_xyz - big_xyz[rows][:, cols])[..., :2].max()
    assert ray_error <= 0.5 * 2.0 / 40.0 + 1e-6


def test_camera_from_sensor_shifts_sapien_centres_and_flips_gl_axes() -> None:
    sapien_k = np.array([[64.0, 0.0, 64.0], [0.0, 64.0, 64.0], [0.0, 0.0, 1.0]], np.float32)
    gl = np.eye(4, dtype=np.float32)
    intrinsic, pose = camera_from_sensor(sapien_k, gl)
    np.testing.assert_array_equal(intrinsic[:2, 2], [63.5, 63.5])
    np.testing.assert_array_equal(pose, np.diag([1.0, -1.0, -1.0, 1.0]))
    assert sapien_k[0, 2] == 64.0  # the input is not modified
