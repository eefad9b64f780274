"""Rotations and rigid transforms: one module, one convention, on scipy's ``Rotation``.

Conventions (``shared/DESIGN.md``): rotation matrices act on column vectors; poses are
(4, 4) homogeneous arrays named ``<target>_T_<source>``; quaternions are (x, y, z, w), the
order of scipy, pybullet and ROS, and leave this module with w >= 0 (``canonical``), so
that one rotation always has one quaternion; Euler angles are intrinsic Z-Y-X, (yaw, pitch,
roll): ``Rotation.from_euler("ZYX", [yaw, pitch, roll])``, which is also URDF's fixed-axis
``rpy = (roll, pitch, yaw)``. Converters are named ``<to>_from_<from>`` (pytransform3d's
scheme) and accept a single rotation or a stack (..., 3, 3).

Two converters are written out instead of calling scipy, for speed where they run per
tracker frame: :func:`matrix_from_euler_zyx` and :func:`euler_zyx_from_matrix` (a few ns
against scipy's ~4 us a rotation; tests check they agree with scipy). The superquadric fit
keeps its own Z-Y-X product because it needs the partial derivatives as well
(``graspkb.decomposition``'s solver).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "check_rotation",
    "check_transform",
    "euler_zyx_from_matrix",
    "matrix_from_axis_angle",
    "matrix_from_euler_zyx",
    "matrix_from_quat_xyzw",
    "pq_from_transform",
    "quat_xyzw_from_matrix",
    "rpy_from_matrix",
    "transform_from",
    "transform_from_pq",
]

_EYE3 = np.eye(3)
_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def check_rotation(rotation: ArrayLike, name: str = "rotation") -> NDArray[np.float64]:
    """Return ``rotation`` as a (3, 3) float64 array, or raise if it is not a rotation.

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        Orthonormal within 1e-6 per element, determinant +1.
    name : str
        What the errors call it.

    Returns
    -------
    ndarray, shape (3, 3), float64
        ``rotation`` itself when it already is such an array, else a converted copy.

    Raises
    ------
    ValueError
        Not (3, 3), not finite, not orthonormal within 1e-6, or a reflection (det -1).
    """
    R = np.asarray(rotation, dtype=np.float64)
    if R.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got {R.shape}")
    if not np.all(np.isfinite(R)):
        raise ValueError(f"{name} must be finite")
    # |R^T R - I| <= 1e-6 elementwise (np.allclose's test with rtol 0, at a tenth of
    # its cost: this runs for every pose of every query); det from the rows' triple product
    if not (float(np.abs(R.T @ R - _EYE3).max()) <= 1e-6
            and float(np.dot(np.cross(R[0], R[1]), R[2])) >= 0.0):
        raise ValueError(f"{name} must be a proper rotation matrix (orthonormal, det +1)")
    return R


def check_transform(transform: ArrayLike, name: str = "transform") -> NDArray[np.float64]:
    """Return ``transform`` as a (4, 4) float64 homogeneous rigid transform, or raise.

    Parameters
    ----------
    transform : array_like, shape (4, 4)
        Rotation block as :func:`check_rotation` wants it, last row (0, 0, 0, 1),
        translation finite (metres).
    name : str
        What the errors call it.

    Returns
    -------
    ndarray, shape (4, 4), float64
        ``transform`` itself when it already is such an array, else a converted copy.

    Raises
    ------
    ValueError
        Not (4, 4), last row not (0, 0, 0, 1) within 1e-8, rotation block refused by
        :func:`check_rotation`, or a translation that is not finite.
    """
    T = np.asarray(transform, dtype=np.float64)
    if T.shape != (4, 4):
        raise ValueError(f"{name} must have shape (4, 4), got {T.shape}")
    if not float(np.abs(T[3] - _LAST_ROW).max()) <= 1e-8:  # NaN fails too
        raise ValueError(f"{name} must have last row (0, 0, 0, 1), got {T[3].tolist()}")
    check_rotation(T[:3, :3], f"{name}[:3, :3]")
    if not np.all(np.isfinite(T[:3, 3])):
        raise ValueError(f"{name} translation must be finite")
    return T


def transform_from(rotation: ArrayLike, translation: ArrayLike) -> NDArray[np.float64]:
    """Homogeneous transforms from rotations and translations.

    Parameters
    ----------
    rotation : array_like, shape (..., 3, 3)
        Rotation matrices; not checked (see :func:`check_rotation`).
    translation : array_like, shape (..., 3)
        Metres; its leading shape broadcasts against the rotations'.

    Returns
    -------
    ndarray, shape (..., 4, 4), float64
        ``[[R, t], [0, 0, 0, 1]]`` for each broadcast pair.
    """
    R = np.asarray(rotation, dtype=np.float64)
    t = np.asarray(translation, dtype=np.float64)
    out = np.zeros(np.broadcast_shapes(R.shape[:-2], t.shape[:-1]) + (4, 4))
    out[..., :3, :3] = R
    out[..., :3, 3] = t
    out[..., 3, 3] = 1.0
    return out


def matrix_from_axis_angle(axis: ArrayLike, angle: float) -> NDArray[np.float64]:
    """Rotation by ``angle`` (rad, right-handed) about ``axis`` (any length > 0), (3, 3).

    Rodrigues' formula, R = I + sin(a) K + (1 - cos(a)) K², K the cross-product matrix of
    the unit axis.

    Parameters
    ----------
    axis : array_like, shape (3,)
        Rotation axis, any non-zero length (normalised here).
    angle : float
        Radians, right-handed about ``axis``.

    Returns
    -------
    ndarray, shape (3, 3), float64
        The rotation matrix (acts on column vectors).

    Raises
    ------
    ValueError
        ``axis`` is not a 3-vector or has zero (or NaN) length.
    """
    a = np.asarray(axis, dtype=np.float64)
    norm = float(np.linalg.norm(a))
    if a.shape != (3,) or not norm > 0.0:
        raise ValueError(f"axis must be a non-zero 3-vector, got {a.tolist()}")
    a = a / norm
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def matrix_from_euler_zyx(yaw: ArrayLike, pitch: ArrayLike,
                          roll: ArrayLike) -> NDArray[np.float64]:
    """R = Rz(yaw) · Ry(pitch) · Rx(roll) (intrinsic Z-Y-X), radians.

    Parameters
    ----------
    yaw, pitch, roll : array_like, shape (n,) or scalars
        Radians; broadcast against each other and flattened.

    Returns
    -------
    ndarray, shape (n, 3, 3)
        ``Rotation.from_euler("ZYX", np.c_[yaw, pitch, roll]).as_matrix()``.
    """
    y, p, r = (np.ravel(a) for a in np.broadcast_arrays(
        *(np.asarray(v, dtype=np.float64) for v in (yaw, pitch, roll))))
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    out = np.empty((r.size, 3, 3))
    out[:, 0, 0] = cy * cp
    out[:, 0, 1] = cy * sp * sr - sy * cr
    out[:, 0, 2] = cy * sp * cr + sy * sr
    out[:, 1, 0] = sy * cp
    out[:, 1, 1] = sy * sp * sr + cy * cr
    out[:, 1, 2] = sy * sp * cr - cy * sr
    out[:, 2, 0] = -sp
    out[:, 2, 1] = cp * sr
    out[:, 2, 2] = cp * cr
    return out


def euler_zyx_from_matrix(rotation: ArrayLike) -> NDArray[np.float64]:
    """(yaw, pitch, roll) with R = Rz(yaw) Ry(pitch) Rx(roll), radians.

    Parameters
    ----------
    rotation : array_like, shape (..., 3, 3)
        Slightly non-orthonormal matrices (interpolated poses) are taken as they are.

    Returns
    -------
    ndarray, shape (..., 3)
        (yaw, pitch, roll) in radians along the last axis; yaw and roll in (-π, π],
        pitch in [-π/2, π/2]. At pitch = ±π/2 (gimbal lock, cos pitch < 1e-9) the whole
        turn about the vertical goes into roll and yaw is 0 (scipy's ``as_euler`` puts it
        into yaw; both give the same matrix).
    """
    R = np.asarray(rotation, dtype=np.float64)
    cos_pitch = np.hypot(R[..., 0, 0], R[..., 1, 0])
    pitch = np.arctan2(-R[..., 2, 0], cos_pitch)
    locked = cos_pitch < 1e-9
    yaw = np.where(locked, 0.0, np.arctan2(R[..., 1, 0], R[..., 0, 0]))
    roll = np.where(locked, np.arctan2(-R[..., 1, 2], R[..., 1, 1]),
                    np.arctan2(R[..., 2, 1], R[..., 2, 2]))
    return np.stack([yaw, pitch, roll], axis=-1)


def rpy_from_matrix(rotation: ArrayLike) -> tuple[float, float, float]:
    """URDF's ``rpy`` (roll, pitch, yaw about the fixed x, y, z axes) of one rotation.

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        One rotation matrix; not checked (see :func:`check_rotation`).

    Returns
    -------
    tuple of float
        (roll, pitch, yaw) in radians, as :func:`euler_zyx_from_matrix` gives them (gimbal
        lock included), in URDF's order.
    """
    yaw, pitch, roll = euler_zyx_from_matrix(np.asarray(rotation, dtype=np.float64))
    return float(roll), float(pitch), float(yaw)


def quat_xyzw_from_matrix(rotation: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternions (x, y, z, w), w >= 0, of rotation matrices.

    Parameters
    ----------
    rotation : array_like, shape (..., 3, 3)
        Rotation matrices; scipy orthonormalises slightly imperfect ones.

    Returns
    -------
    ndarray, shape (..., 4), float64
        Unit quaternions (x, y, z, w) with w >= 0 (scipy's ``canonical``), one per matrix.
    """
    from scipy.spatial.transform import Rotation

    R = np.asarray(rotation, dtype=np.float64)
    q = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat(canonical=True)
    return q.reshape(R.shape[:-2] + (4,))


def matrix_from_quat_xyzw(quat: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices of quaternions (x, y, z, w), normalised first.

    Parameters
    ----------
    quat : array_like, shape (..., 4)
        Quaternions (x, y, z, w), any non-zero norm.

    Returns
    -------
    ndarray, shape (..., 3, 3), float64
        One rotation matrix per quaternion.

    Raises
    ------
    ValueError
        The last axis is not 4 long, a component is NaN or inf, or a quaternion is zero.
    """
    from scipy.spatial.transform import Rotation

    q = np.asarray(quat, dtype=np.float64)
    if q.shape[-1:] != (4,) or not np.all(np.isfinite(q)):
        raise ValueError(f"quaternions must be finite with shape (..., 4), got {q.shape}")
    if not np.all(np.linalg.norm(q, axis=-1) > 0.0):
        raise ValueError("a quaternion (x, y, z, w) must not be zero")
    return Rotation.from_quat(q.reshape(-1, 4)).as_matrix().reshape(q.shape[:-1] + (3, 3))


def pq_from_transform(transform: ArrayLike) -> tuple[list[float], list[float]]:
    """Position (m) and quaternion (x, y, z, w; w >= 0) of one (4, 4) transform, as lists
    (what pybullet and JSON take).

    Parameters
    ----------
    transform : array_like, shape (4, 4)
        A homogeneous rigid transform, translation in metres; not checked (see
        :func:`check_transform`).

    Returns
    -------
    position : list of float, length 3
        Translation, metres.
    quat_xyzw : list of float, length 4
        Rotation as a unit quaternion (x, y, z, w), w >= 0.
    """
    T = np.asarray(transform, dtype=np.float64)
    return T[:3, 3].tolist(), quat_xyzw_from_matrix(T[:3, :3]).tolist()


def transform_from_pq(position: ArrayLike, quat: ArrayLike) -> NDArray[np.float64]:
    """(4, 4) transform from a position (m) and a quaternion (x, y, z, w).

    Parameters
    ----------
    position : array_like, shape (3,)
        Translation, metres.
    quat : array_like, shape (4,)
        Rotation as a quaternion (x, y, z, w), any non-zero norm.

    Returns
    -------
    ndarray, shape (4, 4), float64
        The homogeneous transform.

    Raises
    ------
    ValueError
        ``quat`` is not finite with a last axis of 4, or is zero.
    """
    return transform_from(matrix_from_quat_xyzw(quat), position)
