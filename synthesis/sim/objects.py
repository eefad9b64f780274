"""The object of a simulation: :class:`SimObject` and what builds one (issue 7).

:func:`load_object` resolves what :func:`~synthesis.sim.runner.execute` accepts — a
bundled object's name, a URDF, a mesh (V-HACD convex decomposition), a point cloud (file
or array, decomposed), an ObjectModel, an EverydayObject — into a :class:`SimObject`,
which :meth:`SimObject.create` builds in a physics client. :func:`check_cloud_matches`
refuses a cloud file that is not the one a stored decomposition came from.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.synthesis.sim.hulls import hull_points, hull_urdf, hull_volume, mass_properties, vhacd
from graspkb.synthesis.sim.scene import bullet_pose
from graspkb.synthesis.sim.spec import check_pose

__all__ = ["MESH_SUFFIXES", "SimObject", "check_cloud_matches", "has_faces", "load_object",
           "object_from_model", "part_centres", "urdf_declares_inertia"]

log = logging.getLogger(__name__)

MESH_SUFFIXES = frozenset({".obj", ".stl", ".off", ".glb", ".gltf", ".ply"})
TABLE_GAP = 1e-3  # m between a built body's lowest point and the table when it is placed


@dataclass(frozen=True, eq=False)
class SimObject:
    """How to build the object in a simulation.

    Exactly one of ``urdf`` (a file) or ``convex_parts`` (vertex arrays, body frame) is
    set.

    Attributes
    ----------
    name : str
    world_T_body : ndarray, shape (4, 4)
        Places the body (m).
    world_T_object : ndarray, shape (4, 4)
        The frame the grasps' poses refer to (the ObjectModel frame for clouds).
    urdf : Path or None
    convex_parts : tuple of ndarray, shape (n_i, 3)
        Hull vertices in the body frame (m).
    mass : float
        kg (a URDF's own mass is used as the file gives it).
    part_centres : dict of str to ndarray, shape (3,)
        Region -> part centre in the object frame (m), to align the grasp type's holding
        point.
    raised : float
        m the body was lifted onto the table (clouds, meshes).
    com, inertia : ndarray, shape (3,) and (3, 3), or None
        Centre of mass (body frame, m) and inertia about it (kg m^2) of ``convex_parts``
        (a URDF holds its own).
    description : str
        What is simulated (``"fitted superquadrics"`` for a cloud's), for the result.
    mass_source, inertia_source : str
        Where the mass and the inertia come from, for the result.
    """

    name: str
    world_T_body: NDArray[np.float64]
    world_T_object: NDArray[np.float64]
    urdf: Path | None = None
    convex_parts: tuple[NDArray[np.float64], ...] = ()
    mass: float = 0.2
    part_centres: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    raised: float = 0.0
    com: NDArray[np.float64] | None = None
    inertia: NDArray[np.float64] | None = None
    description: str = "URDF"
    mass_source: str = "the URDF"
    inertia_source: str = "the URDF"

    def create(self, bullet: Any) -> int:
        """Create the body in a client (BulletClient); returns its unique id.

        A URDF is loaded with its own inertia when every link declares one; convex parts
        become a one-link URDF with :attr:`com` and :attr:`inertia`
        (:func:`~synthesis.sim.hulls.hull_urdf`). Every link gets the stated friction
        (:meth:`physics`).

        Parameters
        ----------
        bullet : BulletClient
            The physics client.

        Returns
        -------
        int
            The body's unique id in ``bullet``.
        """
        pos, quat = bullet_pose(self.world_T_body)
        if self.urdf is not None:
            flags = bullet.URDF_USE_INERTIA_FROM_FILE if urdf_declares_inertia(self.urdf) else 0
            uid = bullet.loadURDF(str(self.urdf), pos, quat, flags=flags)
        else:
            com, inertia = ((self.com, self.inertia) if self.com is not None
                            and self.inertia is not None
                            else mass_properties(self.convex_parts, self.mass))
            path = hull_urdf(self.name, self.convex_parts, self.mass, com, inertia)
            uid = bullet.loadURDF(str(path), pos, quat, flags=bullet.URDF_USE_INERTIA_FROM_FILE)
        for link in range(-1, bullet.getNumJoints(uid)):
            bullet.changeDynamics(uid, link, lateralFriction=C.SIM_OBJECT_FRICTION,
                                  spinningFriction=C.SIM_SPINNING_FRICTION,
                                  rollingFriction=C.SIM_ROLLING_FRICTION)
        return uid

    def physics(self) -> dict[str, Any]:
        """What is simulated and with which constants, for results and reports: the
        object, where its mass and inertia come from, the friction coefficients."""
        return {
            "simulated_object": self.description,
            "mass_from": self.mass_source,
            "inertia_from": self.inertia_source,
            "friction": {"object": C.SIM_OBJECT_FRICTION, "hand": C.SIM_HAND_FRICTION,
                         "table": C.SIM_TABLE_FRICTION,
                         "spinning": C.SIM_SPINNING_FRICTION,
                         "rolling": C.SIM_ROLLING_FRICTION},
        }


def urdf_declares_inertia(path: Path) -> bool:
    """Whether every link of a URDF with a ``<collision>`` declares ``<inertial>`` with a
    ``<mass>`` and an ``<inertia>`` (then pybullet is told to use them).

    Parameters
    ----------
    path : Path
        The URDF file.

    Returns
    -------
    bool
        True when every colliding link declares its mass (kg) and inertia (kg m^2).

    Raises
    ------
    ValueError
        The file is not XML, naming it.
    """
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"{path} is not a URDF (XML): {exc}") from None
    for link in root.iter("link"):
        if link.find("collision") is None:
            continue
        inertial = link.find("inertial")
        if inertial is None or inertial.find("mass") is None or inertial.find("inertia") is None:
            log.warning("%s: link %r declares no inertia; pybullet estimates it from the "
                        "collision shapes", path, link.get("name"))
            return False
    return True


def part_centres(model: Any) -> dict[str, NDArray[np.float64]]:
    """Region -> centre (3,) of its superquadric, object frame (m), of an ObjectModel.

    Parameters
    ----------
    model : ObjectModel
        The decomposition (its parts' superquadrics).

    Returns
    -------
    dict of str to ndarray, shape (3,)
        Region -> the superquadric's centre (metres, object frame).
    """
    return {part.region: np.asarray(part.superquadric.translation, dtype=np.float64)
            for part in model.parts if part.superquadric is not None}


def _density_mass(volume: float, what: str) -> tuple[float, str]:
    """kg of a volume (m^3) at ``SIM_OBJECT_DENSITY``, clamped to ``SIM_OBJECT_MASS_RANGE``,
    and the sentence that says so (``what`` names the volume)."""
    lo, hi = C.SIM_OBJECT_MASS_RANGE
    mass = float(np.clip(C.SIM_OBJECT_DENSITY * volume, lo, hi))
    source = f"{what} ({1e6 * volume:.0f} cm^3) x {C.SIM_OBJECT_DENSITY:g} kg/m^3"
    if mass != C.SIM_OBJECT_DENSITY * volume:
        source += f", clamped to {lo:g}..{hi:g} kg"
    return mass, source


def _hull_parts_from_model(model: Any) -> tuple[list[NDArray], list[float], dict]:
    parts, volumes, centres = [], [], {}
    for part in model.parts:
        sq = part.superquadric
        if sq is None:
            continue
        parts.append(hull_points(np.asarray(sq.to_mesh(resolution=20).vertices)))
        volumes.append(float(sq.volume))
        centres[part.region] = np.asarray(sq.translation, dtype=np.float64)
    if not parts:
        raise ValueError("the object model has no fitted superquadric to build a body from")
    return parts, volumes, centres


def object_from_model(model: Any, name: str = "cloud") -> SimObject:
    """Body from an ObjectModel's superquadrics (convex hull per part), mass by density.

    The body is placed by ``model.input_T_object`` and raised so that it rests on the
    table (a partial view's fit may reach below z = 0); the grasp frame moves with it.

    Parameters
    ----------
    model : ObjectModel
        The decomposition (its parts' superquadrics and ``input_T_object``, metres).
    name : str, optional
        The body's name in the simulation and the result.

    Returns
    -------
    SimObject
        The body to load: convex hulls (metres, body frame), mass (kg) and inertia.
    """
    parts, volumes, centres = _hull_parts_from_model(model)
    world_T_object = np.asarray(model.input_T_object, dtype=np.float64).copy()
    low = min(float((v @ world_T_object[:3, :3].T + world_T_object[:3, 3])[:, 2].min())
              for v in parts)
    raised = -low + TABLE_GAP
    world_T_object[2, 3] += raised
    mass, source = _density_mass(sum(volumes), "the superquadrics' volume")
    com, inertia = mass_properties(parts, mass)
    return SimObject(name, world_T_object, world_T_object, convex_parts=tuple(parts),
                     mass=mass, part_centres=centres, raised=raised, com=com, inertia=inertia,
                     description="fitted superquadrics", mass_source=source,
                     inertia_source="trimesh, the superquadrics' convex hulls at that density")


def _mesh_object(path: Path, world_T_body: NDArray | None) -> SimObject:
    import trimesh

    mesh = trimesh.load(path, force="mesh")
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"{path} holds no triangles to simulate")
    pieces = trimesh.load(vhacd(path), force="scene")
    geoms: list[Any] = list(pieces.geometry.values()) if hasattr(pieces, "geometry") else [pieces]
    hulls = tuple(np.asarray(g.vertices, dtype=np.float64) for g in geoms if len(g.vertices) >= 4)
    if not hulls:
        hulls = (hull_points(np.asarray(mesh.vertices)),)
    T = np.eye(4) if world_T_body is None else world_T_body.copy()
    low = float((mesh.vertices @ T[:3, :3].T + T[:3, 3])[:, 2].min())
    raised = -low + TABLE_GAP
    T[2, 3] += raised
    if mesh.is_volume:  # watertight: the mesh itself
        mass, source = _density_mass(abs(float(mesh.volume)), "the mesh's volume")
        com = np.asarray(mesh.center_mass, dtype=np.float64)
        inertia = np.asarray(mesh.moment_inertia, dtype=np.float64) * mass / abs(mesh.volume)
        inertia_source = "trimesh, the mesh at that density"
    else:
        mass, source = _density_mass(sum(hull_volume(v) for v in hulls),
                                     "its convex pieces' volume (the mesh is not watertight)")
        com, inertia = mass_properties(hulls, mass)
        inertia_source = "trimesh, its convex pieces at that density"
    return SimObject(path.stem, T, T, convex_parts=hulls, mass=mass, raised=raised, com=com,
                     inertia=inertia, description="mesh (V-HACD convex decomposition)",
                     mass_source=source, inertia_source=inertia_source)


def load_object(obj: Any, *, world_T_body: ArrayLike | None = None, seed: int = 0
                ) -> SimObject:
    """Resolve what :func:`execute` accepts as an object into a :class:`SimObject`.

    Parameters
    ----------
    obj : str, Path, EverydayObject, ObjectModel, ndarray (n, 3) or SimObject
        A bundled object name (``datasets.OBJECTS``), a URDF, a mesh (V-HACD convex
        decomposition), a point-cloud file or array (decomposed, then built from its
        superquadrics), an ObjectModel, or an EverydayObject (its ``to_urdf``).
    world_T_body : array_like, shape (4, 4), optional
        Where to put a bundled object, URDF or mesh (default: its own frame = world).
    seed : int
        Instance seed of a bundled object.

    Raises
    ------
    FileNotFoundError
        For a path that does not exist.
    ValueError
        For a name that is neither a file nor a bundled object, or an unloadable file.
    """
    T = None if world_T_body is None else check_pose(world_T_body, "world_T_body")
    if isinstance(obj, SimObject):
        return obj
    if hasattr(obj, "parts") and hasattr(obj, "input_T_object"):
        return object_from_model(obj)
    if hasattr(obj, "to_urdf") and hasattr(obj, "mesh"):
        return _everyday_object(obj, T)
    if isinstance(obj, np.ndarray):
        return _cloud_object(obj, "cloud")
    if isinstance(obj, (str, os.PathLike)):
        path = Path(obj)
        if path.exists():
            return _file_object(path, T)
        return _named_object(str(obj), T, seed)
    raise ValueError(f"cannot build a simulated object from {type(obj).__name__}")


def _file_object(path: Path, T: NDArray | None) -> SimObject:
    if path.is_dir():
        raise ValueError(f"{path} is a directory, not an object file")
    suffix = path.suffix.lower()
    if suffix == ".urdf":  # its inertia from its collision geometry, not the file's
        from graspkb.synthesis.sim.inertia import urdf_with_mesh_inertia

        rewritten, notes = urdf_with_mesh_inertia(path)
        return SimObject(path.stem, np.eye(4) if T is None else T,
                         np.eye(4) if T is None else T, urdf=rewritten,
                         mass_source="; ".join(["the URDF", *notes]),
                         inertia_source="trimesh, the URDF's collision geometry at a uniform "
                                        "density (the file's inertia is not used)")
    if suffix in MESH_SUFFIXES and has_faces(path):
        return _mesh_object(path, T)
    from graspkb.decomposition import load_cloud

    points, _ = load_cloud(path)
    return _cloud_object(points, path.stem)


def _named_object(name: str, T: NDArray | None, seed: int) -> SimObject:
    try:
        from graspkb import datasets

        bundled = tuple(getattr(datasets, "OBJECTS", ()))
    except ImportError:  # pragma: no cover - datasets is part of graspkb
        bundled = ()
    if name in bundled:
        return _everyday_object(datasets.make_object(name, seed=seed), T)
    if any(sep in name for sep in "/\\") or Path(name).suffix:
        raise FileNotFoundError(f"object file not found: {name}")
    raise ValueError(f"unknown object {name!r}: not a file and not a bundled object "
                     f"({', '.join(bundled) or 'datasets.OBJECTS is empty'})")


def has_faces(path: Path) -> bool:
    """Whether a mesh file holds triangles (a PLY may be a point cloud).

    Parameters
    ----------
    path : Path
        The mesh or point-cloud file.

    Returns
    -------
    bool
        True when the file holds at least one triangle.

    Raises
    ------
    ValueError
        The file cannot be read, naming it.
    """
    import trimesh

    try:
        loaded = trimesh.load(path)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many types
        raise ValueError(f"cannot read {path}: {exc}") from exc
    if isinstance(loaded, trimesh.Scene):
        return any(len(getattr(g, "faces", ())) for g in loaded.geometry.values())
    return len(getattr(loaded, "faces", ())) > 0


def _cloud_object(points: NDArray, name: str) -> SimObject:
    from graspkb.decomposition import decompose

    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 20:
        raise ValueError(f"points must have shape (n, 3) with n >= 20, got {pts.shape}")
    return object_from_model(decompose(pts), name)


def _everyday_object(obj: Any, T: NDArray | None) -> SimObject:
    from graspkb.kb.paths import cache_dir

    folder = cache_dir() / f"object_{obj.name}_{id(obj):x}_{os.getpid()}"
    folder.mkdir(parents=True, exist_ok=True)
    path = Path(obj.to_urdf(folder / f"{obj.name}.urdf") or folder / f"{obj.name}.urdf")
    world_T_body = np.eye(4) if T is None else T
    return SimObject(obj.name, world_T_body, world_T_body, urdf=path,
                     mass=float(getattr(obj, "mass", 0.2)),
                     description="bundled object (URDF of its mesh)",
                     mass_source="the URDF (the object's mass, shared by its part densities)",
                     inertia_source="the URDF (trimesh, the parts' convex pieces)")


def check_cloud_matches(cloud: str | Path, model: Any, listed: str | None = None,
                        what: str = "the grasp list", n_points: int | None = None, *,
                        sha256: str | None = None, scale: float | None = None
                        ) -> str | None:
    """Refuse a cloud file that is not the one ``model`` was decomposed from; return the
    file's SHA-256 (what a result records of it).

    Execution builds a cloud's body from the stored superquadrics, so another cloud would
    silently simulate the stored object. A file whose SHA-256 is ``sha256`` (the list's
    ``cloud_sha256``) is that cloud, byte for byte, and passes at once; any other file (or
    any file, without ``sha256``: its name says nothing, it may have been rewritten) is
    read, its coordinates times ``scale`` (the list's, 0.001 for millimetres), and must
    have the ``n_points`` finite points the decomposition used, when known, and lie within
    a median ``SIM_CLOUD_MISMATCH`` of the model's surfaces (in ``model.input_T_object``).
    ``listed`` is the cloud the list names, for the message.

    Parameters
    ----------
    cloud : str or Path
        The cloud file to check (PLY, PCD, XYZ, ...).
    model : ObjectModel
        The decomposition the grasps were planned on (its parts' superquadrics).
    listed : str, optional
        The cloud the grasp list names, for the message.
    what : str, optional
        What names the cloud, for the message (``"the grasp list"``).
    n_points : int, optional
        The number of finite points the decomposition used, when known.
    sha256 : str, optional
        The SHA-256 (hex) recorded of the cloud the model was decomposed from.
    scale : float, optional
        The factor the file's coordinates are read at (0.001 for millimetres).

    Returns
    -------
    str or None
        The file's SHA-256 (hex).

    Raises
    ------
    ValueError
        Naming both clouds and what differs.
    """
    from graspkb.decomposition import load_cloud
    from graspkb.kb.files import file_sha256

    path = Path(cloud)
    digest = file_sha256(path) if path.is_file() else None  # else load_cloud says why
    if sha256 is not None and digest == sha256:
        return digest
    points, _ = load_cloud(path, scale=scale)
    points = points[np.isfinite(points).all(axis=1)]
    if listed and Path(listed).exists() and Path(listed).resolve() == path.resolve():
        computed = " (the file changed since)" if sha256 is not None else ""
    else:
        computed = f" ({Path(listed).name})" if listed else ""
    scaled = "" if scale is None or scale == 1 else f" (read at scale {scale:g})"
    mismatch = f"{path.name}{scaled} is not the cloud {what} was computed on{computed}"
    fix = f"pass that cloud, or query {path.name} first"
    if n_points is not None and len(points) != n_points:
        raise ValueError(f"{mismatch}: it has {len(points)} points, that one {n_points}; "
                         f"{fix}")
    distance = _median_distance(points, model)
    if distance > C.SIM_CLOUD_MISMATCH:
        from graspkb.decomposition.io import guess_extent

        hint = (" (in millimetres? add --scale 0.001)"
                if scale is None and guess_extent(points) > C.UNIT_WARNING_EXTENT else "")
        raise ValueError(f"{mismatch}: its points lie {100 * distance:.1f} cm (median) from "
                         f"that object's parts; {fix}{hint}")
    return digest


def _median_distance(points: NDArray, model: Any) -> float:
    """Median distance (m) of world points (n, 3) to the nearest of the model's parts."""
    object_T_world = np.linalg.inv(np.asarray(model.input_T_object, dtype=np.float64))
    local = points @ object_T_world[:3, :3].T + object_T_world[:3, 3]
    fitted = [p.superquadric for p in model.parts if p.superquadric is not None]
    return float(np.median(np.min([sq.radial_distance(local) for sq in fitted], axis=0)))


