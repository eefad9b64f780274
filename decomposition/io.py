"""Point-cloud and mesh file I/O.

:func:`load_cloud` reads any supported file into ``points (n, 3) float64`` (metres) and
``colors (n, 3) uint8 | None``; :func:`save_cloud` writes PLY and PCD. Point-cloud formats
(PLY, PCD) are parsed here with ``numpy.frombuffer`` over a structured dtype, which costs
about as much as reading the bytes; meshes (OBJ, STL, OFF, GLB, PLY with faces) are loaded
with trimesh and sampled uniformly over their surface (:func:`sample_mesh`).

Supported point-cloud formats:

- PLY: ``ascii``, ``binary_little_endian``, ``binary_big_endian``; a ``vertex`` element
  with ``x y z`` and optional colour ``red green blue`` (or ``r g b``, ``diffuse_red …``)
  as integers 0-255 or floats 0-1. A PLY with a non-empty ``face`` element is a mesh.
- PCD (PCL v0.7): ``DATA ascii``, ``binary`` and ``binary_compressed`` (LZF); fields
  ``x y z`` and optional ``rgb``/``rgba`` packed in a float or unsigned int.
- XYZ / CSV / TXT: whitespace or comma separated, an optional header line naming the
  columns, optional ``r g b`` columns (0-255, or 0-1 floats).
- NPY / NPZ: an ``(n, 3)`` or ``(n, 6)`` array (the last three columns colour); an NPZ
  holds ``points`` (and optionally ``colors``) or a single array.
"""

from __future__ import annotations

import logging
import os
import struct
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.kb.constants import MESH_SAMPLE_POINTS, UNIT_WARNING_EXTENT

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
    points, colors = reader(path, n_points=n_points, seed=seed)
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
    if ext == ".ply":
        _write_ply(path, pts, cols, ascii)
    else:
        _write_pcd(path, pts, cols, ascii)
    return path


def sample_mesh(
    mesh_or_path: Any, n: int = MESH_SAMPLE_POINTS, seed: int | None = 0
) -> Points:
    """Sample points uniformly over a triangle mesh's surface (area-weighted).

    Parameters
    ----------
    mesh_or_path : trimesh.Trimesh, str or PathLike
        A mesh, or a mesh file trimesh reads (OBJ, STL, OFF, GLB, PLY).
    n : int
        Number of points.
    seed : int or None
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    ndarray, shape (n, 3), float64
    """
    n = _check_n_points(n)
    if isinstance(mesh_or_path, (str, os.PathLike)):
        path = Path(mesh_or_path)
        if not path.exists():
            raise FileNotFoundError(f"mesh file not found: {path}")
        mesh = _load_trimesh(path)
    else:
        mesh = mesh_or_path
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(getattr(mesh, "faces", ()), dtype=np.int64)  # a PointCloud has none
    if len(faces) == 0:
        raise ValueError("mesh has no faces to sample; load it as a point cloud instead")
    tri = vertices[faces]  # (f, 3, 3)
    edge1 = tri[:, 1] - tri[:, 0]
    edge2 = tri[:, 2] - tri[:, 0]
    area = 0.5 * np.linalg.norm(np.cross(edge1, edge2), axis=1)
    total = area.sum()
    if not np.isfinite(total) or total <= 0:
        raise ValueError("mesh has zero surface area; nothing to sample")
    rng = np.random.default_rng(seed)
    face = rng.choice(len(faces), size=n, p=area / total)
    # Uniform barycentric sample; reflect (u, v) outside the triangle back inside.
    uv = rng.random((n, 2))
    outside = uv.sum(axis=1) > 1.0
    uv[outside] = 1.0 - uv[outside]
    return tri[face, 0] + uv[:, :1] * edge1[face] + uv[:, 1:] * edge2[face]


def lzf_decompress(data: bytes, expected_size: int) -> bytes:
    """Decompress LZF data (liblzf format, as PCD ``binary_compressed`` uses).

    A control byte ``c < 32`` starts a literal run of ``c + 1`` bytes; otherwise
    ``c >> 5`` is the back-reference length minus 2 (7 means one more length byte follows)
    and the low five bits with the next byte give the offset minus 1.

    Raises
    ------
    ValueError
        Corrupt input (a reference before the start, a run past the end, wrong size).
    """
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


# --------------------------------------------------------------------------- PLY


def _ply_header(path: Path, data: bytes) -> tuple[str, list[tuple[str, int, list]], int]:
    """Parse a PLY header: (format, [(element, count, [(prop, type)])], body offset)."""
    if not (data.startswith(b"ply\n") or data.startswith(b"ply\r\n")):
        raise ValueError(f"{path}: not a PLY file (it must start with the line 'ply')")
    end = data.find(b"end_header")
    if end < 0:
        raise ValueError(f"{path}: malformed or truncated PLY header: no 'end_header' line")
    newline = data.find(b"\n", end)
    if newline < 0:
        raise ValueError(f"{path}: truncated PLY file: nothing after 'end_header'")
    body_start = newline + 1
    try:
        text = data[:end].decode("ascii")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: malformed PLY header (not ASCII text)") from exc
    fmt = None
    elements: list[tuple[str, int, list]] = []
    for number, raw in enumerate(text.splitlines()[1:], start=2):
        words = raw.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        key = words[0]
        try:
            if key == "format":
                fmt = words[1]
                if fmt not in _PLY_FORMATS:
                    raise ValueError(f"unknown format {fmt!r} (ascii, binary_little_endian, "
                                     "binary_big_endian)")
            elif key == "element":
                count = int(words[2])
                if count < 0:
                    raise ValueError("negative element count")
                elements.append((words[1], count, []))
            elif key == "property":
                if not elements:
                    raise ValueError("property before any element")
                if words[1] == "list":
                    prop = (words[4], ("list", _PLY_TYPES[words[2]], _PLY_TYPES[words[3]]))
                else:
                    prop = (words[2], _PLY_TYPES[words[1]])
                elements[-1][2].append(prop)
            else:
                raise ValueError(f"unknown keyword {key!r}")
        except (IndexError, KeyError, ValueError) as exc:
            detail = exc if isinstance(exc, ValueError) else f"bad line {raw.strip()!r}"
            raise ValueError(f"{path}: malformed PLY header, line {number}: {detail}") from None
    if fmt is None:
        raise ValueError(f"{path}: malformed PLY header: no 'format' line")
    return fmt, elements, body_start


def _read_ply(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    data = path.read_bytes()
    fmt, elements, body_start = _ply_header(path, data)
    names = [e[0] for e in elements]
    if any(name == "face" and count > 0 for name, count, _ in elements):
        return _read_mesh(path, n_points=n_points, seed=seed)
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
    color_names = next((c for c in _COLOR_NAMES if all(n in prop_names for n in c)), None)
    if count == 0:
        raise ValueError(f"{path}: the cloud is empty (0 points); check the file or export")

    endian = _PLY_FORMATS[fmt]
    if endian is None:
        arr = _ply_ascii_vertices(path, data[body_start:], elements, index)
    else:
        offset = body_start
        for name, n_el, el_props in elements[:index]:
            if n_el and any(isinstance(t, tuple) for _, t in el_props):
                raise ValueError(f"{path}: PLY element {name!r} with list properties "
                                 "precedes the vertices; unsupported")
            offset += n_el * np.dtype([(p, endian + t) for p, t in el_props]).itemsize
        dtype = np.dtype([(p, endian + t) for p, t in props])
        available = (len(data) - offset) // dtype.itemsize if len(data) > offset else 0
        is_last = all(n_el == 0 for _, n_el, _ in elements[index + 1:])
        if available < count or (is_last and available > count):
            raise ValueError(
                f"{path}: header/body mismatch: the header declares {count} vertices but the "
                f"body holds {available} ({dtype.itemsize} bytes each); the file is "
                "truncated or its header is wrong"
            )
        arr = np.frombuffer(data, dtype=dtype, count=count, offset=offset)
    points = _fields_to_points(arr, ("x", "y", "z"))
    colors = None if color_names is None else _fields_to_colors(arr, color_names, path)
    return points, colors


def _ply_ascii_vertices(
    path: Path, body: bytes, elements: list[tuple[str, int, list]], index: int
) -> NDArray[Any]:
    # In ASCII PLY every element instance is one line.
    lines = body.decode("ascii", errors="replace").splitlines()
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
    try:
        table = np.loadtxt(rows, dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{path}: malformed PLY body: {exc}") from None
    if table.shape[1] != len(props):
        raise ValueError(f"{path}: malformed PLY body: {table.shape[1]} values per vertex, "
                         f"the header declares {len(props)}")
    dtype = np.dtype([(p, t) for p, t in props])
    arr = np.empty(count, dtype=dtype)
    for j, (p, _) in enumerate(props):
        arr[p] = table[:, j]
    return arr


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
    if ascii:
        with open(path, "wb") as fh:
            fh.write(head)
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
    with open(path, "wb") as fh:
        fh.write(head)
        fh.write(arr.tobytes())


# --------------------------------------------------------------------------- PCD

_PCD_KEYS = ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT",
             "POINTS", "DATA")


def _pcd_header(path: Path, data: bytes) -> tuple[dict[str, list[str]], int]:
    header: dict[str, list[str]] = {}
    pos = 0
    while True:
        newline = data.find(b"\n", pos)
        if newline < 0:
            raise ValueError(f"{path}: malformed or truncated PCD header: no 'DATA' line")
        raw = data[pos:newline]
        pos = newline + 1
        try:
            line = raw.decode("ascii").strip()
        except UnicodeDecodeError:
            raise ValueError(f"{path}: malformed PCD header (not ASCII text)") from None
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        key = key.upper()
        if key not in _PCD_KEYS:
            raise ValueError(f"{path}: malformed PCD header: unknown keyword {key!r}")
        header[key] = values
        if key == "DATA":
            return header, pos


def _read_pcd(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    del n_points, seed  # clouds are read as they are
    data = path.read_bytes()
    header, body_start = _pcd_header(path, data)
    try:
        fields = header["FIELDS"]
        sizes = [int(s) for s in header["SIZE"]]
        types = [t.upper() for t in header["TYPE"]]
        counts = [int(c) for c in header.get("COUNT", ["1"] * len(fields))]
        width = int(header["WIDTH"][0])
        height = int(header.get("HEIGHT", ["1"])[0])
        n = int(header["POINTS"][0]) if "POINTS" in header else width * height
        mode = header["DATA"][0].lower()
    except (KeyError, IndexError, ValueError) as exc:
        raise ValueError(f"{path}: malformed PCD header: missing or bad {exc}") from None
    if not (len(fields) == len(sizes) == len(types) == len(counts)):
        raise ValueError(f"{path}: malformed PCD header: FIELDS, SIZE, TYPE and COUNT have "
                         f"different lengths ({len(fields)}, {len(sizes)}, {len(types)}, "
                         f"{len(counts)})")
    if width * height != n:
        raise ValueError(f"{path}: malformed PCD header: WIDTH*HEIGHT = {width * height} but "
                         f"POINTS = {n}")
    missing = [c for c in "xyz" if c not in fields]
    if missing:
        raise ValueError(f"{path}: PCD lacks fields {missing}; a cloud needs x, y, z")
    if n == 0:
        raise ValueError(f"{path}: the cloud is empty (0 points); check the file or export")
    columns: list[tuple[str, str, int]] = []
    for j, (name, size, kind, count) in enumerate(zip(fields, sizes, types, counts,
                                                      strict=True)):
        if kind not in ("F", "U", "I") or size not in (1, 2, 4, 8) or (kind == "F" and
                                                                      size < 4):
            raise ValueError(f"{path}: malformed PCD header: bad TYPE/SIZE {kind}{size} for "
                             f"field {name!r}")
        code = {"F": "f", "U": "u", "I": "i"}[kind] + str(size)
        unique = name if name != "_" else f"_pad{j}"
        columns.append((unique, "<" + code, count))
    dtype = np.dtype([(nm, code, (cnt,)) if cnt > 1 else (nm, code)
                      for nm, code, cnt in columns])
    if mode == "ascii":
        arr = _pcd_ascii(path, data[body_start:], columns, dtype, n)
    elif mode == "binary":
        available = (len(data) - body_start) // dtype.itemsize
        if available != n:
            raise ValueError(f"{path}: header/body mismatch: POINTS = {n} but the binary body "
                             f"holds {available} points of {dtype.itemsize} bytes; the file "
                             "is truncated or its header is wrong")
        arr = np.frombuffer(data, dtype=dtype, count=n, offset=body_start)
    elif mode == "binary_compressed":
        arr = _pcd_compressed(path, data[body_start:], columns, dtype, n)
    else:
        raise ValueError(f"{path}: unknown PCD DATA {mode!r} (ascii, binary, "
                         "binary_compressed)")
    points = _fields_to_points(arr, ("x", "y", "z"))
    colors = None
    for name in ("rgb", "rgba"):
        if name in fields:
            colors = _unpack_rgb(arr[name])
            break
    return points, colors


def _unpack_rgb(packed: NDArray[Any]) -> Colors:
    """PCL packs colour as 0x00RRGGBB (or 0xAARRGGBB) in 4 bytes read as float or uint."""
    if packed.dtype.itemsize != 4:
        raise ValueError("PCD rgb field must have SIZE 4")
    value = np.ascontiguousarray(packed).view(np.uint32)
    out = np.empty((len(value), 3), dtype=np.uint8)
    out[:, 0] = (value >> 16) & 0xFF
    out[:, 1] = (value >> 8) & 0xFF
    out[:, 2] = value & 0xFF
    return out


def _pcd_ascii(path: Path, body: bytes, columns: list[tuple[str, str, int]],
               dtype: np.dtype, n: int) -> NDArray[Any]:
    lines = [ln for ln in body.decode("ascii", errors="replace").splitlines() if ln.strip()]
    if len(lines) != n:
        raise ValueError(f"{path}: header/body mismatch: POINTS = {n} but the body holds "
                         f"{len(lines)} lines; the file is truncated or its header is wrong")
    width = sum(c for _, _, c in columns)
    try:
        table = np.loadtxt(lines, dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{path}: malformed PCD body: {exc}") from None
    if table.shape[1] != width:
        raise ValueError(f"{path}: malformed PCD body: {table.shape[1]} values per point, the "
                         f"header declares {width}")
    arr = np.empty(n, dtype=dtype)
    col = 0
    for name, code, count in columns:
        block = table[:, col:col + count]
        if name in ("rgb", "rgba") and code[1] == "f":
            # Packed colour printed as a float: round-trip through float32 bits.
            arr[name] = block[:, 0].astype(np.float32)
        elif code[1] in "ui":
            arr[name] = np.rint(block if count > 1 else block[:, 0]).astype(code)
        else:
            arr[name] = block if count > 1 else block[:, 0]
        col += count
    return arr


def _pcd_compressed(path: Path, body: bytes, columns: list[tuple[str, str, int]],
                    dtype: np.dtype, n: int) -> NDArray[Any]:
    if len(body) < 8:
        raise ValueError(f"{path}: truncated binary_compressed PCD: no size words")
    compressed, uncompressed = struct.unpack("<II", body[:8])
    if len(body) - 8 < compressed:
        raise ValueError(f"{path}: truncated binary_compressed PCD: {len(body) - 8} of "
                         f"{compressed} compressed bytes present")
    if uncompressed != n * dtype.itemsize:
        raise ValueError(f"{path}: header/body mismatch: POINTS = {n} needs "
                         f"{n * dtype.itemsize} bytes but the compressed body holds "
                         f"{uncompressed}")
    try:
        raw = lzf_decompress(body[8:8 + compressed], uncompressed)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    # binary_compressed stores the fields one after another (structure of arrays).
    arr = np.empty(n, dtype=dtype)
    offset = 0
    for name, code, count in columns:
        size = np.dtype(code).itemsize * count * n
        block = np.frombuffer(raw, dtype=code, count=n * count, offset=offset)
        arr[name] = block.reshape(n, count) if count > 1 else block
        offset += size
    return arr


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
    with open(path, "wb") as fh:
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


# --------------------------------------------------------------------------- text, numpy

_TEXT_COLOR_NAMES = {"r": 0, "red": 0, "g": 1, "green": 1, "b": 2, "blue": 2}


def _read_text(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    del n_points, seed
    text = path.read_text(encoding="utf-8", errors="replace")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith(
        ("#", "//"))]
    if not lines:
        raise ValueError(f"{path}: the cloud is empty (0 points); check the file or export")
    delimiter = "," if "," in lines[0] else (";" if ";" in lines[0] else None)

    def split(line: str) -> list[str]:
        return [w.strip() for w in line.split(delimiter)] if delimiter else line.split()

    names: list[str] | None = None
    first = split(lines[0])
    try:
        [float(w) for w in first]
    except ValueError:
        names = [w.strip().strip('"').lower() for w in first]
        lines = lines[1:]
    if not lines:
        raise ValueError(f"{path}: the cloud is empty (only a header line)")
    try:
        table = np.loadtxt(lines, dtype=np.float64, delimiter=delimiter, ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{path}: malformed text cloud (every row needs the same number of "
                         f"numeric columns): {exc}") from None
    ncols = table.shape[1]
    if names is not None:
        if len(names) != ncols:
            raise ValueError(f"{path}: header names {len(names)} columns but rows hold {ncols}")
        try:
            xyz = [names.index(c) for c in "xyz"]
        except ValueError:
            raise ValueError(f"{path}: header {names} lacks x, y, z columns") from None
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
        integral = np.all(cols == np.rint(cols))
        colors = _to_uint8(cols.astype(np.int64) if integral and cols.max() > 1 else cols,
                           str(path))
    return points, colors


def _read_numpy(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    del n_points, seed
    try:
        loaded = np.load(path, allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise ValueError(f"{path}: not a readable .npy/.npz file: {exc}") from None
    colors_arr = None
    if isinstance(loaded, np.lib.npyio.NpzFile):
        with loaded:
            keys = list(loaded.keys())
            if "points" in keys:
                arr = loaded["points"]
                colors_arr = loaded["colors"] if "colors" in keys else None
            elif len(keys) == 1:
                arr = loaded[keys[0]]
            else:
                raise ValueError(f"{path}: .npz holds {keys}; name the cloud 'points' "
                                 "(and its colour 'colors')")
    else:
        arr = loaded
    if arr.ndim != 2 or arr.shape[1] not in (3, 6):
        raise ValueError(f"{path}: array must have shape (n, 3) or (n, 6), got {arr.shape}")
    points = np.asarray(arr[:, :3], dtype=np.float64)
    if arr.shape[1] == 6:
        colors_arr = arr[:, 3:]
    colors = None
    if colors_arr is not None:
        if colors_arr.shape != (len(points), 3):
            raise ValueError(f"{path}: colors must have shape ({len(points)}, 3), got "
                             f"{colors_arr.shape}")
        colors = _to_uint8(np.asarray(colors_arr), str(path))
    return np.ascontiguousarray(points), colors


# --------------------------------------------------------------------------- meshes


def _load_trimesh(path: Path) -> Any:
    import trimesh

    try:
        loaded = trimesh.load(path, force="mesh", process=False)
        if len(loaded.vertices) == 0 and len(loaded.faces) == 0:
            # Forced to a mesh, a file of vertices only (an OBJ point-cloud export) comes
            # back empty; loaded as it is, it is a point cloud.
            loaded = trimesh.load(path, process=False)
    except Exception as exc:  # trimesh raises many types for bad files
        raise ValueError(f"{path}: could not read the mesh: {exc}") from None
    return loaded


def _read_mesh(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    n_points = _check_n_points(n_points)
    mesh = _load_trimesh(path)
    vertices = np.asarray(getattr(mesh, "vertices", np.empty((0, 3))), dtype=np.float64)
    faces = getattr(mesh, "faces", None)
    if faces is None or len(faces) == 0:
        if len(vertices) == 0:
            raise ValueError(f"{path}: the mesh is empty (no vertices); check the export")
        logger.info("%s: no faces; reading the %d vertices as a cloud", path, len(vertices))
        return vertices, None
    return sample_mesh(mesh, n_points, seed), None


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
