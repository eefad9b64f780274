"""Convex pieces of simulated objects: hull vertices, volumes, visuals, V-HACD.

pybullet collides convex shapes; an object is built from convex hulls, of a mesh's
V-HACD decomposition (:func:`vhacd`, cached by content) or of fitted superquadrics.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["HULL_COLOR", "hull_points", "hull_visual", "hull_volume", "vhacd"]

HULL_COLOR = (0.75, 0.35, 0.25, 1.0)  # rgba of a built object in the recordings
DEGENERATE_VOLUME = 1e-9  # m^3 of a flat hull, so that mass shares stay defined


def hull_points(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """The vertices of the convex hull of points (n, 3) -> (m, 3), m; all of them when
    the set is degenerate (flat)."""
    from scipy.spatial import ConvexHull

    try:
        return np.ascontiguousarray(v[ConvexHull(v).vertices], dtype=np.float64)
    except Exception:  # noqa: BLE001 - degenerate (flat) point set
        return np.asarray(v, dtype=np.float64)


def hull_volume(v: NDArray[np.float64]) -> float:
    """Volume (m^3) of the convex hull of points (n, 3); ``DEGENERATE_VOLUME`` if flat."""
    from scipy.spatial import ConvexHull

    try:
        return float(ConvexHull(v).volume)
    except Exception:  # noqa: BLE001 - degenerate (flat) hull
        return DEGENERATE_VOLUME


def hull_visual(bullet: Any, v: NDArray[np.float64]) -> int:
    """A visual mesh of the convex hull of points (n, 3) for the recorder.

    Returns the visual shape id, -1 when the hull is degenerate.
    """
    from scipy.spatial import ConvexHull

    try:
        hull = ConvexHull(v)
    except Exception:  # noqa: BLE001 - degenerate (flat) hull
        return -1
    faces = hull.simplices.copy()
    a, b, c = (v[faces[:, k]] for k in range(3))
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), hull.equations[:, :3]) < 0
    faces[inward] = faces[inward][:, ::-1]  # counter-clockwise seen from outside
    return bullet.createVisualShape(bullet.GEOM_MESH, vertices=v.tolist(),
                                    indices=faces.ravel().tolist(), rgbaColor=list(HULL_COLOR))


def vhacd(mesh_path: Path) -> Path:
    """Convex decomposition of a mesh with pybullet's V-HACD, cached by content hash.

    Returns the path of an OBJ file of the convex pieces (in the user cache).
    """
    import trimesh

    from graspkb.synthesis.sim.scene import connect
    from graspkb.synthesis.urdf import cache_dir

    data = mesh_path.read_bytes()
    digest = hashlib.sha1(data).hexdigest()[:16]
    out = cache_dir() / f"vhacd_{digest}.obj"
    if not out.exists():
        src = cache_dir() / f"src_{digest}.obj"
        trimesh.load(mesh_path, force="mesh").export(src)
        bullet = connect(gui=False)
        saved = os.dup(1)  # V-HACD prints its progress on the C stdout: silence it
        try:
            with open(os.devnull, "w") as devnull:
                os.dup2(devnull.fileno(), 1)
                bullet.vhacd(str(src), str(out), str(cache_dir() / f"vhacd_{digest}.log"),
                             resolution=50000, maxNumVerticesPerCH=32)
        finally:
            os.dup2(saved, 1)
            os.close(saved)
            bullet.disconnect()
    return out
