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

from graspkb.kb.rotations import matrix_from_euler_zyx
from graspkb.kb.vocabulary import FINGERS

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = [
    "poses_from_columns",
    "poses_from_array",
    "invert_poses",
    "wrist_T_fingertips",
    "fingertips_in_wrist",
    "eq24_translation_only",
    "points_in_frame",
]


def poses_from_columns(frame: pd.DataFrame, prefix: str) -> NDArray[np.float64]:
    """``tracker_T_<prefix>`` for every row from the six pose columns of ``prefix``.

    Parameters
    ----------
    frame : DataFrame, n rows
        A log's frames with ``<prefix>_x, _y, _z`` (metres, tracker frame) and
        ``_roll, _pitch, _yaw`` (radians, intrinsic Z-Y-X).
    prefix : str
        ``"wrist"``, a finger or ``"object"`` (:func:`learning.logs.pose_columns`).

    Returns
    -------
    ndarray, shape (n, 4, 4)
        One pose per row, translation in metres.
    """
    cols = [f"{prefix}_{s}" for s in ("x", "y", "z", "roll", "pitch", "yaw")]
    return poses_from_array(frame.loc[:, cols].to_numpy(dtype=np.float64))


def poses_from_array(values: ArrayLike) -> NDArray[np.float64]:
    """Poses from rows ``x, y, z, roll, pitch, yaw`` (m, rad; Euler ZYX), shape (n, 4, 4).

    Parameters
    ----------
    values : array_like, shape (n, 6)
        Position (metres) then roll, pitch, yaw (radians; R = Rz(yaw) Ry(pitch) Rx(roll)).

    Returns
    -------
    ndarray, shape (n, 4, 4)
        Homogeneous transforms, translation in metres.

    Raises
    ------
    ValueError
        ``values`` is not (n, 6).
    """
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2 or values.shape[1] != 6:
        raise ValueError(f"pose rows must have shape (n, 6), got {values.shape}")
    poses = np.zeros((len(values), 4, 4))
    poses[:, :3, :3] = matrix_from_euler_zyx(values[:, 5], values[:, 4], values[:, 3])
    poses[:, :3, 3] = values[:, :3]
    poses[:, 3, 3] = 1.0
    return poses


def invert_poses(a_T_b: ArrayLike) -> NDArray[np.float64]:
    """``b_T_a`` of rigid transforms, shape (..., 4, 4): ``[R^T, -R^T t]``.

    Parameters
    ----------
    a_T_b : array_like, shape (..., 4, 4)
        Rigid transforms (rotation block orthonormal; not checked), metres.

    Returns
    -------
    ndarray, shape (..., 4, 4)
        Their inverses, exact for rigid transforms (no general matrix inverse).

    Raises
    ------
    ValueError
        The last two axes are not (4, 4).
    """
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
        Wrist pose per frame, metres, tracker frame.
    tracker_T_fingertip : array_like, shape (n, 4, 4) or (n, k, 4, 4)
        One fingertip per frame, or ``k`` fingertips per frame, metres, tracker frame.

    Returns
    -------
    ndarray, same shape as ``tracker_T_fingertip``
        ``wrist_T_fingertip``: the fingertip poses in the wrist frame, metres.

    Raises
    ------
    ValueError
        ``tracker_T_wrist`` is not (..., 4, 4), or ``tracker_T_fingertip`` is neither
        (n, 4, 4) nor (n, k, 4, 4).
    """
    wrist_T_tracker = invert_poses(tracker_T_wrist)
    tips = np.asarray(tracker_T_fingertip, dtype=np.float64)
    if tips.ndim == 4:
        return np.einsum("nij,nkjl->nkil", wrist_T_tracker, tips)
    if tips.ndim == 3:
        return wrist_T_tracker @ tips
    raise ValueError(f"tracker_T_fingertip must be (n, 4, 4) or (n, k, 4, 4), got {tips.shape}")


def points_in_frame(tracker_T_frame: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """Tracker-frame points (n, k, 3) expressed in a moving frame given per row (n, 4, 4).

    Parameters
    ----------
    tracker_T_frame : array_like, shape (n, 4, 4)
        Pose of the frame (the wrist, say) in the tracker frame at each row, metres; the
        rotation block must be orthonormal (it is transposed, not inverted).
    points : array_like, shape (n, k, 3)
        ``k`` points per row, metres, tracker frame.

    Returns
    -------
    ndarray, shape (n, k, 3)
        ``R^T (p - t)``: the points in the frame of their row, metres.
    """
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

    Parameters
    ----------
    frame : DataFrame, n rows
        A log's frames with the wrist's six pose columns and every finger's
        ``<f>_x, _y, _z`` (metres, tracker frame; angles in radians).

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
    poses[:, :3, :3] = matrix_from_euler_zyx(wrist[:, 5], wrist[:, 4], wrist[:, 3])
    poses[:, :3, 3] = wrist[:, :3]
    return points_in_frame(poses, tips)


def eq24_translation_only(frame: pd.DataFrame) -> NDArray[np.float64]:
    """The paper's literal Eq. 24 positions ``f - w`` (tracker axes), shape (n, 5, 3).

    Parameters
    ----------
    frame : DataFrame, n rows
        A log's frames with ``wrist_x, _y, _z`` and every finger's ``<f>_x, _y, _z``
        (metres, tracker frame).

    Returns
    -------
    ndarray, shape (n, 5, 3)
        Fingertip minus wrist position, metres, along the tracker axes, fingers in
        :data:`kb.vocabulary.FINGERS` order (kept for comparison with
        :func:`fingertips_in_wrist`; see the module notes).
    """
    wrist = frame.loc[:, ["wrist_x", "wrist_y", "wrist_z"]].to_numpy(dtype=np.float64)
    tips = np.stack([frame.loc[:, [f"{f}_x", f"{f}_y", f"{f}_z"]].to_numpy(dtype=np.float64)
                     for f in FINGERS], axis=1)
    return tips - wrist[:, None, :]
