"""The frame-file format: the levelling of ``graspkb clean --level --transform``, read by
``graspkb query --frame``.

``{"graspkb": "frame", "version": 1, "cloud", "world_T_input", "plane"}``; the fields are
documented, and checked, by ``graspkb/synthesis/formats/schemas/frame.schema.json``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb.files import atomic_write
from graspkb.kb.rotations import check_transform
from graspkb.synthesis.formats.documents import (
    check_format,
    document_errors,
    document_name,
    read_document,
    validate,
)

__all__ = ["FRAME_FORMAT", "FRAME_VERSION", "load_frame", "save_frame"]

FRAME_FORMAT = "frame"
FRAME_VERSION = 1


def save_frame(path: str | Path, world_T_input: ArrayLike, plane: ArrayLike | None = None,
               cloud: str | None = None) -> Path:
    """Write the frame file of ``graspkb clean --level --transform``.

    Parameters
    ----------
    path : str or Path
        The file written (whole or not at all).
    world_T_input : array_like, shape (4, 4)
        The sensor frame -> the world (z up, table at z = 0), a rigid transform (m).
    plane : array_like, shape (4,), optional
        The table plane ``(a, b, c, d)`` found in the sensor's frame (m).
    cloud : str, optional
        The cloud levelled, named from the file's folder.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        ``world_T_input`` is not a rigid (4, 4) transform.
    OSError
        ``path`` cannot be written.
    """
    T = check_transform(world_T_input, "world_T_input")
    cloud = None if cloud is None else document_name(cloud, path)
    doc = {"graspkb": FRAME_FORMAT, "version": FRAME_VERSION, "cloud": cloud,
           "world_T_input": T.tolist(),
           "plane": None if plane is None else [float(v) for v in np.ravel(plane)]}
    path = Path(path)
    with atomic_write(path, "w", encoding="utf-8") as fh:
        fh.write(json.dumps(doc, indent=2) + "\n")
    return path


def load_frame(path: str | Path) -> NDArray[np.float64]:
    """The ``world_T_input`` of a frame file of :func:`save_frame`.

    Parameters
    ----------
    path : str or Path
        The frame file (``graspkb clean --level --transform``).

    Returns
    -------
    ndarray, shape (4, 4), float64
        The sensor frame -> the world (z up, table at z = 0), a rigid transform (m).

    Raises
    ------
    ValueError, OSError
        A missing, unreadable or malformed file: one line naming it and what is wrong.
    """
    path = Path(path)
    doc = read_document(path, "frame file")
    with document_errors(path, "frame file"):
        return _checked_frame(doc, path)


def _checked_frame(doc: Any, path: Path) -> NDArray[np.float64]:
    check_format(doc, path, FRAME_FORMAT, "frame file", version=FRAME_VERSION,
                 hint="; write one with graspkb clean --level --transform")
    validate(doc, "frame", path)
    return check_transform(doc["world_T_input"], f"{path}: world_T_input")
