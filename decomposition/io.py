"""Point-cloud and mesh file I/O.

:func:`load_cloud` reads any supported file into ``points (n, 3) float64`` (metres) and
``colors (n, 3) uint8 | None``; :func:`save_cloud` writes PLY and PCD, whole or not at
all (:func:`kb.files.atomic_write`). Point-cloud formats (PLY, PCD) are parsed here with
``numpy.fromfile`` over a structured dtype, which costs about as much as reading the
bytes; meshes (OBJ, STL, OFF, PLY with faces; GLB through trimesh) are parsed here too and
sampled uniformly over their surface (:func:`sample_mesh`).

Supported point-cloud formats:

- PLY: ``ascii``, ``binary_little_endian``, ``binary_big_endian``; a ``vertex`` element
  with ``x y z`` and optional colour ``red green blue`` (or ``r g b``, ``diffuse_red …``)
  as integers 0-255 or floats 0-1. A PLY with a non-empty ``face`` element is a mesh.
- PCD (PCL v0.7): ``DATA ascii``, ``binary`` and ``binary_compressed`` (LZF); fields
  ``x y z`` (COUNT 1) and optional ``rgb``/``rgba`` packed in a float or unsigned int;
  other fields, of any COUNT, are skipped.
- XYZ / CSV / TXT: whitespace or comma separated, an optional header line naming the
  columns, optional ``r g b`` columns (0-255, or 0-1 floats).
- NPY / NPZ: an ``(n, 3)`` or ``(n, 6)`` array of floats or integers (the last three
  columns colour), or a record array with ``x y z`` (and ``red green blue``) fields; an
  NPZ holds ``points`` (and optionally ``colors``) or a single array. Never a pickle.

Damaged or hostile files: every reader reads its header first and checks what it declares
against the file's size before allocating anything for it (see "reading limits" below:
LZF at most 88-fold, an NPZ member at most 64 times the file), and refuses a bad file with
a one-line ``ValueError`` that names the file and the line or field at fault, without
repeating the file's own words.
"""

from __future__ import annotations

import logging
import os
import re
import struct
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.kb.constants import MESH_SAMPLE_POINTS, UNIT_WARNING_EXTENT
from graspkb.kb.files import atomic_write

__all__ = [
    "load_cloud",
    "save_cloud",
    "sample_mesh",
    "lzf_decompress",
    "guess_extent",
    "check_metres",
    "check_table_frame",
    "lowest_point_on_table",
    "CLOUD_EXTENSIONS",
    "MESH_EXTENSIONS",
    "SUPPORTED_EXTENSIONS",
]

logger = logging.getLogger(__name__)

Points = NDArray[np.float64]
Colors = NDArray[np.uint8]

CLOUD_EXTENSIONS = (".ply", ".pcd", ".xyz", ".csv", ".txt", ".npy", ".npz")
MESH_EXTENSIONS = (".obj", ".stl", ".off", ".glb", ".ply")
SUPPORTED_EXTENSIONS = tuple(dict.fromkeys(CLOUD_EXTENSIONS + MESH_EXTENSIONS))
_SUPPORTED_TEXT = ", ".join(SUPPORTED_EXTENSIONS)

# PLY scalar types (both the original names and the sized aliases of the spec).
_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
# Points the unit check estimates the extent from (an even subset).
_UNIT_CHECK_POINTS = 4096
_PLY_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
# Colour property triples, first match wins.
_COLOR_NAMES = (("red", "green", "blue"), ("r", "g", "b"),
                ("diffuse_red", "diffuse_green", "diffuse_blue"))


# --------------------------------------------------------------------------- public API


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
    if ext not in (".ply", ".pcd"):
        raise ValueError(f"{path}: save_cloud writes .ply or .pcd, got {ext or '(none)'!r}")
    pts = _check_points(points, "points")
    if not np.isfinite(pts).all():
        raise ValueError("points must be finite to be saved; drop them first with "
                         "graspkb.decomposition.cleaning.remove_nonfinite")
    cols = None if colors is None else _check_colors(colors, len(pts))
    try:
        (_write_ply if ext == ".ply" else _write_pcd)(path, pts, cols, ascii)
    except OSError as exc:  # a device written directly (/dev/full): name the destination
        if exc.filename is None:
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
        raise
    return path


def sample_mesh(
    mesh_or_path: Any, n: int = MESH_SAMPLE_POINTS, seed: int | None = 0
) -> Points:
    """Sample points uniformly over a triangle mesh's surface (area-weighted).

    Parameters
    ----------
    mesh_or_path : trimesh.Trimesh, str or PathLike
        A mesh (anything with ``vertices`` and triangle ``faces``), or a mesh file
        (OBJ, STL, OFF, GLB, PLY).
    n : int
        Number of points.
    seed : int or None
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    ndarray, shape (n, 3), float64

    Raises
    ------
    ValueError
        A mesh without faces, of zero area or with non-finite vertices; a damaged file
        (one line naming it, as :func:`load_cloud`).
    """
    n = _check_n_points(n)
    if isinstance(mesh_or_path, (str, os.PathLike)):
        path = Path(mesh_or_path)
        if not path.exists():
            raise FileNotFoundError(f"mesh file not found: {path}")
        try:
            tri = _file_mesh(path)[1]
        except MemoryError:
            raise ValueError(f"{path}: too large to load into this machine's memory "
                             f"({path.stat().st_size} bytes)") from None
        return _sample_file_mesh(path, np.empty((0, 3, 3)) if tri is None else tri, n,
                                 seed)[0]
    vertices = np.asarray(mesh_or_path.vertices, dtype=np.float64)
    faces = np.asarray(getattr(mesh_or_path, "faces", ()), dtype=np.int64)  # a PointCloud
    return _sample_triangles(vertices[faces].reshape(-1, 3, 3), n, seed)


def lzf_decompress(data: bytes, expected_size: int) -> bytes:
    """Decompress LZF data (liblzf format, as PCD ``binary_compressed`` uses).

    A control byte ``c < 32`` starts a literal run of ``c + 1`` bytes; otherwise
    ``c >> 5`` is the back-reference length minus 2 (7 means one more length byte follows)
    and the low five bits with the next byte give the offset minus 1.

    Raises
    ------
    ValueError
        Corrupt input (a reference before the start, a run past the end, wrong size), or
        an ``expected_size`` that no LZF data of this length can reach (88 bytes out per
        byte in: see ``_LZF_MAX_EXPANSION``), refused before it is allocated.
    """
    if expected_size < 0 or expected_size > _LZF_MAX_EXPANSION * len(data):
        raise ValueError(f"corrupt LZF data: {len(data)} bytes cannot decompress to "
                         f"{expected_size} (LZF expands at most {_LZF_MAX_EXPANSION}-fold)")
    src = memoryview(data)
    out = bytearray(expected_size)
    ip = op = 0
    n_in = len(src)
    while ip < n_in:
        ctrl = src[ip]
        ip += 1
        if ctrl < 32:  # literal run
            length = ctrl + 1
            if ip + length > n_in or op + length > expected_size:
                raise ValueError("corrupt LZF data: literal run past the end")
            out[op:op + length] = src[ip:ip + length]
            ip += length
            op += length
            continue
        length = ctrl >> 5
        if length == 7:
            if ip >= n_in:
                raise ValueError("corrupt LZF data: truncated back-reference")
            length += src[ip]
            ip += 1
        if ip >= n_in:
            raise ValueError("corrupt LZF data: truncated back-reference")
        ref = op - ((ctrl & 0x1F) << 8) - src[ip] - 1
        ip += 1
        length += 2
        if ref < 0 or op + length > expected_size:
            raise ValueError("corrupt LZF data: back-reference outside the output")
        if ref + length <= op:  # no overlap: one slice copy
            out[op:op + length] = out[ref:ref + length]
        else:  # overlapping run (a repeated pattern): copy the period repeatedly
            period = op - ref
            chunk = bytes(out[ref:op])
            reps = -(-length // period)
            out[op:op + length] = (chunk * reps)[:length]
        op += length
    if op != expected_size:
        raise ValueError(f"corrupt LZF data: {op} bytes decompressed, expected {expected_size}")
    return bytes(out)


# --------------------------------------------------------------------------- validation


def _check_scale(scale: float | None) -> float | None:
    if scale is None:
        return None
    value = float(scale)
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"scale must be a positive number (e.g. 0.001 for millimetres), "
                         f"got {scale!r}")
    return value


def _check_n_points(n: int) -> int:
    if isinstance(n, (bool, np.bool_)) or int(n) != n or n < 1:
        raise ValueError(f"n_points must be a positive integer, got {n!r}")
    return int(n)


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
    return _to_uint8(cols, "colors")


def _to_uint8(cols: NDArray[Any], what: str) -> Colors:
    """Colour channels as uint8: integers 0-255 kept, 16-bit rescaled, floats in [0, 1]
    (or 0-255 floats) mapped to 0-255."""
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


def guess_extent(points: Points) -> float:
    """The largest axis-aligned extent of a cloud (m), from an even subset of its points.

    For the unit check (millimetres vs metres is a factor 1000, so a guess is enough): the
    subset keeps it off the load and query times. Column-wise: numpy's axis-0 reduction
    over (n, 3) is several times slower.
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
    """Whether a cloud's lowest z (m) is where an object on the table top z = 0 has it:
    at most FRAME_WARNING_HEIGHT above it and FRAME_WARNING_DEPTH below it."""
    return -C.FRAME_WARNING_DEPTH <= low <= C.FRAME_WARNING_HEIGHT


def check_table_frame(pts: Points) -> None:
    """Warn when a world-frame object cloud (finite, (n, 3), m) does not look like one: most
    of it on z = 0 over a table's width (its table is still in it), or its lowest point
    far above or below the table top z = 0 (another frame, a camera's)."""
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


def _finish(
    path: Path, points: Points, colors: Colors | None, scale: float | None, *,
    drop_nonfinite: bool = True,
) -> tuple[Points, Colors | None]:
    n = len(points)
    if n == 0:
        raise ValueError(f"{path}: the cloud is empty (0 points); check the file or export")
    # A sum is finite iff every term is (an overflow only sends us to the exact test); it
    # costs half of np.isfinite over the array.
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


def _fields_to_points(arr: NDArray[Any], names: tuple[str, str, str]) -> Points:
    if len({arr.dtype.fields[name][0] for name in names}) == 1:
        # One strided conversion pass over a uniform (n, 3) view of the three fields.
        from numpy.lib.recfunctions import structured_to_unstructured

        return structured_to_unstructured(arr[list(names)], dtype=np.float64, copy=True)
    points = np.empty((len(arr), 3), dtype=np.float64)
    for j, name in enumerate(names):
        points[:, j] = arr[name]
    return points


def _fields_to_colors(arr: NDArray[Any], names: tuple[str, str, str], path: Path) -> Colors:
    first = arr[names[0]]
    cols = np.empty((len(arr), 3), dtype=first.dtype)
    for j, name in enumerate(names):
        cols[:, j] = arr[name]
    return _to_uint8(cols, str(path))


# --------------------------------------------------------------------------- reading limits
#
# Every reader reads a header before its body and checks what the header declares against
# the size of the file before it allocates anything for it, so a damaged or hostile file
# (a 136-byte PCD claiming 4 GiB) is refused in microseconds. Error messages say which
# line or field is wrong and never repeat the file's own words (only numbers graspkb
# parsed, and names from the format's own vocabulary).

# A header longer than this is not one (real PLY and PCD headers take a few KiB): reading
# stops there instead of scanning a whole binary file for an end marker.
_MAX_HEADER_BYTES = 1 << 20
# LZF's largest expansion: its longest back-reference (control byte 7 << 5 with an extra
# length byte 255 and an offset byte: 3 input bytes) writes 7 + 255 + 2 = 264 bytes, and a
# literal run writes fewer bytes than it reads, so c bytes of LZF decompress to at most
# 264 / 3 = 88 c bytes. A binary_compressed PCD claiming more is corrupt, not large.
_LZF_MAX_EXPANSION = 264 // 3
# What a reader may allocate for what a file declares, per byte of the file, plus a
# constant. An uncompressed format must hold every value it declares, and each header
# count is checked against the bytes present (float64 points from 4-byte floats: 2x, from
# 1-byte integers: 8x, from ASCII text: at most 4x), so what can claim more is refused
# past this budget: an NPZ member (deflate can reach 1032x) and a mesh's triangles (216
# bytes each with the sampler's edges: a polygon of many vertices fans out). binary_
# compressed PCD is bounded by the LZF limit above instead (its float64 points: at most
# 2 x 88 bytes per file byte): a mostly-NaN organised cloud can legitimately compress
# past 64-fold.
_MAX_EXPANSION = 64
_ALLOC_SLACK = 1 << 20
# A point record larger than this is no point (PCL's largest descriptor, VFH, is 1.3 KiB).
_MAX_POINT_BYTES = 1 << 20


def _check_budget(path: Path, nbytes: int, file_size: int, what: str) -> None:
    if nbytes > _MAX_EXPANSION * file_size + _ALLOC_SLACK:
        raise ValueError(f"{path}: corrupt file: {what} would need {nbytes} bytes, more than "
                         f"{_MAX_EXPANSION} times the file's {file_size}")


def _read_head(fh: Any, path: Path, find_end: Any, what: str) -> tuple[bytes, int]:
    """Read the start of an open file until ``find_end(data)`` gives the body offset."""
    data = b""
    step = 4096  # most headers fit; a long one is read in growing steps
    while True:
        chunk = fh.read(step)
        data += chunk
        step = min(2 * step, 1 << 18)
        end = find_end(data)
        if end is not None:
            return data, end
        if not chunk:
            raise ValueError(f"{path}: malformed or truncated {what}")
        if len(data) >= _MAX_HEADER_BYTES:
            raise ValueError(f"{path}: malformed {what}: no end within the first "
                             f"{_MAX_HEADER_BYTES} bytes")


def _read_records(fh: Any, dtype: np.dtype, count: int) -> NDArray[Any] | None:
    """``count`` records from the file's position, read straight into their array (one
    copy, no file-descriptor juggling as numpy.fromfile does); None if the file is shorter."""
    arr = np.empty(count, dtype=dtype)
    view = memoryview(arr).cast("B")
    done = 0
    while done < len(view):
        got = fh.readinto(view[done:])
        if not got:
            return None
        done += got
    return arr


def _is_count(word: str) -> bool:
    """A non-negative decimal integer of at most 18 digits (ASCII: str.isdigit also takes
    superscripts and other scripts' digits, which int() refuses)."""
    return word.isascii() and word.isdigit() and len(word) <= 18


def _split_words(line: str, delimiter: str | None) -> list[str]:
    return [w.strip() for w in line.split(delimiter)] if delimiter else line.split()


def _row_error(path: Path, numbered: list[tuple[int, str]], expected: int | None,
               delimiter: str | None = None) -> ValueError:
    """The first bad row of a numeric table, said without repeating its text."""
    for number, line in numbered:
        words = _split_words(line.split("#", 1)[0], delimiter)
        if expected is not None and len(words) != expected:
            return ValueError(f"{path}: line {number} has {len(words)} values, expected "
                              f"{expected}")
        for j, word in enumerate(words, start=1):
            try:
                float(word)
            except ValueError:
                return ValueError(f"{path}: line {number}: value {j} is not a number")
        if expected is None:
            expected = len(words)
    return ValueError(f"{path}: malformed numeric rows (each line must hold the same number "
                      "of decimal numbers)")


def _table(path: Path, lines: list[str], numbered: Any, expected: int | None,
           delimiter: str | None = None) -> NDArray[np.float64]:
    """Rows of numbers as a float64 table; ``numbered()`` gives (line number, text) pairs
    for the message when a row is bad."""
    if not lines:  # loadtxt would warn of no data
        return np.empty((0, expected or 0))
    try:
        table = np.loadtxt(lines, dtype=np.float64, ndmin=2, delimiter=delimiter)
    except ValueError:
        raise _row_error(path, numbered(), expected, delimiter) from None
    if expected is not None and table.shape[1] != expected:
        raise _row_error(path, numbered(), expected, delimiter)
    return table


def _numbered_body(body: str, first_line: int) -> Any:
    return lambda: [(first_line + k, ln) for k, ln in enumerate(body.splitlines())
                    if ln.strip()]


# --------------------------------------------------------------------------- PLY

_PLY_END = re.compile(rb"(?:^|\n)end_header[ \t]*\r?\n")


def _ply_header_end(data: bytes) -> int | None:
    match = _PLY_END.search(data)
    return None if match is None else match.end()


PlyElement = tuple[str, int, list[tuple[str, Any]]]


def _ply_header(path: Path, head: bytes) -> tuple[str, list[PlyElement]]:
    """Parse a PLY header: (format, [(element, count, [(property, type)])])."""
    try:
        text = head.decode("ascii")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: malformed PLY header (not ASCII text)") from None
    fmt = None
    elements: list[PlyElement] = []
    lines = text.splitlines()
    for number, raw in enumerate(lines[1:], start=2):
        words = raw.split()
        if not words or words[0] in ("comment", "obj_info", "end_header"):
            continue
        key = words[0]
        problem = None
        if key == "format":
            fmt = words[1] if len(words) == 3 else None
            if fmt not in _PLY_FORMATS:
                problem = ("unknown format (ascii, binary_little_endian or "
                           "binary_big_endian: 'format ascii 1.0')")
        elif key == "element":
            if len(words) != 3 or not _is_count(words[2]):
                problem = "an element needs a name and a non-negative count"
            else:
                elements.append((words[1], int(words[2]), []))
        elif key == "property":
            if not elements:
                problem = "property before any element"
            elif len(words) == 5 and words[1] == "list":
                count_type = _PLY_TYPES.get(words[2])
                item_type = _PLY_TYPES.get(words[3])
                if count_type is None or count_type[0] == "f" or item_type is None:
                    problem = "a list property needs an integer count type and a known type"
                else:
                    elements[-1][2].append((words[4], ("list", count_type, item_type)))
            elif len(words) == 3 and words[1] in _PLY_TYPES:
                elements[-1][2].append((words[2], _PLY_TYPES[words[1]]))
            else:
                problem = "unknown property type (char, uchar, short, ushort, int, uint, " \
                          "float, double, or list)"
            if problem is None and [p for p, _ in elements[-1][2]].count(
                    elements[-1][2][-1][0]) > 1:
                problem = "the element has two properties of that name"
        else:
            problem = "unknown keyword (format, element, property, comment)"
        if problem:
            raise ValueError(f"{path}: malformed PLY header, line {number}: {problem}")
    if fmt is None:
        raise ValueError(f"{path}: malformed PLY header: no 'format' line")
    return fmt, elements


def _ply_record_size(props: list[tuple[str, Any]]) -> tuple[int, bool]:
    """Bytes of a binary record (the least, with empty lists) and whether it varies."""
    size, varies = 0, False
    for _, kind in props:
        if isinstance(kind, tuple):
            size += np.dtype(kind[1]).itemsize
            varies = True
        else:
            size += np.dtype(kind).itemsize
    return size, varies


def _read_ply(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        start = fh.read(5)
        if not (start.startswith(b"ply\n") or start.startswith(b"ply\r\n")):
            raise ValueError(f"{path}: not a PLY file (it must start with the line 'ply')")
        fh.seek(0)
        head, body_start = _read_head(fh, path, _ply_header_end,
                                      "PLY header: no 'end_header' line")
        fmt, elements = _ply_header(path, head[:body_start])
        endian = _PLY_FORMATS[fmt]
        if any(name == "face" and count > 0 for name, count, _ in elements):
            least = sum(count * _ply_record_size(props)[0] for _, count, props in elements)
            if endian is not None and least > size - body_start:
                raise ValueError(f"{path}: header/body mismatch: the header's elements need "
                                 f"at least {least} bytes but the body holds "
                                 f"{size - body_start}; the file is truncated or its header "
                                 "is wrong")
            fh.seek(body_start)
            tri = _ply_mesh(path, fmt, elements, fh.read(), head.count(b"\n", 0, body_start))
            return _sample_file_mesh(path, tri, n_points, seed)
        names = [e[0] for e in elements]
        if "vertex" not in names:
            raise ValueError(f"{path}: PLY has no 'vertex' element; nothing to read")
        index = names.index("vertex")
        _, count, props = elements[index]
        prop_names = [p[0] for p in props]
        missing = [c for c in "xyz" if c not in prop_names]
        if missing:
            raise ValueError(f"{path}: PLY vertex element lacks properties {missing}; "
                             "a cloud needs x, y, z")
        if any(isinstance(t, tuple) for _, t in props):
            raise ValueError(f"{path}: PLY vertex element has list properties; unsupported")
        color_names = next((c for c in _COLOR_NAMES if all(n in prop_names for n in c)),
                           None)
        if count == 0:
            raise ValueError(f"{path}: the cloud is empty (0 points); check the file or "
                             "export")
        if endian is None:
            fh.seek(body_start)
            arr = _ply_ascii_vertices(path, fh.read(), elements, index,
                                      head.count(b"\n", 0, body_start))
        else:
            offset = body_start
            for n_el, el_props in ((e[1], e[2]) for e in elements[:index]):
                record, varies = _ply_record_size(el_props)
                if n_el and varies:
                    raise ValueError(f"{path}: a PLY element with list properties precedes "
                                     "the vertices; unsupported")
                offset += n_el * record
            dtype = np.dtype([(p, endian + t) for p, t in props])
            available = (size - offset) // dtype.itemsize if size > offset else 0
            is_last = all(n_el == 0 for _, n_el, _ in elements[index + 1:])
            if available < count or (is_last and available > count):
                raise ValueError(
                    f"{path}: header/body mismatch: the header declares {count} vertices but "
                    f"the body holds {available} ({dtype.itemsize} bytes each); the file is "
                    "truncated or its header is wrong"
                )
            fh.seek(offset)
            arr = _read_records(fh, dtype, count)
            if arr is None:
                raise ValueError(f"{path}: truncated PLY body (the file shrank while read)")
    points = _fields_to_points(arr, ("x", "y", "z"))
    colors = None if color_names is None else _fields_to_colors(arr, color_names, path)
    return points, colors


def _ply_ascii_vertices(
    path: Path, body_bytes: bytes, elements: list[PlyElement], index: int, header_lines: int
) -> NDArray[Any]:
    # In ASCII PLY every element instance is one line.
    body = body_bytes.decode("latin-1")
    lines = body.splitlines()
    start = sum(n for _, n, _ in elements[:index])
    _, count, props = elements[index]
    rows = lines[start:start + count]
    is_last = all(n == 0 for _, n, _ in elements[index + 1:])
    extra = [ln for ln in lines[start + count:] if ln.strip()] if is_last else []
    if len(rows) < count or extra:
        found = len(rows) + len(extra)
        raise ValueError(f"{path}: header/body mismatch: the header declares {count} vertices "
                         f"but the body holds {found} lines; the file is truncated or its "
                         "header is wrong")
    first = header_lines + start + 1
    table = _table(path, rows, lambda: list(enumerate(rows, start=first)), len(props))
    dtype = np.dtype([(p, np.float64) for p, _ in props])
    arr = np.empty(count, dtype=dtype)
    for j, (p, _) in enumerate(props):
        arr[p] = table[:, j]
    return arr


def _ply_index_property(props: list[tuple[str, Any]]) -> int | None:
    lists = [j for j, (_, kind) in enumerate(props) if isinstance(kind, tuple)]
    for j in lists:
        if props[j][0] in ("vertex_indices", "vertex_index"):
            return j
    return lists[0] if lists else None


def _ply_mesh(path: Path, fmt: str, elements: list[PlyElement], body: bytes,
              header_lines: int) -> NDArray[np.float64]:
    """The triangles (t, 3, 3) of a PLY with faces."""
    vertices = None
    polys: Any = None
    endian = _PLY_FORMATS[fmt]
    if endian is None:
        lines = body.decode("latin-1").splitlines()
        if sum(n for _, n, _ in elements) > len(lines):
            raise ValueError(f"{path}: header/body mismatch: the header declares "
                             f"{sum(n for _, n, _ in elements)} element lines but the body "
                             f"holds {len(lines)}; the file is truncated or its header is "
                             "wrong")
    pos = 0
    for name, count, props in elements:
        wanted = name in ("vertex", "face")
        if name == "vertex":
            if any(isinstance(t, tuple) for _, t in props) or not all(
                    c in [p for p, _ in props] for c in "xyz"):
                raise ValueError(f"{path}: PLY vertex element needs scalar x, y, z "
                                 "properties")
        if name == "face" and _ply_index_property(props) is None:
            raise ValueError(f"{path}: PLY face element has no vertex index list")
        if endian is None:
            rows = lines[pos:pos + count]
            first = header_lines + pos + 1
            if wanted and name == "vertex":
                table = _table(path, rows, lambda r=rows, f=first: list(enumerate(r, f)),
                               len(props))
                cols = [[p for p, _ in props].index(c) for c in "xyz"]
                vertices = np.ascontiguousarray(table[:, cols])
            elif wanted:
                polys = _ply_ascii_faces(path, rows, first, props)
            pos += count
            continue
        record, varies = _ply_record_size(props)
        if not varies:
            if pos + count * record > len(body):
                raise ValueError(f"{path}: header/body mismatch: the PLY body ends inside "
                                 "an element; the file is truncated or its header is wrong")
            if name == "vertex":
                dtype = np.dtype([(p, endian + t) for p, t in props])
                arr = np.frombuffer(body, dtype=dtype, count=count, offset=pos)
                vertices = _fields_to_points(arr, ("x", "y", "z"))
            pos += count * record
            continue
        faces, pos = _ply_binary_lists(path, body, pos, count, props, endian)
        if name == "face":
            polys = faces
    if vertices is None:
        raise ValueError(f"{path}: PLY has faces but no 'vertex' element")
    return _triangles(path, vertices, polys, "face", len(body))


def _ply_ascii_faces(path: Path, rows: list[str], first: int,
                     props: list[tuple[str, Any]]) -> list[list[int]]:
    index = _ply_index_property(props)
    polys = []
    for number, line in enumerate(rows, start=first):
        words = line.split()
        at = 0
        for j, (_, kind) in enumerate(props):
            if not isinstance(kind, tuple):
                at += 1
                continue
            if at >= len(words) or not _is_count(words[at]):
                raise ValueError(f"{path}: line {number}: a list must start with its length, "
                                 "a non-negative integer")
            k = int(words[at])
            items = words[at + 1:at + 1 + k]
            if len(items) != k:
                raise ValueError(f"{path}: line {number} has {len(items)} list values, its "
                                 f"length says {k}")
            if j == index:
                try:
                    polys.append([int(w) for w in items])
                except ValueError:
                    raise ValueError(f"{path}: line {number}: a vertex index is not an "
                                     "integer") from None
            at += 1 + k
        if at != len(words):
            raise ValueError(f"{path}: line {number} has {len(words)} values, its properties "
                             f"take {at}")
    return polys


_STRUCT_CODES = {"i1": "b", "u1": "B", "i2": "h", "u2": "H", "i4": "i", "u4": "I",
                 "f4": "f", "f8": "d"}


def _ply_binary_lists(path: Path, body: bytes, pos: int, count: int,
                      props: list[tuple[str, Any]], endian: str) -> tuple[Any, int]:
    """Walk ``count`` binary records with list properties from ``pos``: (the index lists
    of the element's vertex-index property, the position after the records)."""
    truncated = ValueError(f"{path}: header/body mismatch: the PLY body ends inside a list "
                           "element; the file is truncated or its header is wrong")
    index = _ply_index_property(props)
    if count == 0:
        return [], pos
    if len(props) == 1:  # the common face element: one list; uniform length is one view
        _, (_, count_type, item_type) = props[0]
        head = np.dtype(endian + count_type)
        if pos + head.itemsize > len(body):
            raise truncated
        k = int(np.frombuffer(body, dtype=head, count=1, offset=pos)[0])
        record = head.itemsize + max(k, 0) * np.dtype(item_type).itemsize
        if k >= 1 and pos + count * record <= len(body):
            view = np.frombuffer(body, dtype=np.dtype([("n", head),
                                                       ("i", endian + item_type, (k,))]),
                                 count=count, offset=pos)
            if np.all(view["n"] == k):
                return view["i"], pos + count * record
    lists = []
    for _ in range(count):
        for j, (_, kind) in enumerate(props):
            if not isinstance(kind, tuple):
                pos += np.dtype(kind).itemsize
                continue
            _, count_type, item_type = kind
            step = np.dtype(count_type).itemsize
            if pos + step > len(body):
                raise truncated
            (k,) = struct.unpack_from(endian + _STRUCT_CODES[count_type], body, pos)
            pos += step
            width = np.dtype(item_type).itemsize
            if k < 0 or pos + k * width > len(body):
                raise truncated
            if j == index:
                lists.append(struct.unpack_from(f"{endian}{k}{_STRUCT_CODES[item_type]}",
                                                body, pos))
            pos += k * width
    if pos > len(body):
        raise truncated
    return lists, pos


def _triangles(path: Path, vertices: Points, polys: Any, what: str,
               size: int) -> NDArray[np.float64]:
    """Fan-triangulate polygons (an (m, k) index array or a list of index lists) over
    ``vertices`` into triangle corners (t, 3, 3), checking every index."""
    n_vertices = len(vertices)

    def missing(face: int) -> ValueError:
        return ValueError(f"{path}: {what} {face} refers to a vertex the file does not have "
                          f"(it has {n_vertices} vertices)")

    if isinstance(polys, np.ndarray):
        if polys.ndim != 2 or polys.shape[1] < 3:
            raise ValueError(f"{path}: {what} 1 has {polys.shape[-1]} vertices; a face needs "
                             "at least 3")
        if np.issubdtype(polys.dtype, np.floating) and not np.all(polys == np.rint(polys)):
            raise ValueError(f"{path}: a {what}'s vertex index is not an integer")
        bad = (polys < 0) | (polys >= n_vertices)
        if bad.any():
            raise missing(int(np.argmax(bad.any(axis=1))) + 1)
        idx = polys.astype(np.int64)
        k = idx.shape[1]
        tris = idx if k == 3 else np.concatenate([idx[:, [0, j, j + 1]]
                                                  for j in range(1, k - 1)])
    else:
        flat: list[tuple[int, int, int]] = []
        for face, poly in enumerate(polys, start=1):
            if len(poly) < 3:
                raise ValueError(f"{path}: {what} {face} has {len(poly)} vertices; a face "
                                 "needs at least 3")
            for v in poly:
                if not (isinstance(v, int) or float(v).is_integer()):
                    raise ValueError(f"{path}: a {what}'s vertex index is not an integer")
                if not 0 <= v < n_vertices:
                    raise missing(face)
            first = int(poly[0])
            flat.extend((first, int(poly[j]), int(poly[j + 1])) for j in range(1, len(poly) - 1))
        tris = np.array(flat, dtype=np.int64).reshape(-1, 3)
    # The corners (72 bytes a triangle) and the sampler's two edge arrays.
    _check_budget(path, len(tris) * 3 * 72, size, "its triangles")
    return vertices[tris]


# --------------------------------------------------------------------------- PCD

_PCD_KEYS = ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT",
             "POINTS", "DATA")
_PCD_MODES = ("ascii", "binary", "binary_compressed")
_PCD_END = re.compile(rb"(?:^|\n)[ \t]*DATA[ \t][^\n]*\n", re.IGNORECASE)


def _pcd_header_end(data: bytes) -> int | None:
    match = _PCD_END.search(data)
    return None if match is None else match.end()


def _pcd_header(path: Path, head: bytes) -> dict[str, list[str]]:
    header: dict[str, list[str]] = {}
    for number, raw in enumerate(head.split(b"\n"), start=1):
        try:
            line = raw.decode("ascii").strip()
        except UnicodeDecodeError:
            raise ValueError(f"{path}: malformed PCD header, line {number}: not ASCII "
                             "text") from None
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        key = key.upper()
        if key not in _PCD_KEYS:
            raise ValueError(f"{path}: malformed PCD header, line {number}: unknown keyword "
                             f"(expected {', '.join(_PCD_KEYS)})")
        if key in header:
            raise ValueError(f"{path}: malformed PCD header, line {number}: a second {key} "
                             "line")
        header[key] = values
    return header


def _pcd_int(path: Path, key: str, word: str, least: int = 0) -> int:
    if not _is_count(word) or int(word) < least:
        kind = "a positive" if least else "a non-negative"
        raise ValueError(f"{path}: malformed PCD header: {key} must be {kind} integer")
    return int(word)


PcdField = tuple[str, int, int]  # numpy code ("<f4"), COUNT, byte offset within a point


def _pcd_layout(path: Path, header: dict[str, list[str]]) -> tuple[
        dict[str, int], list[PcdField], int, str]:
    """Check a PCD header: (field name -> index for x y z rgb, the fields, POINTS, DATA)."""
    for key in ("FIELDS", "SIZE", "TYPE", "WIDTH"):
        if not header.get(key):
            raise ValueError(f"{path}: malformed PCD header: no {key} line")
    names = header["FIELDS"]
    sizes = [_pcd_int(path, "SIZE", s, 1) for s in header["SIZE"]]
    types = [t.upper() for t in header["TYPE"]]
    counts = [_pcd_int(path, "COUNT", c, 1) for c in header.get("COUNT", ["1"] * len(names))]
    if not (len(names) == len(sizes) == len(types) == len(counts)):
        raise ValueError(f"{path}: malformed PCD header: FIELDS, SIZE, TYPE and COUNT have "
                         f"different lengths ({len(names)}, {len(sizes)}, {len(types)}, "
                         f"{len(counts)})")
    width = _pcd_int(path, "WIDTH", header["WIDTH"][0])
    height = _pcd_int(path, "HEIGHT", (header.get("HEIGHT") or ["1"])[0])
    n = _pcd_int(path, "POINTS", header["POINTS"][0]) if header.get("POINTS") else \
        width * height
    if width * height != n:
        raise ValueError(f"{path}: malformed PCD header: WIDTH*HEIGHT = {width * height} but "
                         f"POINTS = {n}")
    mode = (header.get("DATA") or [""])[0].lower()
    if mode not in _PCD_MODES:
        raise ValueError(f"{path}: unknown PCD DATA type (ascii, binary, binary_compressed)")
    fields: list[PcdField] = []
    index: dict[str, int] = {}
    offset = 0
    for j, (name, size, kind, count) in enumerate(zip(names, sizes, types, counts,
                                                      strict=True)):
        if kind not in ("F", "U", "I") or size not in (1, 2, 4, 8) or (kind == "F" and
                                                                      size < 4):
            raise ValueError(f"{path}: malformed PCD header: field {j + 1} has an unsupported "
                             "TYPE/SIZE (F with 4 or 8, U or I with 1, 2, 4 or 8)")
        if name != "_" and name in names[:j]:
            raise ValueError(f"{path}: malformed PCD header: field {j + 1} repeats a name")
        if name in ("x", "y", "z", "rgb", "rgba"):
            if count != 1:
                raise ValueError(f"{path}: PCD field {name} has COUNT {count}; x, y, z and "
                                 "rgb hold one value per point (COUNT 1)")
            if name in ("rgb", "rgba") and size != 4:
                raise ValueError(f"{path}: PCD field {name} must have SIZE 4 (0x00RRGGBB "
                                 "packed in 4 bytes)")
            index[name] = j
        fields.append(("<" + kind.lower() + str(size), count, offset))
        offset += size * count
    missing = [c for c in "xyz" if c not in index]
    if missing:
        raise ValueError(f"{path}: PCD lacks fields {missing}; a cloud needs x, y, z")
    if offset > _MAX_POINT_BYTES:
        raise ValueError(f"{path}: malformed PCD header: a point of {offset} bytes "
                         "(SIZE x COUNT) is no point record")
    if n == 0:
        raise ValueError(f"{path}: the cloud is empty (0 points); check the file or export")
    return index, fields, n, mode


def _read_pcd(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    del n_points, seed  # clouds are read as they are
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        head, body_start = _read_head(fh, path, _pcd_header_end,
                                      "PCD header: no 'DATA' line")
        header = _pcd_header(path, head[:body_start])
        index, fields, n, mode = _pcd_layout(path, header)
        point_size = sum(np.dtype(code).itemsize * count for code, count, _ in fields)
        body_size = size - body_start
        fh.seek(body_start)
        if mode == "binary":
            available = body_size // point_size
            if available != n:
                raise ValueError(f"{path}: header/body mismatch: POINTS = {n} but the binary "
                                 f"body holds {available} points of {point_size} bytes; the "
                                 "file is truncated or its header is wrong")
            dtype = np.dtype({"names": [f"f{j}" for j in range(len(fields))],
                              "formats": [(code, (count,)) if count > 1 else code
                                          for code, count, _ in fields],
                              "offsets": [off for _, _, off in fields],
                              "itemsize": point_size})
            arr = _read_records(fh, dtype, n)
            if arr is None:
                raise ValueError(f"{path}: truncated PCD body (the file shrank while read)")
            points = _fields_to_points(arr, tuple(f"f{index[c]}" for c in "xyz"))
            rgb = next((arr[f"f{index[c]}"] for c in ("rgb", "rgba") if c in index), None)
            return points, None if rgb is None else _unpack_rgb(rgb)
        if mode == "ascii":
            return _pcd_ascii(path, fh.read(), index, fields, n,
                              head.count(b"\n", 0, body_start))
        return _pcd_compressed(path, fh, body_size, index, fields, n, point_size)


def _unpack_rgb(packed: NDArray[Any]) -> Colors:
    """PCL packs colour as 0x00RRGGBB (or 0xAARRGGBB) in 4 bytes read as float or uint."""
    value = np.ascontiguousarray(packed).view(np.uint32)
    out = np.empty((len(value), 3), dtype=np.uint8)
    out[:, 0] = (value >> 16) & 0xFF
    out[:, 1] = (value >> 8) & 0xFF
    out[:, 2] = value & 0xFF
    return out


def _pcd_ascii(path: Path, body_bytes: bytes, index: dict[str, int], fields: list[PcdField],
               n: int, header_lines: int) -> tuple[Points, Colors | None]:
    body = body_bytes.decode("latin-1")
    lines = [ln for ln in body.splitlines() if ln.strip()]
    if len(lines) != n:
        raise ValueError(f"{path}: header/body mismatch: POINTS = {n} but the body holds "
                         f"{len(lines)} lines; the file is truncated or its header is wrong")
    columns = np.cumsum([0] + [count for _, count, _ in fields])
    table = _table(path, lines, _numbered_body(body, header_lines + 1), int(columns[-1]))
    points = np.ascontiguousarray(table[:, [columns[index[c]] for c in "xyz"]])
    name = next((c for c in ("rgb", "rgba") if c in index), None)
    if name is None:
        return points, None
    value = table[:, columns[index[name]]]
    code = fields[index[name]][0]
    if code[1] == "f":  # packed colour printed as a float: its float32 bits
        return points, _unpack_rgb(value.astype(np.float32))
    low = -(2.0 ** 31) if code[1] == "i" else 0.0
    if not (np.all(value == np.rint(value)) and value.min() >= low
            and value.max() < low + 2.0 ** 32):
        raise ValueError(f"{path}: PCD {name} values must be integers that fit its TYPE/SIZE")
    return points, _unpack_rgb((value.astype(np.int64) & 0xFFFFFFFF).astype(np.uint32))


def _pcd_compressed(path: Path, fh: Any, body_size: int, index: dict[str, int],
                    fields: list[PcdField], n: int, point_size: int
                    ) -> tuple[Points, Colors | None]:
    if body_size < 8:
        raise ValueError(f"{path}: truncated binary_compressed PCD: no size words")
    compressed, uncompressed = struct.unpack("<II", fh.read(8))
    if body_size - 8 < compressed:
        raise ValueError(f"{path}: truncated binary_compressed PCD: {body_size - 8} of "
                         f"{compressed} compressed bytes present")
    if uncompressed != n * point_size:
        raise ValueError(f"{path}: header/body mismatch: POINTS = {n} needs "
                         f"{n * point_size} bytes but the compressed body holds "
                         f"{uncompressed}")
    try:
        raw = lzf_decompress(fh.read(compressed), uncompressed)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    # binary_compressed stores the fields one after another (structure of arrays).
    starts = [n * off for _, _, off in fields]
    points = np.empty((n, 3), dtype=np.float64)
    for j, c in enumerate("xyz"):
        points[:, j] = np.frombuffer(raw, dtype=fields[index[c]][0], count=n,
                                     offset=starts[index[c]])
    name = next((c for c in ("rgb", "rgba") if c in index), None)
    if name is None:
        return points, None
    return points, _unpack_rgb(np.frombuffer(raw, dtype="<u4", count=n,
                                             offset=starts[index[name]]))


def _write_pcd(path: Path, points: Points, colors: Colors | None, ascii: bool) -> None:
    n = len(points)
    fields, sizes, types = ["x", "y", "z"], ["4"] * 3, ["F"] * 3
    if colors is not None:
        packed = ((colors[:, 0].astype(np.uint32) << 16) | (colors[:, 1].astype(np.uint32) << 8)
                  | colors[:, 2].astype(np.uint32))
        fields.append("rgb")
        sizes.append("4")
        # Binary: a float holding the bits, as PCL writes it; ASCII: an unsigned integer so
        # the text is exact (PCL and Open3D read both).
        types.append("U" if ascii else "F")
    header = "\n".join([
        "# .PCD v0.7 - Point Cloud Data file format (written by graspkb)",
        "VERSION 0.7", "FIELDS " + " ".join(fields), "SIZE " + " ".join(sizes),
        "TYPE " + " ".join(types), "COUNT " + " ".join(["1"] * len(fields)),
        f"WIDTH {n}", "HEIGHT 1", "VIEWPOINT 0 0 0 1 0 0 0", f"POINTS {n}",
        f"DATA {'ascii' if ascii else 'binary'}",
    ]) + "\n"
    with atomic_write(path, "wb") as fh:
        fh.write(header.encode("ascii"))
        if ascii:
            if colors is None:
                np.savetxt(fh, points.astype(np.float32), fmt="%.9g")
            else:
                lines = [f"{x:.9g} {y:.9g} {z:.9g} {c:d}" for (x, y, z), c in
                         zip(points.astype(np.float32).tolist(), packed.tolist(), strict=True)]
                fh.write(("\n".join(lines) + "\n").encode("ascii"))
            return
        dtype = np.dtype([(f, "<f4") for f in fields[:3]]
                         + ([("rgb", "<u4")] if colors is not None else []))
        arr = np.empty(n, dtype=dtype)
        arr["x"], arr["y"], arr["z"] = points.T
        if colors is not None:
            arr["rgb"] = packed
        fh.write(arr.tobytes())


def _write_ply(path: Path, points: Points, colors: Colors | None, ascii: bool) -> None:
    fields = [("x", "f4"), ("y", "f4"), ("z", "f4")]
    header = ["ply", f"format {'ascii' if ascii else 'binary_little_endian'} 1.0",
              "comment written by graspkb", f"element vertex {len(points)}",
              "property float x", "property float y", "property float z"]
    if colors is not None:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
        header += ["property uchar red", "property uchar green", "property uchar blue"]
    header.append("end_header")
    head = ("\n".join(header) + "\n").encode("ascii")
    with atomic_write(path, "wb") as fh:
        fh.write(head)
        if ascii:
            if colors is None:
                np.savetxt(fh, points, fmt="%.9g")
            else:
                table = np.hstack([points, colors.astype(np.float64)])
                np.savetxt(fh, table, fmt=["%.9g"] * 3 + ["%d"] * 3)
            return
        arr = np.empty(len(points), dtype=np.dtype([(n, "<" + t) for n, t in fields]))
        arr["x"], arr["y"], arr["z"] = points.T
        if colors is not None:
            arr["red"], arr["green"], arr["blue"] = colors.T
        fh.write(arr.tobytes())


# --------------------------------------------------------------------------- text

_TEXT_COLOR_NAMES = {"r": 0, "red": 0, "g": 1, "green": 1, "b": 2, "blue": 2}


def _read_text(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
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
    first = _split_words(lines[0], delimiter)
    try:
        [float(w) for w in first]
    except ValueError:
        names = [w.strip().strip('"').lower() for w in first]
        lines = lines[1:]
    if not lines:
        raise ValueError(f"{path}: the cloud is empty (only a header line)")
    table = _table(path, lines, numbered, None if names is None else len(names), delimiter)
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
        colors = _to_uint8(cols.astype(np.int64) if integral else cols, str(path))
    return points, colors


# --------------------------------------------------------------------------- numpy

_NPY_MAGIC = b"\x93NUMPY"


def _npy_array(path: Path, fh: Any, available: int, what: str) -> NDArray[Any]:
    """Read one .npy stream of ``available`` bytes from ``fh``, checking its header's
    shape and type against those bytes before reading them. Never unpickles."""
    from numpy.lib import format as npformat

    try:
        version = npformat.read_magic(fh)
        if version == (1, 0):
            shape, fortran, dtype = npformat.read_array_header_1_0(fh)
        elif version == (2, 0):
            shape, fortran, dtype = npformat.read_array_header_2_0(fh)
        else:
            raise ValueError
        header_size = fh.tell()
    except (zipfile.BadZipFile, zlib.error, EOFError):
        raise  # a damaged .npz member's stream: _npz_arrays says so
    except Exception:  # numpy's header parser raises many types for a damaged header
        raise ValueError(f"{path}: {what} is not a valid .npy file (its header cannot be "
                         "read); save the cloud with numpy.save") from None
    if dtype.hasobject:
        raise ValueError(f"{path}: {what} holds Python objects (pickled data), which graspkb "
                         "never loads; save the points as a float array")
    if dtype.names is not None:
        fields = dtype.fields or {}
        if len(shape) != 1 or not all(
                c in fields and fields[c][0].shape == () and fields[c][0].kind in "fiu"
                for c in "xyz"):
            raise ValueError(f"{path}: {what} is a structured array without numeric x, y, z "
                             "fields; save an (n, 3) float array")
    elif dtype.shape != ():
        raise ValueError(f"{path}: {what} holds sub-arrays of {dtype.shape}; save an (n, 3) "
                         "float array")
    elif dtype.kind not in "fiu":
        raise ValueError(f"{path}: {what} holds {dtype.name} values, not numbers; save the "
                         "coordinates as floats (e.g. points.astype(float))")
    elif len(shape) != 2 or shape[1] not in (3, 6):
        raise ValueError(f"{path}: array must have shape (n, 3) or (n, 6), got "
                         f"{shape if len(shape) <= 4 else f'{len(shape)} dimensions'}")
    nbytes = int(np.prod(shape, dtype=object)) * dtype.itemsize
    if nbytes != available - header_size:
        raise ValueError(f"{path}: {what} is truncated or damaged: its header declares "
                         f"{nbytes} bytes of data but it holds {available - header_size}")
    data = fh.read(nbytes)
    if len(data) != nbytes:
        raise ValueError(f"{path}: {what} is truncated: {len(data)} of {nbytes} data bytes")
    return np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")


# What zipfile raises for a damaged archive (a checksum, a truncated deflate stream, an
# unsupported method, an impossible offset); graspkb's own refusals are ValueErrors.
_ZIP_DAMAGE = (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, RuntimeError,
               struct.error, OverflowError, OSError)


def _npz_arrays(path: Path, fh: Any, size: int) -> tuple[NDArray[Any], NDArray[Any] | None]:
    damaged = _ZIP_DAMAGE
    message = f"{path}: not a valid .npz file (a damaged or truncated zip archive)"
    try:
        archive = zipfile.ZipFile(fh)
        members = {info.filename: info for info in archive.infolist()}
    except (*damaged, ValueError):
        raise ValueError(message) from None
    arrays = [name for name in members if name.endswith(".npy")]
    if "points.npy" in members:
        chosen, color = members["points.npy"], members.get("colors.npy")
    elif len(arrays) == 1:
        chosen, color = members[arrays[0]], None
    else:
        raise ValueError(f"{path}: the .npz holds {len(arrays)} arrays and none named "
                         "'points'; save the cloud as points= (and its colour as colors=)")
    out = []
    for info, what in ((chosen, "its points array"), (color, "its colors array")):
        if info is None:
            out.append(None)
            continue
        _check_budget(path, info.file_size, size, what)
        try:
            with archive.open(info) as member:
                out.append(_npy_array(path, member, info.file_size, what))
                if member.read(1):
                    raise ValueError(f"{path}: {what} is longer than its header says")
        except damaged:
            raise ValueError(message) from None
    return out[0], out[1]


def _check_numeric(path: Path, arr: NDArray[Any], what: str) -> None:
    if arr.dtype.names is not None or arr.dtype.kind not in "fiu":
        raise ValueError(f"{path}: {what} must hold numbers, not {arr.dtype.name} values")


def _read_numpy(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    del n_points, seed
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        start = fh.read(len(_NPY_MAGIC))
        fh.seek(0)
        if start == _NPY_MAGIC:
            arr, colors_arr = _npy_array(path, fh, size, "the file"), None
        elif start[:4] in (b"PK\x03\x04", b"PK\x05\x06"):
            arr, colors_arr = _npz_arrays(path, fh, size)
        else:
            raise ValueError(f"{path}: not a valid .npy or .npz file (it starts with neither "
                             "the NumPy signature nor a zip archive's); save the cloud with "
                             "numpy.save or numpy.savez")
    if arr.dtype.names is not None:  # a record array with x, y, z (and r g b) fields
        names = arr.dtype.names
        points = np.column_stack([arr[c].astype(np.float64) for c in "xyz"])
        trio = next((t for t in (("red", "green", "blue"), ("r", "g", "b"))
                     if all(c in names for c in t)), None)
        if trio is not None:
            colors_arr = np.column_stack([arr[c] for c in trio])
    else:
        _check_numeric(path, arr, "the array")
        if arr.ndim != 2 or arr.shape[1] not in (3, 6):
            raise ValueError(f"{path}: array must have shape (n, 3) or (n, 6), got "
                             f"{arr.shape}")
        points = np.array(arr[:, :3], dtype=np.float64, order="C")
        if arr.shape[1] == 6:
            colors_arr = arr[:, 3:]
    colors = None
    if colors_arr is not None:
        _check_numeric(path, colors_arr, "colors")
        if colors_arr.shape != (len(points), 3):
            raise ValueError(f"{path}: colors must have shape ({len(points)}, 3), got "
                             f"{colors_arr.shape if colors_arr.ndim <= 4 else colors_arr.ndim}")
        colors = _to_uint8(np.asarray(colors_arr), str(path))
    return points, colors


# --------------------------------------------------------------------------- meshes


def _sample_triangles(tri: NDArray[np.float64], n: int, seed: int | None) -> Points:
    """Sample ``n`` points uniformly (area-weighted) over triangles (t, 3, 3)."""
    if len(tri) == 0:
        raise ValueError("mesh has no faces to sample; load it as a point cloud instead")
    edge1 = tri[:, 1] - tri[:, 0]
    edge2 = tri[:, 2] - tri[:, 0]
    with np.errstate(over="ignore", invalid="ignore"):
        area = 0.5 * np.linalg.norm(np.cross(edge1, edge2), axis=1)
        total = area.sum()
    if not np.isfinite(total):
        raise ValueError("a mesh face has a NaN or infinite vertex coordinate (or an area "
                         "too large for float64); nothing to sample")
    if total <= 0:
        raise ValueError("mesh has zero surface area; nothing to sample")
    rng = np.random.default_rng(seed)
    face = rng.choice(len(tri), size=n, p=area / total)
    # Uniform barycentric sample; reflect (u, v) outside the triangle back inside.
    uv = rng.random((n, 2))
    outside = uv.sum(axis=1) > 1.0
    uv[outside] = 1.0 - uv[outside]
    return tri[face, 0] + uv[:, :1] * edge1[face] + uv[:, 1:] * edge2[face]


def _floats(path: Path, words: list[str], numbers: Any) -> NDArray[np.float64]:
    """Coordinate words as floats, or the line of the first that is no number."""
    try:
        return np.array(words, dtype=np.float64)
    except ValueError:
        for k, word in enumerate(words):
            try:
                float(word)
            except ValueError:
                raise ValueError(f"{path}: line {numbers(k)}: a vertex coordinate is not a "
                                 "number") from None
        raise ValueError(f"{path}: a vertex coordinate is not a number") from None


_OBJ_TOKEN = rb"[ \t]+([^ \t\r\n#]+)"
_OBJ_VERTEX = re.compile(rb"^v" + _OBJ_TOKEN * 3, re.MULTILINE)
_OBJ_FACE = re.compile(rb"^f[ \t]+([^#\r\n]*)", re.MULTILINE)
_OBJ_ANY_VERTEX = re.compile(rb"^[ \t]*v[ \t]", re.MULTILINE)
_OBJ_ANY_FACE = re.compile(rb"^[ \t]*f[ \t]", re.MULTILINE)
# Line breaks of str.splitlines other than \n and \r (latin-1 decoded): where they occur,
# only the line-by-line parser splits lines as it should.
_OTHER_BREAKS = re.compile(rb"[\x0b\x0c\x1c-\x1e\x85]")


def _obj_mesh_fast(data: bytes) -> tuple[Points, Any] | None:
    """The common OBJ (``v x y z`` and ``f`` lines of k positive references each, at line
    starts) through regular expressions and one numpy conversion each; None whenever the
    file is anything else, for :func:`_obj_mesh` to read (and diagnose) line by line."""
    if _OTHER_BREAKS.search(data):
        return None
    triples = _OBJ_VERTEX.findall(data)
    faces = _OBJ_FACE.findall(data)
    if len(triples) != len(_OBJ_ANY_VERTEX.findall(data)) or len(faces) != len(
            _OBJ_ANY_FACE.findall(data)) or not triples or b"-" in b"".join(faces):
        return None
    try:
        vertices = np.array(triples).astype(np.float64)
        if not faces:
            return vertices, None
        k = len(faces[0].split())
        index = np.array(_OBJ_REF_TAIL.sub(b"", b" ".join(faces)).split()).astype(np.int64)
    except (ValueError, OverflowError):
        return None
    if k < 3 or len(index) != len(faces) * k or not (index > 0).all() \
            or index.max() > len(vertices):
        return None
    return vertices, index.reshape(-1, k) - 1


def _obj_mesh(path: Path, data: bytes) -> tuple[Points, NDArray[np.float64] | None]:
    """OBJ ``v`` and ``f`` lines: (vertices, triangles (t, 3, 3) or None without faces)."""
    fast = _obj_mesh_fast(data)
    if fast is not None:
        vertices, index = fast
        if index is None:
            return vertices, None
        return vertices, _triangles(path, vertices, index, "face", len(data))
    words: list[str] = []
    word_lines: list[int] = []
    faces: list[tuple[int, list[str], int]] = []  # (line, vertex refs, vertices before it)
    n_vertices = 0
    for number, line in enumerate(data.decode("latin-1").splitlines(), start=1):
        parts = line.split("#", 1)[0].split()
        if not parts:
            continue
        if parts[0] == "v":
            if len(parts) < 4:
                raise ValueError(f"{path}: line {number} has {len(parts) - 1} numbers, "
                                 "expected 3 (v x y z)")
            words += parts[1:4]
            word_lines.append(number)
            n_vertices += 1
        elif parts[0] == "f":
            if len(parts) < 4:
                raise ValueError(f"{path}: line {number}: a face needs at least 3 vertices, "
                                 f"got {len(parts) - 1}")
            faces.append((number, parts[1:], n_vertices))
    vertices = _floats(path, words, lambda k: word_lines[k // 3]).reshape(-1, 3)
    if not faces:
        return vertices, None
    return vertices, _triangles(path, vertices, _obj_faces(path, faces, n_vertices), "face",
                                len(data))


_OBJ_REF_TAIL = re.compile(rb"/[^ \t]*")  # the /texture/normal part of a face's v/vt/vn


def _obj_faces(path: Path, faces: list[tuple[int, list[str], int]], n_vertices: int) -> Any:
    """OBJ face references as 0-based vertex indices: an (m, k) array when every face has
    k positive references (one numpy conversion), else index lists, checked line by line."""
    k = len(faces[0][1])
    if all(len(refs) == k for _, refs, _ in faces):
        joined = " ".join(" ".join(refs) for _, refs, _ in faces).encode("latin-1")
        try:
            index = np.array(_OBJ_REF_TAIL.sub(b"", joined).split()).astype(np.int64)
        except (ValueError, OverflowError):
            index = None  # the slow path finds the line
        if index is not None and len(index) == len(faces) * k and (index > 0).all() \
                and index.max() <= n_vertices:
            return index.reshape(-1, k) - 1
    polys = []
    for number, refs, before in faces:
        poly = []
        for part in refs:
            try:
                value = int(part.split("/", 1)[0])
            except ValueError:
                raise ValueError(f"{path}: line {number}: a face's vertex index is not an "
                                 "integer") from None
            # 1-based; negative counts back from the last vertex so far; 0 is invalid.
            value = value - 1 if value > 0 else (before + value if value < 0 else -1)
            if not 0 <= value < n_vertices:
                raise ValueError(f"{path}: line {number}: a face refers to a vertex the file "
                                 f"does not have (it has {n_vertices} vertices)")
            poly.append(value)
        polys.append(poly)
    return polys


def _stl_mesh(path: Path, data: bytes) -> tuple[Points, NDArray[np.float64] | None]:
    declared = struct.unpack_from("<I", data, 80)[0] if len(data) >= 84 else None
    if declared is not None and len(data) == 84 + 50 * declared:
        record = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)),
                           ("attribute", "<u2")])
        tri = np.frombuffer(data, dtype=record, count=declared, offset=84)["corners"]
        return np.empty((0, 3)), tri.astype(np.float64)
    if data.lstrip()[:5].lower() != b"solid":
        said = "" if declared is None else f" (its header says {declared} triangles)"
        raise ValueError(f"{path}: not an STL file: it does not start with 'solid' (ASCII "
                         f"STL) and its {len(data)} bytes are not 84 + 50 per triangle of a "
                         f"binary STL{said}")
    words: list[str] = []
    word_lines: list[int] = []
    in_loop = 0
    for number, line in enumerate(data.decode("latin-1").splitlines(), start=1):
        parts = line.split()
        if not parts:
            continue
        key = parts[0].lower()
        if key == "vertex":
            if len(parts) != 4:
                raise ValueError(f"{path}: line {number} has {len(parts) - 1} numbers, "
                                 "expected 3 (vertex x y z)")
            words += parts[1:]
            word_lines.append(number)
            in_loop += 1
        elif key == "endloop":
            if in_loop != 3:
                raise ValueError(f"{path}: line {number}: a facet has {in_loop} vertices, "
                                 "expected 3")
            in_loop = 0
        elif key not in ("solid", "endsolid", "facet", "outer", "endfacet"):
            raise ValueError(f"{path}: line {number}: unknown keyword in an ASCII STL")
    if in_loop or len(words) % 9:
        raise ValueError(f"{path}: truncated ASCII STL: a facet is not closed")
    corners = _floats(path, words, lambda k: word_lines[k // 3])
    return np.empty((0, 3)), corners.reshape(-1, 3, 3)


def _off_mesh_fast(data: bytes) -> tuple[Points, Any] | None:
    """The common OFF (no comments, 3 numbers a vertex, faces of one length without
    colour) with one numpy conversion per block; None for :func:`_off_mesh` otherwise."""
    if b"#" in data or _OTHER_BREAKS.search(data):
        return None
    lines = [ln for ln in data.split(b"\n") if ln.strip()]
    if len(lines) < 3 or lines[0].strip() != b"OFF":
        return None
    counts = lines[1].split()
    if len(counts) not in (2, 3) or not all(c.isdigit() and len(c) <= 18 for c in counts):
        return None
    n_vertices, n_faces = int(counts[0]), int(counts[1])
    if n_vertices == 0 or len(lines) < 2 + n_vertices + n_faces:
        return None
    block = lines[2:2 + n_vertices]
    faces = lines[2 + n_vertices:2 + n_vertices + n_faces]
    k = len(faces[0].split()) - 1 if faces else 0
    if not all(len(ln.split()) == 3 for ln in block) or not all(
            len(ln.split()) == k + 1 for ln in faces):
        return None
    try:
        vertices = np.array(b" ".join(block).split()).astype(np.float64).reshape(-1, 3)
        if not faces:
            return vertices, None
        index = np.array(b" ".join(faces).split()).astype(np.int64).reshape(-1, k + 1)
    except (ValueError, OverflowError):
        return None
    if k < 3 or not (index[:, 0] == k).all() or not (index[:, 1:] >= 0).all() \
            or index[:, 1:].max() >= n_vertices:
        return None
    return vertices, index[:, 1:]


def _off_mesh(path: Path, data: bytes) -> tuple[Points, NDArray[np.float64] | None]:
    fast = _off_mesh_fast(data)
    if fast is not None:
        vertices, index = fast
        if index is None:
            return vertices, None
        return vertices, _triangles(path, vertices, index, "face", len(data))
    numbered = [(k, ln.split("#", 1)[0].split()) for k, ln in
                enumerate(data.decode("latin-1").splitlines(), start=1)]
    numbered = [(k, words) for k, words in numbered if words]
    if not numbered or numbered[0][1][0] not in ("OFF", "COFF", "NOFF", "CNOFF"):
        raise ValueError(f"{path}: not an OFF file (it must start with OFF, COFF, NOFF or "
                         "CNOFF)")
    counts = numbered[0][1][1:]
    rest = numbered[1:]
    if not counts:
        if not rest:
            raise ValueError(f"{path}: truncated OFF file: no vertex and face counts")
        counts = rest[0][1]
        rest = rest[1:]
    if len(counts) not in (2, 3) or not all(map(_is_count, counts)):
        raise ValueError(f"{path}: malformed OFF header: expected the counts 'vertices faces "
                         "edges'")
    n_vertices, n_faces = int(counts[0]), int(counts[1])
    if n_vertices + n_faces > len(rest):
        raise ValueError(f"{path}: header/body mismatch: the header declares {n_vertices} "
                         f"vertices and {n_faces} faces but the file has {len(rest)} more "
                         "lines; the file is truncated or its header is wrong")
    words: list[str] = []
    for number, parts in rest[:n_vertices]:
        if len(parts) < 3:
            raise ValueError(f"{path}: line {number} has {len(parts)} numbers, expected 3 "
                             "(x y z)")
        words += parts[:3]
    vertices = _floats(path, words, lambda k: rest[k // 3][0]).reshape(-1, 3)
    face_rows = rest[n_vertices:n_vertices + n_faces]
    if face_rows and len({len(parts) for _, parts in face_rows}) == 1 and len(
            {parts[0] for _, parts in face_rows}) == 1 and _is_count(face_rows[0][1][0]):
        k = int(face_rows[0][1][0])  # every face: the same length, and the same colour width
        if 3 <= k < len(face_rows[0][1]):
            try:
                index = np.array([parts[1:1 + k] for _, parts in face_rows]).astype(np.int64)
            except (ValueError, OverflowError):
                index = None  # the slow path finds the line
            if index is not None and (index >= 0).all() and index.max() < n_vertices:
                return vertices, _triangles(path, vertices, index, "face", len(data))
    polys = []
    for number, parts in face_rows:
        if not _is_count(parts[0]) or len(parts) < 1 + int(parts[0]):
            raise ValueError(f"{path}: line {number}: a face must give its vertex count and "
                             "that many vertex indices")
        try:
            poly = [int(w) for w in parts[1:1 + int(parts[0])]]
        except ValueError:
            raise ValueError(f"{path}: line {number}: a face's vertex index is not an "
                             "integer") from None
        if poly and (min(poly) < 0 or max(poly) >= n_vertices):
            raise ValueError(f"{path}: line {number}: a face refers to a vertex the file does "
                             f"not have (it has {n_vertices} vertices)")
        polys.append(poly)
    if not polys:
        return vertices, None
    return vertices, _triangles(path, vertices, polys, "face", len(data))


def _glb_mesh(path: Path, data: bytes) -> tuple[Points, NDArray[np.float64] | None]:
    if len(data) < 20 or data[:4] != b"glTF":
        raise ValueError(f"{path}: not a GLB file (it must start with 'glTF')")
    version, length = struct.unpack_from("<II", data, 4)
    if version != 2:
        raise ValueError(f"{path}: GLB version {version} is not supported (glTF 2.0)")
    if length != len(data):
        raise ValueError(f"{path}: truncated or damaged GLB: its header says {length} bytes, "
                         f"the file has {len(data)}")
    import io as _io

    import trimesh

    try:
        mesh = trimesh.load(_io.BytesIO(data), file_type="glb", force="mesh", process=False)
        vertices = np.asarray(getattr(mesh, "vertices", np.empty((0, 3))), dtype=np.float64)
        faces = np.asarray(getattr(mesh, "faces", np.empty((0, 3))), dtype=np.int64)
    except MemoryError:
        raise
    except Exception as exc:  # trimesh raises many types for a damaged file
        raise ValueError(f"{path}: could not read the GLB mesh ({type(exc).__name__}); check "
                         "the export") from None
    if vertices.ndim != 2 or vertices.shape[1:] != (3,) or faces.ndim != 2 \
            or faces.shape[1:] != (3,):
        raise ValueError(f"{path}: the GLB mesh has no (n, 3) vertices and faces")
    if len(faces) == 0:
        return vertices, None
    return vertices, _triangles(path, vertices, faces, "face", len(data))


def _ply_mesh_file(path: Path, data: bytes) -> tuple[Points, NDArray[np.float64] | None]:
    if not (data.startswith(b"ply\n") or data.startswith(b"ply\r\n")):
        raise ValueError(f"{path}: not a PLY file (it must start with the line 'ply')")
    body_start = _ply_header_end(data[:_MAX_HEADER_BYTES])
    if body_start is None:
        raise ValueError(f"{path}: malformed or truncated PLY header: no 'end_header' line")
    fmt, elements = _ply_header(path, data[:body_start])
    if not any(name == "face" and count > 0 for name, count, _ in elements):
        return np.empty((0, 3)), None
    return np.empty((0, 3)), _ply_mesh(path, fmt, elements, data[body_start:],
                                       data.count(b"\n", 0, body_start))


_MESH_PARSERS = {".obj": _obj_mesh, ".stl": _stl_mesh, ".off": _off_mesh, ".glb": _glb_mesh,
                 ".ply": _ply_mesh_file}


def _file_mesh(path: Path) -> tuple[Points, NDArray[np.float64] | None]:
    """A mesh file's vertices and triangle corners (t, 3, 3), None without faces."""
    parser = _MESH_PARSERS.get(path.suffix.lower())
    if parser is None:
        raise ValueError(f"{path}: unknown mesh extension; supported: "
                         f"{', '.join(_MESH_PARSERS)}")
    data = path.read_bytes()
    return parser(path, data)


def _sample_file_mesh(path: Path, tri: NDArray[np.float64], n: int,
                      seed: int | None) -> tuple[Points, None]:
    try:
        return _sample_triangles(tri, _check_n_points(n), seed), None
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def _read_mesh(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    n_points = _check_n_points(n_points)
    vertices, tri = _file_mesh(path)
    if tri is None:
        if len(vertices) == 0:
            raise ValueError(f"{path}: the mesh is empty (no vertices): an empty export, or "
                             "not a mesh file at all")
        logger.info("%s: no faces; reading the %d vertices as a cloud", path, len(vertices))
        return vertices, None
    return _sample_file_mesh(path, tri, n_points, seed)


_READERS = {
    ".ply": _read_ply,
    ".pcd": _read_pcd,
    ".xyz": _read_text,
    ".csv": _read_text,
    ".txt": _read_text,
    ".npy": _read_numpy,
    ".npz": _read_numpy,
    ".obj": _read_mesh,
    ".stl": _read_mesh,
    ".off": _read_mesh,
    ".glb": _read_mesh,
}
