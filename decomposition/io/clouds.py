"""``load_cloud`` and ``save_cloud``: the reader or writer chosen by the file's suffix, and
what every load does after its reader (non-finite rows, ``scale``, the unit warning)."""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb.constants import MESH_SAMPLE_POINTS, UNIT_WARNING_EXTENT

from .arrays import Colors, Points, to_uint8
from .meshes import MESH_EXTENSIONS, read_mesh
from .numpy_files import read_numpy
from .pcd import read_pcd, write_pcd
from .ply import read_ply, write_ply
from .text import read_text
from .units import guess_extent

__all__ = ["load_cloud", "save_cloud", "CLOUD_EXTENSIONS", "SUPPORTED_EXTENSIONS"]

logger = logging.getLogger(__name__)

Reader = Callable[..., tuple[Points, Colors | None]]  # (path, *, n_points, seed)

# The one list of point-cloud formats: a suffix is a cloud format iff it has a reader here
# (a .ply is read by read_ply, which samples it when it has faces: it is a mesh format too).
_CLOUD_READERS: dict[str, Reader] = {
    ".ply": read_ply,
    ".pcd": read_pcd,
    ".xyz": read_text,
    ".csv": read_text,
    ".txt": read_text,
    ".npy": read_numpy,
    ".npz": read_numpy,
}
CLOUD_EXTENSIONS = tuple(_CLOUD_READERS)
SUPPORTED_EXTENSIONS = tuple(dict.fromkeys(CLOUD_EXTENSIONS + MESH_EXTENSIONS))
_SUPPORTED_TEXT = ", ".join(SUPPORTED_EXTENSIONS)
_READERS: dict[str, Reader] = {**dict.fromkeys(MESH_EXTENSIONS, read_mesh), **_CLOUD_READERS}
_WRITERS = {".ply": write_ply, ".pcd": write_pcd}


def load_cloud(
    path: str | os.PathLike[str],
    *,
    n_points: int = MESH_SAMPLE_POINTS,
    seed: int | None = 0,
    scale: float | None = None,
    drop_nonfinite: bool = True,
) -> tuple[Points, Colors | None]:
    """Read a point cloud (or sample a mesh) from a file.

    Parameters
    ----------
    path : str or PathLike
        A ``.ply .pcd .xyz .csv .txt .npy .npz`` cloud or an ``.obj .stl .off .glb`` mesh
        (a ``.ply`` with faces is a mesh too).
    n_points : int
        Number of surface points sampled from a mesh (area-weighted); ignored for clouds.
    seed : int or None
        Seed of the mesh sampling.
    scale : float or None
        Factor applied to the coordinates after reading (``0.001`` for millimetres).
    drop_nonfinite : bool
        Drop the rows with a NaN or inf coordinate (default); False keeps them, for a
        caller that reports them (``graspkb info``, ``graspkb clean``:
        :func:`decomposition.cleaning.remove_nonfinite`).

    Returns
    -------
    points : ndarray, shape (n, 3), float64
        Finite points (every row of the file with ``drop_nonfinite=False``), in the file's
        units times ``scale`` (metres expected).
    colors : ndarray, shape (n, 3), uint8, or None
        Per-point RGB when the file has colour (None for sampled meshes).

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        Unknown extension, malformed or truncated header, header/body point-count mismatch,
        empty cloud, all points non-finite, bad ``scale`` or ``n_points``.

    Notes
    -----
    Non-finite points (NaN holes of organised sensor clouds) are dropped unless
    ``drop_nonfinite`` is False; a file with none finite is refused either way. A cloud whose
    largest extent exceeds ``UNIT_WARNING_EXTENT`` (3 m) is probably in millimetres: a
    warning says how to rescale.
    """
    path = Path(path)
    factor = _check_scale(scale)
    if not path.exists():
        raise FileNotFoundError(f"point cloud file not found: {path}")
    if path.is_dir():
        raise ValueError(f"{path} is a directory, expected a point cloud or mesh file")
    ext = path.suffix.lower()
    reader = _READERS.get(ext)
    if reader is None:
        raise ValueError(
            f"{path}: unknown point cloud extension {ext or '(none)'!r}; "
            f"supported: {_SUPPORTED_TEXT}"
        )
    # A damaged float can be a signalling NaN, whose conversion to float64 sets the
    # "invalid" flag, and coordinates near 1e308 overflow the finiteness sum and the extent:
    # a NaN like any other (dropped), an infinite extent (warned of), not numpy warnings.
    with np.errstate(invalid="ignore", over="ignore"):
        try:
            points, colors = reader(path, n_points=n_points, seed=seed)
        except MemoryError:
            raise ValueError(f"{path}: too large to load into this machine's memory "
                             f"({path.stat().st_size} bytes); crop or subsample it "
                             "first") from None
        if points.dtype != np.float64 or points.ndim != 2 or points.shape[1] != 3 or (
                colors is not None and (colors.dtype != np.uint8
                                        or colors.shape != points.shape)):
            raise ValueError(f"{path}: read {points.shape} points, expected (n, 3)")  # a bug
        return _finish(path, points, colors, factor, drop_nonfinite=drop_nonfinite)


def save_cloud(
    path: str | os.PathLike[str],
    points: ArrayLike,
    colors: ArrayLike | None = None,
    ascii: bool = False,
) -> Path:
    """Write a point cloud as PLY or PCD, chosen by the extension.

    Parameters
    ----------
    path : str or PathLike
        ``.ply`` (binary little-endian by default) or ``.pcd`` (binary by default).
    points : array_like, shape (n, 3)
        Finite coordinates (written as float32, as sensors and PCL do: about 1e-7 relative
        rounding).
    colors : array_like, shape (n, 3), optional
        RGB, uint8 0-255 (or floats in [0, 1]).
    ascii : bool
        Write the text variant of the format.

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    OSError
        The file cannot be written (a full disk), naming ``path``; the file is replaced
        whole or not at all (:func:`kb.files.atomic_write`), so a failed write leaves the
        previous file as it was.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in _WRITERS:
        raise ValueError(f"{path}: save_cloud writes .ply or .pcd, got {ext or '(none)'!r}")
    pts = _check_points(points, "points")
    if not np.isfinite(pts).all():
        raise ValueError("points must be finite to be saved; drop them first with "
                         "graspkb.decomposition.cleaning.remove_nonfinite")
    cols = None if colors is None else _check_colors(colors, len(pts))
    try:
        _WRITERS[ext](path, pts, cols, ascii)
    except OSError as exc:  # a device written directly (/dev/full): name the destination
        if exc.filename is None:
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
        raise
    return path


def _check_scale(scale: float | None) -> float | None:
    if scale is None:
        return None
    value = float(scale)
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"scale must be a positive number (e.g. 0.001 for millimetres), "
                         f"got {scale!r}")
    return value


def _check_points(points: ArrayLike, name: str) -> Points:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3), got {pts.shape}")
    if len(pts) == 0:
        raise ValueError(f"{name} is empty (0 points)")
    return pts


def _check_colors(colors: ArrayLike, n: int) -> Colors:
    cols = np.asarray(colors)
    if cols.shape != (n, 3):
        raise ValueError(f"colors must have shape ({n}, 3) like points, got {cols.shape}")
    return to_uint8(cols, "colors")


def _finish(
    path: Path, points: Points, colors: Colors | None, scale: float | None, *,
    drop_nonfinite: bool = True,
) -> tuple[Points, Colors | None]:
    n = len(points)
    if n == 0:
        raise ValueError(f"{path}: the cloud is empty (0 points); check the file or export")
    # A sum is finite iff every term is (an overflow only sends us to the exact test); it
    # costs half of np.isfinite over the array.
    finite: NDArray[np.bool_] | np.bool_ | None  # all(axis=1) of an (n, 3) array: (n,)
    if not np.isfinite(points.sum()):
        finite = np.isfinite(points).all(axis=1)
        n_finite = int(np.count_nonzero(finite))
        if n_finite == 0:
            raise ValueError(f"{path}: all {n} points are non-finite (NaN or inf); "
                             "the export holds no valid measurement")
        if drop_nonfinite:
            logger.info("%s: dropped %d non-finite points of %d", path, n - n_finite, n)
            points = points[finite]
            colors = None if colors is None else colors[finite]
            finite = None
    else:
        finite = None
    if scale is not None:
        points *= scale  # points is always a fresh array here
    extent = guess_extent(points if finite is None else points[finite])
    if extent > UNIT_WARNING_EXTENT:
        logger.warning(
            "%s: cloud extent %.4g exceeds %g m, so it is probably in millimetres; "
            "rescale with --scale 0.001 (Python: load_cloud(..., scale=0.001))",
            path, extent, UNIT_WARNING_EXTENT,
        )
    return points, colors
