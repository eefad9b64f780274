"""The object frame and the mirror completion on clouds whose right answer is known."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graspkb.decomposition.frames import mirror_complete, to_object_frame


def test_to_object_frame_world_axes(rng):
    pts = rng.normal([1.0, 2.0, 3.0], 0.01, (100, 3))
    obj, input_T_object = to_object_frame(pts)
    np.testing.assert_allclose(obj.mean(axis=0), 0, atol=1e-12)
    np.testing.assert_allclose(input_T_object[:3, :3], np.eye(3))
    np.testing.assert_allclose(input_T_object[:3, 3], pts.mean(axis=0))


def test_to_object_frame_pca_axes(rng, angle_deg):
    # A 20 x 6 x 1 cm slab along a known direction.
    local = rng.uniform([-0.1, -0.03, -0.005], [0.1, 0.03, 0.005], (5000, 3))
    world_R_slab = Rotation.from_euler("ZYX", [0.7, -0.2, 0.3]).as_matrix()
    pts = local @ world_R_slab.T + [0.5, 0.0, 0.2]
    obj, input_T_object = to_object_frame(pts, axes="pca")
    rotation = input_T_object[:3, :3]
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    for j in range(3):  # major, middle, minor axes recovered up to sign
        assert angle_deg(rotation[:, j], world_R_slab[:, j]) < 2.0
    for j in range(2):  # deterministic sign: largest component positive
        assert rotation[np.argmax(np.abs(rotation[:, j])), j] > 0
    back = obj @ rotation.T + input_T_object[:3, 3]
    np.testing.assert_allclose(back, pts, atol=1e-12)
    spread = obj.std(axis=0)
    assert spread[0] > spread[1] > spread[2]
    with pytest.raises(ValueError, match="axes must be 'world' or 'pca'"):
        to_object_frame(pts, axes="obb")


def test_mirror_complete_a_half_cylinder():
    # The visible half (x >= 0) of a cylinder of radius 3 cm, 20 cm tall, seen from +x, on
    # a symmetric grid so that its principal axes are exactly x, y, z.
    angle, z = np.meshgrid(np.linspace(-np.pi / 2, np.pi / 2, 60), np.linspace(0, 0.2, 50))
    angle, z = angle.ravel(), z.ravel()
    pts = np.column_stack([0.03 * np.cos(angle), 0.03 * np.sin(angle), z])
    cols = np.tile([10, 20, 30], (3000, 1))
    full, full_cols = mirror_complete(pts, camera_position=[1.0, 0.0, 0.1], colors=cols)
    assert full.shape == (6000, 3) and full_cols.shape == (6000, 3)
    np.testing.assert_array_equal(full[:3000], pts)
    cx = pts[:, 0].mean()  # about 2R/pi = 1.9 cm: the plane x = cx faces the camera
    assert cx == pytest.approx(0.06 / np.pi, abs=0.001)
    np.testing.assert_allclose(full[3000:, 0], 2 * cx - pts[:, 0], atol=1e-9)
    np.testing.assert_allclose(full[3000:, 1:], pts[:, 1:], atol=1e-9)
    np.testing.assert_array_equal(full_cols[3000:], cols)


def test_mirror_complete_errors():
    with pytest.raises(ValueError, match="camera_position must be a finite 3-vector"):
        mirror_complete(np.eye(3), [0, 0])
    with pytest.raises(ValueError, match="collinear"):
        mirror_complete(np.outer(np.arange(5.0), [1, 0, 0]), [0, 1, 0])
