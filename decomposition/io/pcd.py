"""PCD (PCL's point cloud data, v0.7): ``DATA ascii``, ``binary`` and ``binary_compressed``
(LZF, decompressed here), and the PCD writer.

Fields ``x y z`` (COUNT 1) and optional ``rgb``/``rgba`` packed in a float or unsigned int;
other fields, of any COUNT, are skipped.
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

from .arrays import Colors, Points, fields_to_points
from .limits import LZF_MAX_EXPANSION, MAX_POINT_BYTES, is_count, read_head, read_records
from .tables import numbered_body, numeric_table

__all__ = ["PcdField", "lzf_decompress", "read_pcd", "write_pcd"]


def lzf_decompress(data: bytes, expected_size: int) -> bytes:
    """Decompress LZF data (liblzf format, as PCD ``binary_compressed`` uses).

    A control byte ``c < 32`` starts a literal run of ``c + 1`` bytes; otherwise
    ``c >> 5`` is the back-reference length minus 2 (7 means one more length byte follows)
    and the low five bits with the next byte give the offset minus 1.

    Parameters
    ----------
    data : bytes
        The compressed stream.
    expected_size : int
        Bytes it decompresses to (the PCD body's second size word).

    Returns
    -------
    bytes
        ``expected_size`` bytes.

    Raises
    ------
    ValueError
        Corrupt input (a reference before the start, a run past the end, wrong size), or
        an ``expected_size`` that no LZF data of this length can reach (88 bytes out per
        byte in: see ``LZF_MAX_EXPANSION``), refused before it is allocated.
    """
    if expected_size < 0 or expected_size > LZF_MAX_EXPANSION * len(data):
        raise ValueError(f"corrupt LZF data: {len(data)} bytes cannot decompress to "
                         f"{expected_size} (LZF expands at most {LZF_MAX_EXPANSION}-fold)")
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
    if not is_count(word) or int(word) < least:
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
    if offset > MAX_POINT_BYTES:
        raise ValueError(f"{path}: malformed PCD header: a point of {offset} bytes "
                         "(SIZE x COUNT) is no point record")
    if n == 0:
        raise ValueError(f"{path}: the cloud is empty (0 points); check the file or export")
    return index, fields, n, mode


def read_pcd(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    """Read a PCD cloud (``DATA ascii``, ``binary`` or ``binary_compressed``).

    Parameters
    ----------
    path : Path
        A ``.pcd`` file.
    n_points, seed
        Unused (the signature of every reader): a cloud is read as it is.

    Returns
    -------
    points : ndarray, shape (n, 3), float64
        In the file's units; NaN rows kept (``load_cloud`` drops them).
    colors : ndarray, shape (n, 3), uint8, or None
        Unpacked from an ``rgb`` or ``rgba`` field, when there is one.

    Raises
    ------
    ValueError
        A damaged or unsupported file, in one line naming it.
    """
    del n_points, seed  # clouds are read as they are
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        head, body_start = read_head(fh, path, _pcd_header_end,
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
            arr = read_records(fh, dtype, n)
            if arr is None:
                raise ValueError(f"{path}: truncated PCD body (the file shrank while read)")
            points = fields_to_points(arr, (f"f{index['x']}", f"f{index['y']}",
                                           f"f{index['z']}"))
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
    table = numeric_table(path, lines, numbered_body(body, header_lines + 1), int(columns[-1]))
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


def write_pcd(path: Path, points: Points, colors: Colors | None, ascii: bool) -> None:
    """Write a PCD v0.7 cloud: float32 ``x y z`` and an optional packed ``rgb``.

    Parameters
    ----------
    path : Path
        Replaced whole or not at all (:func:`kb.files.atomic_write`).
    points : ndarray, shape (n, 3), float64
        Finite, checked by the caller.
    colors : ndarray, shape (n, 3), uint8, or None
    ascii : bool
        ``DATA ascii`` instead of ``DATA binary``.
    """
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
