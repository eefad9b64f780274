"""Meshes: OBJ, STL (binary and ASCII), OFF and GLB parsed here (GLB's content through
trimesh), PLY meshes through :mod:`.ply`, and :func:`sample_mesh` over any of them.

OBJ and OFF files of the common shape go through a fast path (regular expressions and one
numpy conversion); any other file, or a damaged one, through a line parser that names the
line at fault.
"""

from __future__ import annotations

import logging
import os
import re
import struct
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from graspkb.kb.constants import MESH_SAMPLE_POINTS

from .arrays import Colors, Points
from .limits import is_count
from .ply import read_ply_mesh
from .tables import parse_floats
from .triangles import check_n_points, fan_triangulate, sample_file_mesh, sample_triangles

__all__ = ["MESH_EXTENSIONS", "MESH_PARSERS", "sample_mesh", "read_mesh"]

logger = logging.getLogger(__name__)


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
    n = check_n_points(n)
    if isinstance(mesh_or_path, (str, os.PathLike)):
        path = Path(mesh_or_path)
        if not path.exists():
            raise FileNotFoundError(f"mesh file not found: {path}")
        try:
            tri = _file_mesh(path)[1]
        except MemoryError:
            raise ValueError(f"{path}: too large to load into this machine's memory "
                             f"({path.stat().st_size} bytes)") from None
        return sample_file_mesh(path, np.empty((0, 3, 3)) if tri is None else tri, n,
                                 seed)[0]
    vertices = np.asarray(mesh_or_path.vertices, dtype=np.float64)
    faces = np.asarray(getattr(mesh_or_path, "faces", ()), dtype=np.int64)  # a PointCloud
    return sample_triangles(vertices[faces].reshape(-1, 3, 3), n, seed)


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
        return vertices, fan_triangulate(path, vertices, index, "face", len(data))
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
    vertices = parse_floats(path, words, lambda k: word_lines[k // 3]).reshape(-1, 3)
    if not faces:
        return vertices, None
    polys = _obj_faces(path, faces, n_vertices)
    return vertices, fan_triangulate(path, vertices, polys, "face", len(data))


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
    """Binary or ASCII STL: (no vertices, triangles (t, 3, 3))."""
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
    corners = parse_floats(path, words, lambda k: word_lines[k // 3])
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
    """OFF (and COFF, NOFF, CNOFF): (vertices, triangles (t, 3, 3) or None without faces)."""
    fast = _off_mesh_fast(data)
    if fast is not None:
        vertices, index = fast
        if index is None:
            return vertices, None
        return vertices, fan_triangulate(path, vertices, index, "face", len(data))
    n_vertices, n_faces, rest = _off_header(path, data)
    words: list[str] = []
    for number, parts in rest[:n_vertices]:
        if len(parts) < 3:
            raise ValueError(f"{path}: line {number} has {len(parts)} numbers, expected 3 "
                             "(x y z)")
        words += parts[:3]
    vertices = parse_floats(path, words, lambda k: rest[k // 3][0]).reshape(-1, 3)
    polys = _off_faces(path, rest[n_vertices:n_vertices + n_faces], n_vertices)
    if len(polys) == 0:
        return vertices, None
    return vertices, fan_triangulate(path, vertices, polys, "face", len(data))


_OffLines = list[tuple[int, list[str]]]  # (line number, words) of the non-blank lines


def _off_header(path: Path, data: bytes) -> tuple[int, int, _OffLines]:
    """An OFF file's vertex and face counts, and its lines after them."""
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
    if len(counts) not in (2, 3) or not all(map(is_count, counts)):
        raise ValueError(f"{path}: malformed OFF header: expected the counts 'vertices faces "
                         "edges'")
    n_vertices, n_faces = int(counts[0]), int(counts[1])
    if n_vertices + n_faces > len(rest):
        raise ValueError(f"{path}: header/body mismatch: the header declares {n_vertices} "
                         f"vertices and {n_faces} faces but the file has {len(rest)} more "
                         "lines; the file is truncated or its header is wrong")
    return n_vertices, n_faces, rest


def _off_faces(path: Path, face_rows: _OffLines, n_vertices: int) -> Any:
    """OFF face lines as vertex indices: an (m, k) array when every face has k vertices and
    the same colour width (one numpy conversion), else index lists, checked line by line."""
    if face_rows and len({len(parts) for _, parts in face_rows}) == 1 and len(
            {parts[0] for _, parts in face_rows}) == 1 and is_count(face_rows[0][1][0]):
        k = int(face_rows[0][1][0])  # every face: the same length, and the same colour width
        if 3 <= k < len(face_rows[0][1]):
            try:
                index = np.array([parts[1:1 + k] for _, parts in face_rows]).astype(np.int64)
            except (ValueError, OverflowError):
                index = None  # the slow path finds the line
            if index is not None and (index >= 0).all() and index.max() < n_vertices:
                return index
    polys = []
    for number, parts in face_rows:
        if not is_count(parts[0]) or len(parts) < 1 + int(parts[0]):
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
    return polys


def _glb_mesh(path: Path, data: bytes) -> tuple[Points, NDArray[np.float64] | None]:
    """Binary glTF 2.0 through trimesh, its container checked here first: (vertices,
    triangles (t, 3, 3) or None without faces)."""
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
    return vertices, fan_triangulate(path, vertices, faces, "face", len(data))


# The one list of mesh formats: a suffix is a mesh format iff it has a parser here.
MESH_PARSERS = {".obj": _obj_mesh, ".stl": _stl_mesh, ".off": _off_mesh, ".glb": _glb_mesh,
                ".ply": read_ply_mesh}
MESH_EXTENSIONS = tuple(MESH_PARSERS)


def _file_mesh(path: Path) -> tuple[Points, NDArray[np.float64] | None]:
    """A mesh file's vertices and triangle corners (t, 3, 3), None without faces."""
    parser = MESH_PARSERS.get(path.suffix.lower())
    if parser is None:
        raise ValueError(f"{path}: unknown mesh extension; supported: "
                         f"{', '.join(MESH_PARSERS)}")
    data = path.read_bytes()
    return parser(path, data)


def read_mesh(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    """Sample a mesh file's surface, or read its vertices as a cloud when it has no faces.

    Parameters
    ----------
    path : Path
        A file of a suffix in :data:`MESH_EXTENSIONS`.
    n_points : int
        Points sampled (area-weighted).
    seed : int or None
        Seed of the sampling.

    Returns
    -------
    points : ndarray, shape (n_points, 3) or (v, 3), float64
        Surface samples, or the vertices of a mesh without faces, in the file's units.
    colors : None

    Raises
    ------
    ValueError
        A damaged file, a mesh with neither faces nor vertices, or nothing to sample.
    """
    n_points = check_n_points(n_points)
    vertices, tri = _file_mesh(path)
    if tri is None:
        if len(vertices) == 0:
            raise ValueError(f"{path}: the mesh is empty (no vertices): an empty export, or "
                             "not a mesh file at all")
        logger.info("%s: no faces; reading the %d vertices as a cloud", path, len(vertices))
        return vertices, None
    return sample_file_mesh(path, tri, n_points, seed)
