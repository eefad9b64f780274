"""Unit and frame checks of a loaded cloud: millimetres instead of metres, a table still in
the cloud, a camera frame instead of the world frame."""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import ArrayLike

from graspkb.kb import constants as C
from graspkb.kb.constants import UNIT_WARNING_EXTENT

from .arrays import Points

__all__ = ["guess_extent", "check_metres", "lowest_point_on_table", "check_table_frame"]

logger = logging.getLogger(__name__)

# Points the unit check estimates the extent from (an even subset).
_UNIT_CHECK_POINTS = 4096


def guess_extent(points: Points) -> float:
    """The largest axis-aligned extent of a cloud (m), from an even subset of its points.

    For the unit check (millimetres vs metres is a factor 1000, so a guess is enough): the
    subset keeps it off the load and query times. Column-wise: numpy's axis-0 reduction
    over (n, 3) is several times slower.

    Parameters
    ----------
    points : ndarray, shape (n, 3), n >= 1
        Metres (any frame).

    Returns
    -------
    float
        The largest of the three axis-aligned extents of the subset (m); inf or NaN when
        the subset holds a non-finite coordinate.
    """
    subset = points[::max(1, len(points) // _UNIT_CHECK_POINTS)]
    return max(float(subset[:, j].max() - subset[:, j].min()) for j in range(3))


def check_metres(points: ArrayLike) -> float:
    """Refuse a cloud too large to be an object in metres; return its extent (m).

    The unit check of a decomposition and of a query (``load_cloud`` only warns): a cloud
    spanning more than ``UNIT_WARNING_EXTENT`` is in millimetres, or a whole scene.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Metres; rows with a non-finite coordinate are ignored.

    Returns
    -------
    float
        The largest axis-aligned extent, from :func:`guess_extent`.

    Raises
    ------
    ValueError
        The extent is above ``UNIT_WARNING_EXTENT``, with the two fixes.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got {pts.shape}")
    extent = guess_extent(pts) if len(pts) else 0.0
    if not np.isfinite(extent):  # a NaN or inf row in the subset: measure the finite ones
        finite = pts[np.isfinite(pts).all(axis=1)]
        extent = guess_extent(finite) if len(finite) else 0.0
    if extent > UNIT_WARNING_EXTENT:
        raise ValueError(f"the cloud spans {extent:.4g} m, more than {UNIT_WARNING_EXTENT:g} "
                         "m: in millimetres, scale it by 0.001 (--scale 0.001); a whole "
                         "scene, crop it to the object (graspkb clean)")
    return extent


def lowest_point_on_table(low: float) -> bool:
    """Whether a cloud's lowest z is where an object on the table top z = 0 has it.

    Parameters
    ----------
    low : float
        The cloud's lowest z, metres, world frame.

    Returns
    -------
    bool
        True when ``low`` is at most ``FRAME_WARNING_HEIGHT`` above the table top and
        ``FRAME_WARNING_DEPTH`` below it.
    """
    return -C.FRAME_WARNING_DEPTH <= low <= C.FRAME_WARNING_HEIGHT


def check_table_frame(pts: Points) -> None:
    """Warn when a world-frame object cloud does not look like one.

    Two warnings (``logging``, nothing raised): most of it on z = 0 over a table's width
    (its table is still in it), or its lowest point far above or below the table top z = 0
    (another frame, a camera's).

    Parameters
    ----------
    pts : ndarray, shape (n, 3), n >= 1
        Finite points, metres, world frame (z up, table top at z = 0).
    """
    on_table = np.abs(pts[:, 2]) <= C.PLANE_DISTANCE_THRESHOLD
    share = float(np.count_nonzero(on_table)) / len(pts)
    if share > C.TABLE_WARNING_FRACTION:
        width = float(np.ptp(pts[on_table, :2], axis=0).max())
        if width > C.TABLE_WARNING_WIDTH:
            logger.warning("%.0f %% of the cloud lies on the table plane z = 0, %.2f m wide: "
                           "it still holds the table; remove it first (graspkb clean "
                           "--remove-table)", 100.0 * share, width)
    low = float(pts[:, 2].min())
    if not lowest_point_on_table(low):
        logger.warning("the cloud's lowest point is %.3f m %s the table top: graspkb "
                       "expects the world frame, z up, with the table at z = 0, which its "
                       "table rules and top/side approaches assume (a camera-frame scan with "
                       "its table: graspkb clean --level)", abs(low),
                       "above" if low > 0 else "below")
