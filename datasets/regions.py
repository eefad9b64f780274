"""The top / middle / bottom regions of core Eq. 6 along an object's major axis (Eq. 2).

Ground truth for the everyday objects and the demonstrations: the slabs are computed from
exact mesh bounds, independently of ``decomposition.segmentation``, whose output they test.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants

__all__ = ["AXIS_NAMES", "major_axis", "region_bounds", "region_labels"]

AXIS_NAMES = ("x", "y", "z")


def major_axis(extents: ArrayLike) -> int:
    """Index of the major axis (core Eq. 2): the largest extent; ties go to z, then x, then y.

    The tie order is that of ``decomposition.segmentation``; the tolerance is 0.1 mm
    because a faceted sphere's extents differ by a few hundredths of a millimetre. The
    ground truth here is computed from the exact mesh bounds on purpose, independently of
    the segmentation code it is used to test.

    Parameters
    ----------
    extents : array_like, shape (3,)
        Extents along x, y, z, m.

    Returns
    -------
    int
        0, 1 or 2.
    """
    ext = np.asarray(extents, dtype=float)
    best = ext.max()
    for axis in (2, 0, 1):
        if ext[axis] >= best - 1e-4:
            return axis
    raise AssertionError("unreachable")


def region_bounds(lo: float, hi: float) -> dict[str, tuple[float, float]]:
    """The region slabs of core Eq. 6 along the major axis, ``{region: (low, high)}``.

    Parameters
    ----------
    lo, hi : float
        Minimum and maximum coordinate of the object along its major axis, m.

    Returns
    -------
    dict of str to tuple of float
        ``top``, ``middle`` and ``bottom`` (7 cm or longer: quarters and the middle half),
        ``top`` and ``bottom`` halves (5 to 7 cm) or ``whole``; (low, high) in m.
    """
    length = hi - lo
    if length >= constants.SEGMENT_THREE_PARTS_MIN_LENGTH:  # Eq. 6, first case; Eqs. 7-8
        b = length / 4.0
        return {"top": (hi - b, hi), "middle": (lo + b, hi - b), "bottom": (lo, lo + b)}
    if length >= constants.SEGMENT_TWO_PARTS_MIN_LENGTH:  # Eq. 6, second case: two halves
        b = length / 2.0
        return {"top": (hi - b, hi), "bottom": (lo, lo + b)}
    return {"whole": (lo, hi)}  # Eq. 6, third case: one segment


def region_labels(coords: ArrayLike, bounds: Mapping[str, tuple[float, float]]) -> NDArray[np.str_]:
    """Region of each coordinate along the major axis (Eqs. 3-5).

    Parameters
    ----------
    coords : array_like, shape (...)
        Coordinates along the major axis, m.
    bounds : mapping of str to tuple of float
        From :func:`region_bounds`.

    Returns
    -------
    ndarray of str, shape (...)
        A coordinate on a boundary belongs to the end region (``top`` or ``bottom``).
    """
    c = np.asarray(coords, dtype=float)
    if "whole" in bounds:
        return np.full(c.shape, "whole", dtype="<U6")
    top_lo = bounds["top"][0]
    bottom_hi = bounds["bottom"][1]
    out = np.full(c.shape, "middle" if "middle" in bounds else "bottom", dtype="<U6")
    out[c >= top_lo] = "top"  # Eq. 3
    out[c <= bottom_hi] = "bottom"  # Eq. 4
    return out
