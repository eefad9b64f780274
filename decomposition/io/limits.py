"""Reading limits: what a reader may allocate for what a file declares, and how it reads.

Every reader reads a header before its body and checks what the header declares against
the size of the file before it allocates anything for it, so a damaged or hostile file
(a 136-byte PCD claiming 4 GiB) is refused in microseconds. Error messages say which
line or field is wrong and never repeat the file's own words (only numbers graspkb
parsed, and names from the format's own vocabulary).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "MAX_HEADER_BYTES",
    "LZF_MAX_EXPANSION",
    "MAX_EXPANSION",
    "ALLOC_SLACK",
    "MAX_POINT_BYTES",
    "check_budget",
    "read_head",
    "read_records",
    "is_count",
]

# A header longer than this is not one (real PLY and PCD headers take a few KiB): reading
# stops there instead of scanning a whole binary file for an end marker.
MAX_HEADER_BYTES = 1 << 20
# LZF's largest expansion: its longest back-reference (control byte 7 << 5 with an extra
# length byte 255 and an offset byte: 3 input bytes) writes 7 + 255 + 2 = 264 bytes, and a
# literal run writes fewer bytes than it reads, so c bytes of LZF decompress to at most
# 264 / 3 = 88 c bytes. A binary_compressed PCD claiming more is corrupt, not large.
LZF_MAX_EXPANSION = 264 // 3
# What a reader may allocate for what a file declares, per byte of the file, plus a
# constant. An uncompressed format must hold every value it declares, and each header
# count is checked against the bytes present (float64 points from 4-byte floats: 2x, from
# 1-byte integers: 8x, from ASCII text: at most 4x), so what can claim more is refused
# past this budget: an NPZ member (deflate can reach 1032x) and a mesh's triangles (216
# bytes each with the sampler's edges: a polygon of many vertices fans out). binary_
# compressed PCD is bounded by the LZF limit above instead (its float64 points: at most
# 2 x 88 bytes per file byte): a mostly-NaN organised cloud can legitimately compress
# past 64-fold.
MAX_EXPANSION = 64
ALLOC_SLACK = 1 << 20
# A point record larger than this is no point (PCL's largest descriptor, VFH, is 1.3 KiB).
MAX_POINT_BYTES = 1 << 20


def check_budget(path: Path, nbytes: int, file_size: int, what: str) -> None:
    """Refuse an allocation that no honest file of ``file_size`` bytes can need.

    Parameters
    ----------
    path : Path
        The file, for the message.
    nbytes : int
        Bytes the reader would allocate for what the file declares.
    file_size : int
        Bytes of the file.
    what : str
        What the allocation is for ("its triangles"), for the message.

    Raises
    ------
    ValueError
        ``nbytes`` exceeds ``MAX_EXPANSION * file_size + ALLOC_SLACK``.
    """
    if nbytes > MAX_EXPANSION * file_size + ALLOC_SLACK:
        raise ValueError(f"{path}: corrupt file: {what} would need {nbytes} bytes, more than "
                         f"{MAX_EXPANSION} times the file's {file_size}")


def read_head(fh: Any, path: Path, find_end: Callable[[bytes], int | None],
              what: str) -> tuple[bytes, int]:
    """Read the start of an open file until ``find_end(data)`` gives the body offset.

    Parameters
    ----------
    fh : binary file
        Open at its start.
    path : Path
        The file, for the message.
    find_end : callable
        ``find_end(data)`` is the offset where the body starts, or None while ``data``
        holds no end of the header yet.
    what : str
        The header and its end marker ("PLY header: no 'end_header' line").

    Returns
    -------
    data : bytes
        What was read (the header and possibly the start of the body).
    body_start : int
        The body's offset in the file.

    Raises
    ------
    ValueError
        The file ends before its header does, or no end within ``MAX_HEADER_BYTES``.
    """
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
        if len(data) >= MAX_HEADER_BYTES:
            raise ValueError(f"{path}: malformed {what}: no end within the first "
                             f"{MAX_HEADER_BYTES} bytes")


def read_records(fh: Any, dtype: np.dtype, count: int) -> NDArray[Any] | None:
    """``count`` records from the file's position, read straight into their array.

    One copy, no file-descriptor juggling as ``numpy.fromfile`` does.

    Parameters
    ----------
    fh : binary file
        Positioned at the first record.
    dtype : numpy.dtype
        One record (a structured dtype).
    count : int
        Records to read; the caller has checked them against the file's size.

    Returns
    -------
    ndarray, shape (count,), or None
        The records; None if the file is shorter (it shrank while read).
    """
    arr = np.empty(count, dtype=dtype)
    view = arr.data.cast("B")
    done = 0
    while done < len(view):
        got = fh.readinto(view[done:])
        if not got:
            return None
        done += got
    return arr


def is_count(word: str) -> bool:
    """Whether ``word`` is a non-negative decimal integer of at most 18 digits.

    ASCII only: ``str.isdigit`` also takes superscripts and other scripts' digits, which
    ``int()`` refuses.

    Parameters
    ----------
    word : str
        One word of a header.

    Returns
    -------
    bool
    """
    return word.isascii() and word.isdigit() and len(word) <= 18
