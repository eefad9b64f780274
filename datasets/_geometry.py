"""Mesh building blocks for the object generators, and small geometry helpers.

Every builder returns a closed, convex :class:`trimesh.Trimesh` in metres, so that an
object assembled from them has a collision model that is exactly the union of its
pieces. Nothing here needs ``rtree`` or ``embree``: the closest-point query is a
vectorised brute force over triangles, which is fast for the few hundred points and
the few thousand triangles the generators deal with.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from graspkb.kb.files import atomic_write

__all__ = [
    "box",
    "closest_point",
    "ellipsoid",
    "frustum",
    "rounded_box",
    "sphere_cap",
    "superquadric_mesh",
    "tube",
    "write_obj",
]

SECTIONS = 48  # facets around a solid of revolution: < 0.2 % radius error
SPHERE_SUBDIVISIONS = 3  # icosphere level for ellipsoids (642 vertices)
JOINT_SUBDIVISIONS = 2  # icosphere level of the spheres whose hulls make tubes


def frustum(r0: float, r1: float, z0: float, z1: float,
            sections: int = SECTIONS) -> trimesh.Trimesh:
    """Closed truncated cone about the z axis, radius ``r0`` at ``z0`` and ``r1`` at ``z1``.

    A cylinder is ``r0 == r1``; a cone has ``r1 == 0``.

    Parameters
    ----------
    r0, r1 : float
        Radii at the two ends, m.
    z0, z1 : float
        Heights of the two ends, m.
    sections : int
        Facets around the axis.

    Returns
    -------
    trimesh.Trimesh
        Closed, outward-wound, metres.
    """
    profile = [[0.0, z0], [r0, z0], [r1, z1], [0.0, z1]]
    if r1 == 0.0:
        profile = profile[:3]
    return trimesh.creation.revolve(np.asarray(profile, dtype=float), sections=sections)


def sphere_cap(rim_radius: float, depth: float, z0: float = 0.0, n: int = 12,
               sections: int = SECTIONS) -> trimesh.Trimesh:
    """Solid spherical cap (a filled bowl) resting on ``z0``, flat face up at ``z0 + depth``.

    Parameters
    ----------
    rim_radius : float
        Radius of the flat face, m.
    depth : float
        Height of the cap, m.
    z0 : float
        Height of its lowest point, m.
    n : int
        Profile points from the pole to the rim.
    sections : int
        Facets around the axis.

    Returns
    -------
    trimesh.Trimesh
        Closed, outward-wound, metres.
    """
    rho = (rim_radius**2 + depth**2) / (2.0 * depth)  # radius of the sphere
    # Angle from the bottom pole up to the rim.
    alpha = np.arcsin(np.clip(rim_radius / rho, 0.0, 1.0))
    if depth > rho:
        alpha = np.pi - alpha
    ang = np.linspace(0.0, alpha, n)
    profile = np.column_stack([rho * np.sin(ang), z0 + rho * (1.0 - np.cos(ang))])
    profile = np.vstack([[0.0, z0], profile[1:], [0.0, z0 + depth]])
    return trimesh.creation.revolve(profile, sections=sections)


def box(extents: ArrayLike, center: ArrayLike = (0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """Axis-aligned box.

    Parameters
    ----------
    extents : array_like, shape (3,)
        Full side lengths, m.
    center : array_like, shape (3,)
        m.

    Returns
    -------
    trimesh.Trimesh
        Closed, outward-wound, metres.
    """
    m = trimesh.creation.box(extents=np.asarray(extents, dtype=float))
    m.apply_translation(np.asarray(center, dtype=float))
    return m


def rounded_box(extents: ArrayLike, radius: float,
                center: ArrayLike = (0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """Box with edges rounded by ``radius``: the convex hull of eight corner spheres.

    Parameters
    ----------
    extents : array_like, shape (3,)
        Full side lengths, m.
    radius : float
        Edge radius, m (at most 0.49 of the shortest side).
    center : array_like, shape (3,)
        m.

    Returns
    -------
    trimesh.Trimesh
        Closed, outward-wound, metres.
    """
    ext = np.asarray(extents, dtype=float)
    radius = float(min(radius, 0.49 * ext.min()))
    half = ext / 2.0 - radius
    ball = trimesh.creation.icosphere(subdivisions=JOINT_SUBDIVISIONS, radius=radius)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    pts = (ball.vertices[None, :, :] + (corners * half)[:, None, :]).reshape(-1, 3)
    hull = trimesh.convex.convex_hull(pts)
    hull.apply_translation(np.asarray(center, dtype=float))
    return hull


def ellipsoid(radii: ArrayLike, center: ArrayLike = (0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """Ellipsoid (a scaled icosphere).

    Parameters
    ----------
    radii : array_like, shape (3,)
        Semi-axes, m.
    center : array_like, shape (3,)
        m.

    Returns
    -------
    trimesh.Trimesh
        Closed, outward-wound, metres.
    """
    m = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS)
    m.apply_scale(np.asarray(radii, dtype=float))
    m.apply_translation(np.asarray(center, dtype=float))
    return m


def tube(path: ArrayLike, radii: ArrayLike | float) -> list[trimesh.Trimesh]:
    """A bent tube as a chain of tapered capsules, one convex piece per segment.

    Parameters
    ----------
    path : array_like, shape (k, 3)
        Centre line, m.
    radii : float or array_like, shape (k,)
        Tube radius at each path point, m.

    Returns
    -------
    list of trimesh.Trimesh
        ``k - 1`` convex hulls of consecutive sphere pairs; they overlap at the joints,
        which keeps the chain closed without boolean operations.
    """
    path = np.asarray(path, dtype=float)
    radii = np.broadcast_to(np.asarray(radii, dtype=float), (len(path),))
    unit = trimesh.creation.icosphere(subdivisions=JOINT_SUBDIVISIONS).vertices
    pieces = []
    for i in range(len(path) - 1):
        pts = np.vstack([unit * radii[i] + path[i], unit * radii[i + 1] + path[i + 1]])
        pieces.append(trimesh.convex.convex_hull(pts))
    return pieces


def _signed_power(x: NDArray[np.float64], p: float) -> NDArray[np.float64]:
    return np.sign(x) * np.abs(x) ** p


def superquadric_mesh(scale: ArrayLike, eps: tuple[float, float], n_eta: int = 48,
                      n_omega: int = 64) -> trimesh.Trimesh:
    """Closed mesh of a superquadric, centred on the origin.

    Uses the explicit parametrisation (the standard form, DESIGN.md)
    ``x = a1 cos(eta)^e1 cos(omega)^e2``, ``y = a2 cos(eta)^e1 sin(omega)^e2``,
    ``z = a3 sin(eta)^e1`` with signed powers.

    Parameters
    ----------
    scale : array_like, shape (3,)
        Semi-axes (a1, a2, a3), m.
    eps : tuple of float
        Shape exponents (e1, e2).
    n_eta, n_omega : int
        Samples of latitude (poles included) and longitude.

    Returns
    -------
    trimesh.Trimesh
        Closed, outward-wound, metres.
    """
    a1, a2, a3 = np.asarray(scale, dtype=float)
    e1, e2 = float(eps[0]), float(eps[1])
    eta = np.linspace(-np.pi / 2, np.pi / 2, n_eta)[1:-1]  # the poles are added below
    omega = np.linspace(-np.pi, np.pi, n_omega, endpoint=False)
    ce, se = np.cos(eta)[:, None], np.sin(eta)[:, None]
    cw, sw = np.cos(omega)[None, :], np.sin(omega)[None, :]
    x = a1 * _signed_power(ce, e1) * _signed_power(cw, e2)
    y = a2 * _signed_power(ce, e1) * _signed_power(sw, e2)
    z = a3 * _signed_power(se, e1) * np.ones_like(cw)
    ring = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    vertices = np.vstack([[0.0, 0.0, -a3], ring, [0.0, 0.0, a3]])
    n_rings, m = len(eta), n_omega
    faces = []
    idx = np.arange(n_rings * m).reshape(n_rings, m) + 1
    nxt = np.roll(idx, -1, axis=1)
    # Bottom cap fan, quad strips, top cap fan (outward-facing winding).
    faces.append(np.column_stack([np.zeros(m, int), nxt[0], idx[0]]))
    for r in range(n_rings - 1):
        faces.append(np.column_stack([idx[r], nxt[r], nxt[r + 1]]))
        faces.append(np.column_stack([idx[r], nxt[r + 1], idx[r + 1]]))
    top = len(vertices) - 1
    faces.append(np.column_stack([np.full(m, top), idx[-1], nxt[-1]]))
    mesh = trimesh.Trimesh(vertices, np.vstack(faces), process=True)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def closest_point(mesh: trimesh.Trimesh, points: ArrayLike,
                  chunk: int = 2_000_000) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                   NDArray[np.int64]]:
    """Closest points on ``mesh`` to ``points`` by brute force over all triangles.

    The same result as ``trimesh.proximity.closest_point`` without its ``rtree``
    dependency (absent here).

    Parameters
    ----------
    mesh : trimesh.Trimesh
    points : array_like, shape (n, 3)
        Same frame as the mesh, m.
    chunk : int
        (point, triangle) pairs per batch: bounds the memory.

    Returns
    -------
    closest : ndarray, shape (n, 3)
        m.
    distance : ndarray, shape (n,)
        m.
    triangle : ndarray, shape (n,)
        Index of the face holding each closest point.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    tris = mesh.triangles
    n, m = len(pts), len(tris)
    closest = np.empty_like(pts)
    dist = np.empty(n)
    face = np.empty(n, dtype=np.int64)
    step = max(1, chunk // max(m, 1))
    for lo in range(0, n, step):
        p = pts[lo:lo + step]
        k = len(p)
        cand = trimesh.triangles.closest_point(
            np.broadcast_to(tris, (k, m, 3, 3)).reshape(-1, 3, 3), np.repeat(p, m, axis=0)
        ).reshape(k, m, 3)
        d2 = np.einsum("kmi,kmi->km", cand - p[:, None, :], cand - p[:, None, :])
        best = np.argmin(d2, axis=1)
        closest[lo:lo + k] = cand[np.arange(k), best]
        dist[lo:lo + k] = np.sqrt(d2[np.arange(k), best])
        face[lo:lo + k] = best
    return closest, dist, face


def write_obj(mesh: trimesh.Trimesh, path: str | Path, **options: Any) -> Path:
    """Write ``mesh`` as Wavefront OBJ, atomically (a reader never sees half a file).

    Parameters
    ----------
    mesh : trimesh.Trimesh
    path : path
        Destination; its folder must exist.
    **options
        trimesh's OBJ options (``include_normals``, ``include_color``).

    Returns
    -------
    Path
    """
    path = Path(path)
    text = mesh.export(file_type="obj", **options)
    with atomic_write(path, "wb") as fh:
        fh.write(text.encode("utf-8"))
    return path
