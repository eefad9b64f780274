"""Fingertip poses in the wrist frame (core Eq. 24, with the full rotation).

The paper's Eq. 24 subtracts the wrist position from each fingertip position and keeps the
wrist angles: ``f_new = (f_x - w_x, f_y - w_y, f_z - w_z, alpha_w, beta_w, gamma_w)``. That
is a translation only: the result is still expressed along the *tracker* axes, so the same
hand configuration gives different numbers when the hand turns. We use the rigid-body form
``wrist_T_fingertip = inv(tracker_T_wrist) · tracker_T_fingertip`` (position
``R_w^T (p_f - p_w)``); :func:`eq24_translation_only` keeps the paper's form for comparison.
Pair distances (Eq. 25) are the same under both, since a rotation preserves distances.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb.vocabulary import FINGERS

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = [
    "euler_to_matrix",
    "poses_from_columns",
    "poses_from_array",
    "invert_poses",
    "wrist_T_fingertips",
    "fingertips_in_wrist",
    "eq24_translation_only",
    "points_in_frame",
]


def euler_to_matrix(roll: ArrayLike, pitch: ArrayLike, yaw: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices from intrinsic Z-Y-X Euler angles (yaw, pitch, roll), radians.

    Returns
    -------
    ndarray, shape (n, 3, 3)
        ``Rotation.from_euler("ZYX", [yaw, pitch, roll])`` (the log convention).
    """
    # R = Rz(yaw) · Ry(pitch) · Rx(roll), written out: scipy's from_euler costs ~4 us per
    # rotation, this a few ns (a test checks both agree).
    r, p, y = (np.ravel(np.asarray(a, dtype=np.float64)) for a in (roll, pitch, yaw))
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


def poses_from_columns(frame: pd.DataFrame, prefix: str) -> NDArray[np.float64]:
    """``tracker_T_<prefix>`` for every row from the six pose columns of ``prefix``.

    Returns
    -------
    ndarray, shape (n, 4, 4)
    """
    cols = [f"{prefix}_{s}" for s in ("x", "y", "z", "roll", "pitch", "yaw")]
    return poses_from_array(frame.loc[:, cols].to_numpy(dtype=np.float64))


def poses_from_array(values: ArrayLike) -> NDArray[np.float64]:
    """Poses from rows ``x, y, z, roll, pitch, yaw`` (m, rad; Euler ZYX), shape (n, 4, 4)."""
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2 or values.shape[1] != 6:
        raise ValueError(f"pose rows must have shape (n, 6), got {values.shape}")
    poses = np.zeros((len(values), 4, 4))
    poses[:, :3, :3] = euler_to_matrix(values[:, 3], values[:, 4], values[:, 5])
    poses[:, :3, 3] = values[:, :3]
    poses[:, 3, 3] = 1.0
    return poses


def invert_poses(a_T_b: ArrayLike) -> NDArray[np.float64]:
    """``b_T_a`` of rigid transforms, shape (..., 4, 4): ``[R^T, -R^T t]``."""
    a_T_b = np.asarray(a_T_b, dtype=np.float64)
    if a_T_b.shape[-2:] != (4, 4):
        raise ValueError(f"poses must have shape (..., 4, 4), got {a_T_b.shape}")
    rot_t = np.swapaxes(a_T_b[..., :3, :3], -1, -2)
    out = np.zeros_like(a_T_b)
    out[..., :3, :3] = rot_t
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rot_t, a_T_b[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def wrist_T_fingertips(tracker_T_wrist: ArrayLike,
                       tracker_T_fingertip: ArrayLike) -> NDArray[np.float64]:
    """Eq. 24 with the full rotation: ``inv(tracker_T_wrist) · tracker_T_fingertip``.

    Parameters
    ----------
    tracker_T_wrist : array_like, shape (n, 4, 4)
    tracker_T_fingertip : array_like, shape (n, 4, 4) or (n, k, 4, 4)
        One fingertip per frame, or ``k`` fingertips per frame.

    Returns
    -------
    ndarray, same shape as ``tracker_T_fingertip``
    """
    wrist_T_tracker = invert_poses(tracker_T_wrist)
    tips = np.asarray(tracker_T_fingertip, dtype=np.float64)
    if tips.ndim == 4:
        return np.einsum("nij,nkjl->nkil", wrist_T_tracker, tips)
    if tips.ndim == 3:
        return wrist_T_tracker @ tips
    raise ValueError(f"tracker_T_fingertip must be (n, 4, 4) or (n, k, 4, 4), got {tips.shape}")


def points_in_frame(tracker_T_frame: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """Tracker-frame points (n, k, 3) expressed in a moving frame given per row (n, 4, 4)."""
    poses = np.asarray(tracker_T_frame, dtype=np.float64)
    points = np.asarray(points, dtype=np.float64)
    rel = points - poses[:, None, :3, 3]
    rot = poses[:, None, :3, :3]
    # R^T (p - t), written as three broadcasts (einsum is ~20x slower on tiny matrices).
    return (rel[..., 0:1] * rot[..., 0, :] + rel[..., 1:2] * rot[..., 1, :]
            + rel[..., 2:3] * rot[..., 2, :])


def fingertips_in_wrist(frame: pd.DataFrame) -> NDArray[np.float64]:
    """Fingertip positions in the wrist frame for every row (Eq. 24, full rotation).

    Only the positions are needed downstream (Eq. 25 distances, the classifier features),
    so this skips the fingertip rotations: ``p = R_w^T (p_f - p_w)``.

    Returns
    -------
    ndarray, shape (n, 5, 3)
        Metres, fingers in :data:`kb.vocabulary.FINGERS` order.
    """
    wrist = frame.loc[:, ["wrist_x", "wrist_y", "wrist_z", "wrist_roll", "wrist_pitch",
                          "wrist_yaw"]].to_numpy(dtype=np.float64)
    tips = np.stack([frame.loc[:, [f"{f}_x", f"{f}_y", f"{f}_z"]].to_numpy(dtype=np.float64)
                     for f in FINGERS], axis=1)
    poses = np.zeros((len(wrist), 4, 4))
    poses[:, :3, :3] = euler_to_matrix(wrist[:, 3], wrist[:, 4], wrist[:, 5])
    poses[:, :3, 3] = wrist[:, :3]
    return points_in_frame(poses, tips)


def eq24_translation_only(frame: pd.DataFrame) -> NDArray[np.float64]:
    """The paper's literal Eq. 24 positions ``f - w`` (tracker axes), shape (n, 5, 3)."""
    wrist = frame.loc[:, ["wrist_x", "wrist_y", "wrist_z"]].to_numpy(dtype=np.float64)
    tips = np.stack([frame.loc[:, [f"{f}_x", f"{f}_y", f"{f}_z"]].to_numpy(dtype=np.float64)
                     for f in FINGERS], axis=1)
    return tips - wrist[:, None, :]
