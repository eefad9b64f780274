"""From what a reader parsed to what ``load_cloud`` returns: float64 points, uint8 colours."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Points", "Colors", "to_uint8", "fields_to_points", "fields_to_colors"]

Points = NDArray[np.float64]
Colors = NDArray[np.uint8]


def to_uint8(cols: NDArray[Any], what: str) -> Colors:
    """Colour channels as uint8.

    Integers 0-255 are kept, 16-bit channels rescaled, floats in [0, 1] (or 0-255 floats)
    mapped to 0-255.

    Parameters
    ----------
    cols : ndarray, shape (n, 3)
        RGB of any numeric dtype.
    what : str
        The file or argument, for the message.

    Returns
    -------
    ndarray, shape (n, 3), uint8

    Raises
    ------
    ValueError
        Non-finite, negative or too large values.
    """
    if cols.dtype == np.uint8:
        return np.ascontiguousarray(cols)
    if cols.size == 0:
        return np.zeros(cols.shape, dtype=np.uint8)
    values = cols.astype(np.float64, copy=False)
    if not np.isfinite(values).all():
        raise ValueError(f"{what}: colour values must be finite")
    hi = values.max()
    if values.min() < 0:
        raise ValueError(f"{what}: colour values must be >= 0, got min {values.min():g}")
    if np.issubdtype(cols.dtype, np.floating) and hi <= 1.0:
        values = values * 255.0
    elif hi > 255:
        if np.issubdtype(cols.dtype, np.integer) and hi <= 65535:
            values = values * (255.0 / 65535.0)  # 16-bit channels
        else:
            raise ValueError(f"{what}: colour values must be 0-255 (or 0-1 floats), "
                             f"got max {hi:g}")
    return np.rint(values).astype(np.uint8)


def fields_to_points(arr: NDArray[Any], names: tuple[str, str, str]) -> Points:
    """Three numeric fields of a record array as points.

    Parameters
    ----------
    arr : structured ndarray, shape (n,)
        The records as read (any byte order).
    names : tuple of 3 str
        The x, y and z fields.

    Returns
    -------
    ndarray, shape (n, 3), float64
        A fresh C-contiguous array, in the file's units.
    """
    if len({arr.dtype[name] for name in names}) == 1:
        # One strided conversion pass over a uniform (n, 3) view of the three fields.
        from numpy.lib.recfunctions import structured_to_unstructured

        return structured_to_unstructured(arr[list(names)], dtype=np.float64, copy=True)
    points = np.empty((len(arr), 3), dtype=np.float64)
    for j, name in enumerate(names):
        points[:, j] = arr[name]
    return points


def fields_to_colors(arr: NDArray[Any], names: tuple[str, str, str], path: Path) -> Colors:
    """Three colour fields of a record array as uint8 RGB (:func:`to_uint8`).

    Parameters
    ----------
    arr : structured ndarray, shape (n,)
        The records as read.
    names : tuple of 3 str
        The red, green and blue fields.
    path : Path
        The file, for the message.

    Returns
    -------
    ndarray, shape (n, 3), uint8
    """
    first = arr[names[0]]
    cols = np.empty((len(arr), 3), dtype=first.dtype)
    for j, name in enumerate(names):
        cols[:, j] = arr[name]
    return to_uint8(cols, str(path))
