"""graspkb.kb.rotations: one convention, checked against scipy and against hand-worked cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graspkb.kb import rotations as rot


def test_euler_zyx_matches_scipy_both_ways(rng):
    angles = rng.uniform([-np.pi, -np.pi / 2 + 1e-3, -np.pi], [np.pi, np.pi / 2 - 1e-3, np.pi],
                         size=(200, 3))
    R = rot.matrix_from_euler_zyx(angles[:, 0], angles[:, 1], angles[:, 2])
    assert np.allclose(R, Rotation.from_euler("ZYX", angles).as_matrix(), atol=1e-14)
    assert np.allclose(rot.euler_zyx_from_matrix(R), angles, atol=1e-12)


def test_euler_at_gimbal_lock_puts_the_turn_into_roll():
    # pitch = +90 deg: R = Ry(90) Rx(0.3) and R = Rz(0.3) Ry(90) are the same turn up to sign
    R = Rotation.from_euler("ZYX", [0.0, np.pi / 2, 0.3]).as_matrix()
    yaw, pitch, roll = rot.euler_zyx_from_matrix(R)
    assert (yaw, round(pitch, 12), round(roll, 12)) == (0.0, round(np.pi / 2, 12), 0.3)
    assert np.allclose(rot.matrix_from_euler_zyx(yaw, pitch, roll)[0], R, atol=1e-12)


def test_urdf_rpy_is_roll_pitch_yaw_about_fixed_axes():
    R = Rotation.from_euler("ZYX", [0.3, 0.2, 0.1]).as_matrix()  # yaw, pitch, roll
    assert np.allclose(rot.rpy_from_matrix(R), (0.1, 0.2, 0.3), atol=1e-12)
    # URDF's fixed-axis xyz = extrinsic X, then Y, then Z: the same matrix
    assert np.allclose(Rotation.from_euler("xyz", [0.1, 0.2, 0.3]).as_matrix(), R, atol=1e-14)


def test_quaternions_are_xyzw_with_w_non_negative():
    half = np.sqrt(0.5)
    assert np.allclose(rot.quat_xyzw_from_matrix(np.diag([-1.0, -1.0, 1.0])), [0, 0, 1, 0])
    Rx90 = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    assert np.allclose(rot.quat_xyzw_from_matrix(Rx90), [half, 0, 0, half])
    # 270 deg about z is -90 deg: (0, 0, sin 135, cos 135) has w < 0, so the other sign
    Rz270 = Rotation.from_euler("z", 1.5 * np.pi).as_matrix()
    assert np.allclose(rot.quat_xyzw_from_matrix(Rz270), [0, 0, -half, half])
    stack = np.stack([Rx90, Rz270])
    assert rot.quat_xyzw_from_matrix(stack).shape == (2, 4)


def test_quaternion_round_trip_and_normalisation(rng):
    q = Rotation.random(50, random_state=1).as_quat(canonical=True)
    R = rot.matrix_from_quat_xyzw(q)
    assert np.allclose(rot.quat_xyzw_from_matrix(R), q, atol=1e-12)
    assert np.allclose(rot.matrix_from_quat_xyzw([0, 0, 0, 2.0]), np.eye(3))
    with pytest.raises(ValueError, match="must not be zero"):
        rot.matrix_from_quat_xyzw([0, 0, 0, 0])
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 4\)"):
        rot.matrix_from_quat_xyzw([0, 0, 1])


def test_axis_angle_turns_x_onto_y():
    R = rot.matrix_from_axis_angle([0, 0, 5.0], np.pi / 2)  # the axis' length does not count
    assert np.allclose(R @ [1.0, 0, 0], [0, 1.0, 0], atol=1e-15)
    with pytest.raises(ValueError, match="non-zero 3-vector"):
        rot.matrix_from_axis_angle([0, 0, 0], 1.0)


def test_transforms_and_their_checks():
    T = rot.transform_from(np.eye(3), [0.1, 0.2, 0.3])
    assert T[3].tolist() == [0, 0, 0, 1] and T[:3, 3].tolist() == [0.1, 0.2, 0.3]
    assert rot.transform_from(np.stack([np.eye(3)] * 4), np.zeros((4, 3))).shape == (4, 4, 4)
    position, quat = rot.pq_from_transform(T)
    assert position == [0.1, 0.2, 0.3] and quat == [0.0, 0.0, 0.0, 1.0]
    assert np.allclose(rot.transform_from_pq(position, quat), T)
    rot.check_transform(T)
    with pytest.raises(ValueError, match="proper rotation matrix"):
        rot.check_rotation(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match=r"must have shape \(3, 3\), got \(2, 2\)"):
        rot.check_rotation(np.eye(2))
    bad = T.copy()
    bad[3, 0] = 1.0
    with pytest.raises(ValueError, match=r"last row \(0, 0, 0, 1\)"):
        rot.check_transform(bad)
    bad = T.copy()
    bad[0, 3] = np.inf
    with pytest.raises(ValueError, match="translation must be finite"):
        rot.check_transform(bad)
