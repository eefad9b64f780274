"""Mesh geometry shared by every mesh format: polygons fanned into triangles (indices
checked, size bounded), and points sampled uniformly over the triangles' surface."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .arrays import Points
from .limits import check_budget

__all__ = ["check_n_points", "fan_triangulate", "sample_triangles", "sample_file_mesh"]


def check_n_points(n: int) -> int:
    """``n`` as the number of points to sample: a positive integer (not a bool).

    Parameters
    ----------
    n : int
        The requested number of points (the ``n_points`` option).

    Returns
    -------
    int
        ``n`` as a Python ``int``.

    Raises
    ------
    ValueError
        Anything else, naming ``n_points``.
    """
    if isinstance(n, (bool, np.bool_)) or int(n) != n or n < 1:
        raise ValueError(f"n_points must be a positive integer, got {n!r}")
    return int(n)


def fan_triangulate(path: Path, vertices: Points, polys: Any, what: str,
                    size: int) -> NDArray[np.float64]:
    """Fan-triangulate polygons over ``vertices`` into triangle corners, checking every index.

    Parameters
    ----------
    path : Path
        The file, for the message.
    vertices : ndarray, shape (v, 3), float64
        The file's vertices, in its units.
    polys : ndarray, shape (m, k), or list of sequences of int
        0-based vertex indices of each polygon (k >= 3).
    what : str
        What a polygon is called in the messages ("face").
    size : int
        Bytes of the file: the triangles' memory is bounded by it (:func:`check_budget`).

    Returns
    -------
    ndarray, shape (t, 3, 3), float64
        The corners of each triangle.

    Raises
    ------
    ValueError
        A polygon of fewer than 3 vertices, an index that is no integer or names no vertex,
        or more triangles than the file's size allows.
    """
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
    check_budget(path, len(tris) * 3 * 72, size, "its triangles")
    return vertices[tris]


def sample_triangles(tri: NDArray[np.float64], n: int, seed: int | None) -> Points:
    """Sample ``n`` points uniformly (area-weighted) over triangles.

    Parameters
    ----------
    tri : ndarray, shape (t, 3, 3), float64
        Triangle corners.
    n : int
        Points to sample.
    seed : int or None
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    ndarray, shape (n, 3), float64
        In the units of ``tri``.

    Raises
    ------
    ValueError
        No triangles, a non-finite corner, or zero total area.
    """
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


def sample_file_mesh(path: Path, tri: NDArray[np.float64], n: int,
                     seed: int | None) -> tuple[Points, None]:
    """:func:`sample_triangles` of a mesh file, as a reader's (points, no colours).

    Parameters
    ----------
    path : Path
        The mesh file, for the message.
    tri : ndarray, shape (t, 3, 3), float64
        The mesh's triangle corners, in the file's units.
    n : int
        Points to sample (checked by :func:`check_n_points`).
    seed : int or None
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    points : ndarray, shape (n, 3), float64
        In the file's units.
    colors : None

    Raises
    ------
    ValueError
        As :func:`sample_triangles` (or a bad ``n``), the message naming ``path``.
    """
    try:
        return sample_triangles(tri, check_n_points(n), seed), None
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
