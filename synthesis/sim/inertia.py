"""A URDF's inertia computed from its collision geometry, never the file's placeholder.

Object URDFs often carry a placeholder inertia (the YCB packaging gives every object
``ixx = iyy = izz = 1e-3`` kg m^2, a hundred times a banana's). :func:`urdf_with_mesh_inertia`
keeps each link's mass (or, without one, its volume times ``SIM_OBJECT_DENSITY``) and
replaces its centre of mass and inertia by those of its collision geometry at a uniform
density: the convex pieces pybullet simulates (each connected body of a mesh as its convex
hull, boxes, cylinders, spheres), through :func:`~synthesis.sim.hulls.mass_properties`.
The rewritten URDF (cached by content) is loaded with ``URDF_USE_INERTIA_FROM_FILE``.
"""

from __future__ import annotations

import hashlib
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from graspkb.kb import constants as C
from graspkb.kb.rotations import matrix_from_euler_zyx
from graspkb.synthesis.sim.hulls import hull_volume, mass_properties

__all__ = ["urdf_with_mesh_inertia"]


def _floats(text: str | None, default: tuple[float, ...]) -> NDArray[np.float64]:
    return np.array([float(v) for v in text.split()] if text else default, dtype=np.float64)


def _pieces(collision: ET.Element, folder: Path) -> list[NDArray[np.float64]]:
    """The convex pieces (vertex arrays, link frame, m) of one ``<collision>``."""
    import trimesh

    geometry = collision.find("geometry")
    if geometry is None or len(geometry) == 0:
        return []
    shape = geometry[0]
    if shape.tag == "mesh":
        scale = _floats(shape.get("scale"), (1.0, 1.0, 1.0))
        # an OBJ's objects (V-HACD's pieces) are pybullet's convex shapes, as trimesh's
        # scene geometries
        loaded: Any = trimesh.load(folder / str(shape.get("filename")), force="scene")
        pieces = [np.asarray(g.vertices, dtype=np.float64) * scale
                  for g in loaded.geometry.values() if len(getattr(g, "vertices", ())) >= 4]
    elif shape.tag == "box":
        pieces = [np.asarray(trimesh.creation.box(extents=_floats(shape.get("size"), ())).vertices)]
    elif shape.tag == "cylinder":
        pieces = [np.asarray(trimesh.creation.cylinder(
            radius=float(shape.get("radius", 0)), height=float(shape.get("length", 0))).vertices)]
    elif shape.tag == "sphere":
        pieces = [np.asarray(trimesh.creation.icosphere(
            radius=float(shape.get("radius", 0))).vertices)]
    else:
        return []
    origin = collision.find("origin")
    xyz = _floats(None if origin is None else origin.get("xyz"), (0.0, 0.0, 0.0))
    roll, pitch, yaw = _floats(None if origin is None else origin.get("rpy"), (0.0, 0.0, 0.0))
    R = matrix_from_euler_zyx(yaw, pitch, roll)[0]
    return [v @ R.T + xyz for v in pieces]


def urdf_with_mesh_inertia(path: Path) -> tuple[Path, list[str]]:
    """A copy of a URDF whose links' inertias are their collision geometry's.

    Parameters
    ----------
    path : Path
        The URDF; its mesh files are read relative to its folder.

    Returns
    -------
    path : Path
        The rewritten URDF (in the user cache; mesh paths made absolute).
    notes : list of str
        Per link whose mass was not given: how it was computed.

    Raises
    ------
    ValueError
        The file is not XML, naming it.
    """
    from graspkb.kb.files import atomic_write
    from graspkb.kb.paths import cache_dir

    data = path.read_bytes()
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise ValueError(f"{path} is not a URDF (XML): {exc}") from None
    folder = path.resolve().parent
    notes = []
    for link in root.iter("link"):
        pieces = [v for c in link.findall("collision") for v in _pieces(c, folder)]
        for mesh in link.iter("mesh"):
            mesh.set("filename", str(folder / str(mesh.get("filename"))))
        if not pieces:
            continue
        inertial = link.find("inertial")
        mass_elem = None if inertial is None else inertial.find("mass")
        if mass_elem is not None and float(mass_elem.get("value", 0)) > 0:
            mass = float(mass_elem.get("value", 0))
        else:
            volume = sum(hull_volume(v) for v in pieces)
            lo, hi = C.SIM_OBJECT_MASS_RANGE
            mass = float(np.clip(C.SIM_OBJECT_DENSITY * volume, lo, hi))
            notes.append(f"link {link.get('name')!r}: no mass, {1e6 * volume:.0f} cm^3 x "
                         f"{C.SIM_OBJECT_DENSITY:g} kg/m^3 = {mass:.3f} kg")
        com, inertia = mass_properties(pieces, mass)
        if inertial is not None:
            link.remove(inertial)
        inertial = ET.Element("inertial")
        ET.SubElement(inertial, "origin", xyz=" ".join(f"{x:.9g}" for x in com), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=f"{mass:.9g}")
        ET.SubElement(inertial, "inertia", {k: f"{inertia[i, j]:.9g}" for k, (i, j) in (
            ("ixx", (0, 0)), ("ixy", (0, 1)), ("ixz", (0, 2)), ("iyy", (1, 1)), ("iyz", (1, 2)),
            ("izz", (2, 2)))})
        link.insert(0, inertial)
    digest = hashlib.sha1(data + str(folder).encode()).hexdigest()[:16]
    out = cache_dir() / f"urdf_{digest}" / path.name
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(out, "w") as fh:
        ET.ElementTree(root).write(fh, encoding="unicode", xml_declaration=True)
    return out, notes
