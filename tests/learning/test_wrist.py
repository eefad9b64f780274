"""learning.wrist: Eq. 24 with the full rotation."""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from graspkb.learning.wrist import (
    eq24_translation_only,
    euler_to_matrix,
    fingertips_in_wrist,
    invert_poses,
    poses_from_columns,
    wrist_T_fingertips,
)

from .conftest import pose


def test_euler_convention_is_intrinsic_zyx():
    r = euler_to_matrix([0.1], [0.2], [0.3])[0]
    np.testing.assert_allclose(r, Rotation.from_euler("ZYX", [0.3, 0.2, 0.1]).as_matrix())
    # yaw 90 deg maps x onto y.
    np.testing.assert_allclose(euler_to_matrix([0], [0], [np.pi / 2])[0] @ [1, 0, 0],
                               [0, 1, 0], atol=1e-12)


def test_full_rotation_versus_the_papers_subtraction():
    # Wrist at (1, 2, 3) turned 90 deg about z; a fingertip 10 cm along tracker +y is
    # 10 cm along the WRIST's +x. The paper's Eq. 24 (positions subtracted) says +y.
    tracker_T_wrist = pose([1, 2, 3], yaw=np.pi / 2)
    tracker_T_tip = pose([1, 2.1, 3], yaw=np.pi / 2)
    wrist_T_tip = wrist_T_fingertips(tracker_T_wrist[None], tracker_T_tip[None])[0]
    np.testing.assert_allclose(wrist_T_tip[:3, 3], [0.1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(wrist_T_tip[:3, :3], np.eye(3), atol=1e-12)  # same heading
    row = {"wrist_x": 1, "wrist_y": 2, "wrist_z": 3, "wrist_roll": 0, "wrist_pitch": 0,
           "wrist_yaw": np.pi / 2}
    for f in ("thumb", "index", "middle", "ring", "little"):
        row.update({f"{f}_x": 1, f"{f}_y": 2.1, f"{f}_z": 3})
    frame = pd.DataFrame([row])
    np.testing.assert_allclose(fingertips_in_wrist(frame)[0, 0], [0.1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(eq24_translation_only(frame)[0, 0], [0, 0.1, 0], atol=1e-12)


def test_several_fingertips_and_inverse():
    rng = np.random.default_rng(0)
    w = np.stack([pose(rng.normal(size=3), *rng.uniform(-3, 3, 3)) for _ in range(4)])
    tips = np.stack([np.stack([pose(rng.normal(size=3), *rng.uniform(-3, 3, 3))
                               for _ in range(5)]) for _ in range(4)])
    rel = wrist_T_fingertips(w, tips)
    np.testing.assert_allclose(np.einsum("nij,nkjl->nkil", w, rel), tips, atol=1e-12)
    np.testing.assert_allclose(invert_poses(w) @ w, np.broadcast_to(np.eye(4), w.shape),
                               atol=1e-12)


def test_poses_from_columns():
    frame = pd.DataFrame({"object_x": [0.5], "object_y": [0.0], "object_z": [0.1],
                          "object_roll": [0.0], "object_pitch": [0.0], "object_yaw": [0.3]})
    np.testing.assert_allclose(poses_from_columns(frame, "object")[0],
                               pose([0.5, 0, 0.1], yaw=0.3), atol=1e-12)


def test_closed_form_euler_matches_scipy(rng):
    angles = rng.uniform(-np.pi, np.pi, (50, 3))  # roll, pitch, yaw
    ours = euler_to_matrix(angles[:, 0], angles[:, 1], angles[:, 2])
    ref = Rotation.from_euler("ZYX", angles[:, ::-1]).as_matrix()
    np.testing.assert_allclose(ours, ref, atol=1e-12)
