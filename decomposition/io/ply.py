"""PLY (Stanford polygon file): clouds and meshes, ascii and binary of both byte orders.

A ``vertex`` element with ``x y z`` and optional colour ``red green blue`` (or ``r g b``,
``diffuse_red …``) as integers 0-255 or floats 0-1 is a cloud; a PLY with a non-empty
``face`` element is a mesh, sampled over its surface. Binary bodies are read straight into
a record array whose dtype the header gives.
"""

from __future__ import annotations

import os
import re
import struct
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from graspkb.kb.files import atomic_write

from .arrays import Colors, Points, fields_to_colors, fields_to_points
from .limits import MAX_HEADER_BYTES, is_count, read_head, read_records
from .tables import numbered_rows, numeric_table
from .triangles import fan_triangulate, sample_file_mesh

__all__ = ["PlyElement", "read_ply", "read_ply_mesh", "write_ply"]

# PLY scalar types (both the original names and the sized aliases of the spec).
_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_PLY_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
# Colour property triples, first match wins.
_COLOR_NAMES = (("red", "green", "blue"), ("r", "g", "b"),
                ("diffuse_red", "diffuse_green", "diffuse_blue"))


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
            if len(words) != 3 or not is_count(words[2]):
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


def read_ply(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    """Read a PLY cloud, or sample a PLY mesh (one with a non-empty ``face`` element).

    Parameters
    ----------
    path : Path
        A ``.ply`` file, ascii or binary of either byte order.
    n_points : int
        Points sampled from a mesh; ignored for a cloud.
    seed : int or None
        Seed of the mesh sampling.

    Returns
    -------
    points : ndarray, shape (n, 3), float64
        In the file's units; NaN rows kept (``load_cloud`` drops them).
    colors : ndarray, shape (n, 3), uint8, or None
        The vertices' RGB when they have colour properties; None for a mesh.

    Raises
    ------
    ValueError
        A damaged or unsupported file, in one line naming it.
    """
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        start = fh.read(5)
        if not (start.startswith(b"ply\n") or start.startswith(b"ply\r\n")):
            raise ValueError(f"{path}: not a PLY file (it must start with the line 'ply')")
        fh.seek(0)
        head, body_start = read_head(fh, path, _ply_header_end,
                                     "PLY header: no 'end_header' line")
        fmt, elements = _ply_header(path, head[:body_start])
        endian = _PLY_FORMATS[fmt]
        header_lines = head.count(b"\n", 0, body_start)
        if any(name == "face" and count > 0 for name, count, _ in elements):
            least = sum(count * _ply_record_size(props)[0] for _, count, props in elements)
            if endian is not None and least > size - body_start:
                raise ValueError(f"{path}: header/body mismatch: the header's elements need "
                                 f"at least {least} bytes but the body holds "
                                 f"{size - body_start}; the file is truncated or its header "
                                 "is wrong")
            fh.seek(body_start)
            tri = _ply_mesh(path, fmt, elements, fh.read(), header_lines)
            return sample_file_mesh(path, tri, n_points, seed)
        index, color_names = _ply_vertex_element(path, elements)
        if endian is None:
            fh.seek(body_start)
            arr = _ply_ascii_vertices(path, fh.read(), elements, index, header_lines)
        else:
            arr = _ply_binary_vertices(path, fh, elements, index, endian, body_start, size)
    points = fields_to_points(arr, ("x", "y", "z"))
    colors = None if color_names is None else fields_to_colors(arr, color_names, path)
    return points, colors


def _ply_vertex_element(path: Path, elements: list[PlyElement]
                        ) -> tuple[int, tuple[str, str, str] | None]:
    """Check a cloud's vertex element: (its index among the elements, its colour names)."""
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
    return index, color_names


def _ply_binary_vertices(path: Path, fh: Any, elements: list[PlyElement], index: int,
                         endian: str, body_start: int, size: int) -> NDArray[Any]:
    """The vertex records of a binary PLY, their count checked against the file's size."""
    _, count, props = elements[index]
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
    arr = read_records(fh, dtype, count)
    if arr is None:
        raise ValueError(f"{path}: truncated PLY body (the file shrank while read)")
    return arr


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
    table = numeric_table(path, rows, numbered_rows(rows, first), len(props))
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
                table = numeric_table(path, rows, numbered_rows(rows, first), len(props))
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
                vertices = fields_to_points(arr, ("x", "y", "z"))
            pos += count * record
            continue
        faces, pos = _ply_binary_lists(path, body, pos, count, props, endian)
        if name == "face":
            polys = faces
    if vertices is None:
        raise ValueError(f"{path}: PLY has faces but no 'vertex' element")
    return fan_triangulate(path, vertices, polys, "face", len(body))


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
            if at >= len(words) or not is_count(words[at]):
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


def write_ply(path: Path, points: Points, colors: Colors | None, ascii: bool) -> None:
    """Write a PLY cloud: float32 ``x y z`` and optional uchar ``red green blue``.

    Parameters
    ----------
    path : Path
        Replaced whole or not at all (:func:`kb.files.atomic_write`).
    points : ndarray, shape (n, 3), float64
        Finite, checked by the caller.
    colors : ndarray, shape (n, 3), uint8, or None
    ascii : bool
        ``format ascii 1.0`` instead of ``binary_little_endian``.
    """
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


def read_ply_mesh(path: Path, data: bytes) -> tuple[Points, NDArray[np.float64] | None]:
    """The triangles of a PLY file's faces, for :func:`~.meshes.sample_mesh`.

    Parameters
    ----------
    path : Path
        The file, for the messages.
    data : bytes
        The whole file.

    Returns
    -------
    vertices : ndarray, shape (0, 3), float64
        Empty: a PLY without faces is read as a cloud by :func:`read_ply`, not here.
    triangles : ndarray, shape (t, 3, 3), float64, or None
        The faces' corners, fan-triangulated, in the file's units; None without faces.

    Raises
    ------
    ValueError
        Not a PLY file, no ``end_header`` line, or a malformed face or vertex element,
        naming ``path``.
    """
    if not (data.startswith(b"ply\n") or data.startswith(b"ply\r\n")):
        raise ValueError(f"{path}: not a PLY file (it must start with the line 'ply')")
    body_start = _ply_header_end(data[:MAX_HEADER_BYTES])
    if body_start is None:
        raise ValueError(f"{path}: malformed or truncated PLY header: no 'end_header' line")
    fmt, elements = _ply_header(path, data[:body_start])
    if not any(name == "face" and count > 0 for name, count, _ in elements):
        return np.empty((0, 3)), None
    return np.empty((0, 3)), _ply_mesh(path, fmt, elements, data[body_start:],
                                       data.count(b"\n", 0, body_start))
