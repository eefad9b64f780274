"""Input checks shared by every package: one function per kind of array (numpy only).

Each ``check_*`` coerces, validates and returns (pytransform3d's ``check_transform`` style),
raising a one-line ``ValueError`` that says what shape it wanted and what it got.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["check_points", "check_positive", "check_positive_int"]


def check_points(points: ArrayLike, name: str = "points", *, min_points: int = 0,
                 finite: bool = True, what: str | None = None) -> NDArray[np.float64]:
    """Return ``points`` as a float64 array of shape (n, 3) or raise ``ValueError``.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Points (m), one per row.
    name : str
        What the message calls the argument (``"points"``, ``"point_sets[2]"``).
    min_points : int
        The fewest rows accepted.
    finite : bool
        Refuse NaN and inf coordinates (False: the caller filters them).
    what : str or None
        What needs ``min_points`` points, for that message (``"a plane fit"``);
        ``name`` by default.

    Returns
    -------
    ndarray, shape (n, 3), float64
        ``points`` itself when it already is such an array, else a converted copy.

    Raises
    ------
    ValueError
        Not (n, 3), fewer than ``min_points`` rows, or (``finite``) a NaN or inf.
    """
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3), got {arr.shape}")
    if len(arr) < min_points:
        noun = "point" if min_points == 1 else "points"
        raise ValueError(f"{what or name} needs at least {min_points} {noun}, got {len(arr)}")
    if finite and not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, found NaN or inf; drop them first "
                         "(graspkb.decomposition.remove_nonfinite)")
    return arr


def check_positive(value: float, name: str, hint: str = "") -> float:
    """Return ``value`` as a finite float > 0 or raise ``ValueError``.

    Parameters
    ----------
    value : float
        The number to check.
    name : str
        What the message calls it.
    hint : str
        Appended to "must be a positive number" (the unit, an example: ``" in metres"``).

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    ValueError
        ``value`` is zero, negative, NaN or infinite.
    """
    v = float(value)
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be a positive number{hint}, got {value!r}")
    return v


def check_positive_int(value: int, name: str) -> int:
    """Return ``value`` as an int >= 1 or raise ``ValueError`` (a bool is refused).

    Parameters
    ----------
    value : int
        The count to check (an integral float passes).
    name : str
        What the message calls it.

    Returns
    -------
    int
        ``value`` as an int.

    Raises
    ------
    ValueError
        ``value`` is a bool, not integral, or below 1.
    """
    if isinstance(value, (bool, np.bool_)) or int(value) != value or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)
