"""XYZ / CSV / TXT clouds: rows of numbers, an optional header line naming the columns,
optional ``r g b`` columns (0-255, or 0-1 floats)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from .arrays import Colors, Points, to_uint8
from .tables import numeric_table, split_words

__all__ = ["read_text"]

logger = logging.getLogger(__name__)


def read_text(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    """Read a text cloud: whitespace, comma or semicolon separated numbers.

    An optional first line names the columns (``x y z`` and optionally ``r g b`` or
    ``red green blue``); without it, the first three columns are x y z and a sixth-column
    table carries colour. ``#`` and ``//`` lines are comments.

    Parameters
    ----------
    path : Path
        An ``.xyz``, ``.csv`` or ``.txt`` file.
    n_points, seed
        Unused (the signature of every reader): a cloud is read as it is.

    Returns
    -------
    points : ndarray, shape (n, 3), float64
        In the file's units; NaN rows kept (``load_cloud`` drops them).
    colors : ndarray, shape (n, 3), uint8, or None
        RGB 0-255 (or 0-1 floats, or 16-bit integers, rescaled) when there are colour
        columns.

    Raises
    ------
    ValueError
        An empty file, a bad row (naming its line) or a header without x, y, z.
    """
    del n_points, seed
    text = path.read_text(encoding="utf-8", errors="replace")

    def numbered() -> list[tuple[int, str]]:
        pairs = [(k, ln) for k, ln in enumerate(text.splitlines(), start=1)
                 if ln.strip() and not ln.lstrip().startswith(("#", "//"))]
        return pairs[1:] if names is not None else pairs

    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith(
        ("#", "//"))]
    if not lines:
        raise ValueError(f"{path}: the cloud is empty (0 points); check the file or export")
    delimiter = "," if "," in lines[0] else (";" if ";" in lines[0] else None)
    names: list[str] | None = None
    first = split_words(lines[0], delimiter)
    try:
        [float(w) for w in first]
    except ValueError:
        names = [w.strip().strip('"').lower() for w in first]
        lines = lines[1:]
    if not lines:
        raise ValueError(f"{path}: the cloud is empty (only a header line)")
    table = numeric_table(path, lines, numbered, None if names is None else len(names), delimiter)
    ncols = table.shape[1]
    if names is not None:
        try:
            xyz = [names.index(c) for c in "xyz"]
        except ValueError:
            raise ValueError(f"{path}: the header line names no x, y and z columns") from None
        rgb = next(([names.index(c) for c in trio] for trio in (("r", "g", "b"),
                    ("red", "green", "blue")) if all(c in names for c in trio)), None)
    else:
        if ncols < 3:
            raise ValueError(f"{path}: a text cloud needs at least 3 columns (x y z), "
                             f"got {ncols}")
        xyz = [0, 1, 2]
        # Without a header, only the unambiguous x y z r g b layout carries colour.
        rgb = [3, 4, 5] if ncols == 6 else None
        if ncols not in (3, 6):
            logger.info("%s: %d columns without a header; reading x y z from the first "
                        "three and ignoring the rest", path, ncols)
    points = np.ascontiguousarray(table[:, xyz])
    colors = None
    if rgb is not None:
        cols = table[:, rgb]
        integral = (np.isfinite(cols).all() and np.all(cols == np.rint(cols))
                    and 1 < cols.max() <= 65535 and cols.min() >= 0)
        colors = to_uint8(cols.astype(np.int64) if integral else cols, str(path))
    return points, colors
