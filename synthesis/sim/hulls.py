"""Convex pieces of simulated objects: hull vertices, volumes, visuals, V-HACD.

pybullet collides convex shapes; an object is built from convex hulls, of a mesh's
V-HACD decomposition (:func:`vhacd`, cached by content) or of fitted superquadrics.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ["HULL_COLOR", "hull_points", "hull_urdf", "hull_volume",
           "mass_properties", "vhacd"]

HULL_COLOR = (0.75, 0.35, 0.25, 1.0)  # rgba of a built object in the recordings
DEGENERATE_VOLUME = 1e-9  # m^3 of a flat hull, so that mass shares stay defined


def hull_points(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """The vertices of the convex hull of points (n, 3) -> (m, 3), m; all of them when
    the set is degenerate (flat).

    Parameters
    ----------
    v : ndarray, shape (n, 3)
        The points (m).

    Returns
    -------
    ndarray, shape (m, 3)
        The hull's vertices (m), a subset of ``v``.
    """
    from scipy.spatial import ConvexHull

    try:
        return np.ascontiguousarray(v[ConvexHull(v).vertices], dtype=np.float64)
    except Exception:  # noqa: BLE001 - degenerate (flat) point set
        return np.asarray(v, dtype=np.float64)


def hull_volume(v: NDArray[np.float64]) -> float:
    """Volume (m^3) of the convex hull of points (n, 3); ``DEGENERATE_VOLUME`` if flat.

    Parameters
    ----------
    v : ndarray, shape (n, 3)
        The points (m).

    Returns
    -------
    float
        The hull's volume (m^3).
    """
    from scipy.spatial import ConvexHull

    try:
        return float(ConvexHull(v).volume)
    except Exception:  # noqa: BLE001 - degenerate (flat) hull
        return DEGENERATE_VOLUME


def vhacd(mesh_path: Path) -> Path:
    """Convex decomposition of a mesh with pybullet's V-HACD, cached by content hash.

    Returns the path of an OBJ file of the convex pieces (in the user cache).

    Parameters
    ----------
    mesh_path : Path
        The mesh file (OBJ, STL, PLY; metres).

    Returns
    -------
    Path
        The OBJ of the convex pieces (metres, the mesh's frame).
    """
    import trimesh

    from graspkb.kb.paths import cache_dir
    from graspkb.synthesis.sim.scene import connect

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


def mass_properties(hulls: tuple[NDArray[np.float64], ...] | list[NDArray[np.float64]],
                    mass: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centre of mass and inertia of convex pieces of one uniform density.

    Parameters
    ----------
    hulls : sequence of ndarray, shape (n_i, 3)
        The pieces' points, body frame (m); each is taken as its convex hull. Overlaps are
        counted once per piece (as the mass from their summed volumes is).
    mass : float
        Total mass (kg), shared by volume.

    Returns
    -------
    com : ndarray, shape (3,)
        Body frame, m.
    inertia : ndarray, shape (3, 3)
        About the centre of mass, body axes, kg m^2 (trimesh's of each hull, moved there by
        the parallel-axis theorem).
    """
    import trimesh

    pieces = [trimesh.convex.convex_hull(np.asarray(v, dtype=np.float64)) for v in hulls]
    props = [(p.volume, p.center_mass, np.asarray(p.moment_inertia))  # at density 1
             for p in pieces if p.volume > DEGENERATE_VOLUME]
    if not props:  # flat pieces only: a point mass at their centroid
        return np.mean(np.vstack(hulls), axis=0), np.zeros((3, 3))
    volumes = np.array([v for v, _, _ in props])
    rho = mass / float(volumes.sum())
    com = volumes @ np.array([c for _, c, _ in props]) / volumes.sum()
    inertia = np.zeros((3, 3))
    for v, c, i in props:
        d = c - com
        inertia += rho * i + rho * v * (d @ d * np.eye(3) - np.outer(d, d))
    return com, inertia


def hull_urdf(name: str, hulls: tuple[NDArray[np.float64], ...], mass: float,
              com: NDArray[np.float64], inertia: NDArray[np.float64]) -> Path:
    """A one-link URDF of convex pieces with the given mass properties (cached by content).

    Each piece is written as an OBJ of its convex hull, used as collision and visual; the
    ``<inertial>`` holds ``mass`` (kg), ``com`` (body frame, m) and ``inertia`` (about the
    centre of mass, kg m^2), so that ``loadURDF(..., flags=URDF_USE_INERTIA_FROM_FILE)``
    simulates them instead of pybullet's box estimate of each shape.

    Parameters
    ----------
    name : str
        The robot's and link's name in the URDF.
    hulls : tuple of ndarray, each shape (n_i, 3)
        The convex pieces' vertices (metres, body frame).
    mass : float
        The body's mass (kg).
    com : ndarray, shape (3,)
        The centre of mass (metres, body frame).
    inertia : ndarray, shape (3, 3)
        The inertia tensor about the centre of mass (kg m^2, body axes).

    Returns
    -------
    Path
        The URDF file in the user cache.
    """
    import xml.etree.ElementTree as ET

    import trimesh

    from graspkb.kb.files import atomic_write
    from graspkb.kb.paths import cache_dir

    digest = hashlib.sha1(repr((name, float(mass))).encode())
    for v in hulls:
        digest.update(np.ascontiguousarray(v, dtype=np.float64).tobytes())
    folder = cache_dir() / f"hulls_{digest.hexdigest()[:16]}"
    path = folder / f"{name}.urdf"
    if path.exists():
        return path
    folder.mkdir(parents=True, exist_ok=True)
    robot = ET.Element("robot", name=name)
    link = ET.SubElement(robot, "link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=" ".join(f"{x:.9g}" for x in com), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{mass:.9g}")
    ET.SubElement(inertial, "inertia", {k: f"{inertia[i, j]:.9g}" for k, (i, j) in (
        ("ixx", (0, 0)), ("ixy", (0, 1)), ("ixz", (0, 2)), ("iyy", (1, 1)), ("iyz", (1, 2)),
        ("izz", (2, 2)))})
    rgba = " ".join(f"{c:g}" for c in HULL_COLOR)
    for k, v in enumerate(hulls):
        mesh = trimesh.convex.convex_hull(np.asarray(v, dtype=np.float64))
        fname = f"hull_{k}.obj"
        mesh.export(folder / fname, file_type="obj", include_normals=False)
        for tag in ("visual", "collision"):
            elem = ET.SubElement(link, tag)
            ET.SubElement(elem, "origin", xyz="0 0 0", rpy="0 0 0")
            ET.SubElement(ET.SubElement(elem, "geometry"), "mesh", filename=fname)
            if tag == "visual":
                ET.SubElement(ET.SubElement(elem, "material", name="hull"), "color", rgba=rgba)
    with atomic_write(path, "w") as fh:  # written last: its presence means the folder is whole
        ET.ElementTree(robot).write(fh, encoding="unicode", xml_declaration=True)
    return path
