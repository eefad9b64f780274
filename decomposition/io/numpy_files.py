"""NPY / NPZ clouds, read from their headers without ``numpy.load`` (so never a pickle),
each declared size checked against the file before its data is read."""

from __future__ import annotations

import os
import struct
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from .arrays import Colors, Points, to_uint8
from .limits import check_budget

__all__ = ["read_numpy"]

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
        fields: Mapping[str, Any] = dtype.fields or {}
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
    out: list[NDArray[Any] | None] = []
    for info, what in ((chosen, "its points array"), (color, "its colors array")):
        if info is None:
            out.append(None)
            continue
        check_budget(path, info.file_size, size, what)
        try:
            with archive.open(info) as member:
                out.append(_npy_array(path, member, info.file_size, what))
                if member.read(1):
                    raise ValueError(f"{path}: {what} is longer than its header says")
        except damaged:
            raise ValueError(message) from None
    return cast(NDArray[Any], out[0]), out[1]  # chosen is never None


def _check_numeric(path: Path, arr: NDArray[Any], what: str) -> None:
    if arr.dtype.names is not None or arr.dtype.kind not in "fiu":
        raise ValueError(f"{path}: {what} must hold numbers, not {arr.dtype.name} values")


def read_numpy(path: Path, *, n_points: int, seed: int | None) -> tuple[Points, Colors | None]:
    """Read an NPY or NPZ cloud, never unpickling anything.

    An ``(n, 3)`` or ``(n, 6)`` array of floats or integers (the last three columns colour),
    or a record array with ``x y z`` (and ``red green blue`` or ``r g b``) fields; an NPZ
    holds ``points`` (and optionally ``colors``) or a single array.

    Parameters
    ----------
    path : Path
        An ``.npy`` or ``.npz`` file (told apart by its signature, not its suffix).
    n_points, seed
        Unused (the signature of every reader): a cloud is read as it is.

    Returns
    -------
    points : ndarray, shape (n, 3), float64
        In the file's units; NaN rows kept (``load_cloud`` drops them).
    colors : ndarray, shape (n, 3), uint8, or None

    Raises
    ------
    ValueError
        A damaged file or archive, pickled data, or arrays of another shape or type.
    """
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
        colors = to_uint8(np.asarray(colors_arr), str(path))
    return points, colors


# --------------------------------------------------------------------------- meshes
