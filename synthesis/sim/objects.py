"""The object of a simulation: :class:`SimObject` and what builds one (issue 7).

:func:`load_object` resolves what :func:`~synthesis.sim.runner.execute` accepts — a
bundled object's name, a URDF, a mesh (V-HACD convex decomposition), a point cloud (file
or array, decomposed), an ObjectModel, an EverydayObject — into a :class:`SimObject`,
which :meth:`SimObject.create` builds in a physics client. :func:`check_cloud_matches`
refuses a cloud file that is not the one a stored decomposition came from.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.synthesis.sim.hulls import hull_points, hull_visual, hull_volume, vhacd
from graspkb.synthesis.sim.scene import bullet_pose
from graspkb.synthesis.sim.spec import check_pose

__all__ = ["MESH_SUFFIXES", "SimObject", "check_cloud_matches", "has_faces", "load_object",
           "object_from_model", "part_centres"]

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
    """

    name: str
    world_T_body: NDArray[np.float64]
    world_T_object: NDArray[np.float64]
    urdf: Path | None = None
    convex_parts: tuple[NDArray[np.float64], ...] = ()
    mass: float = 0.2
    part_centres: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    raised: float = 0.0

    def _create_hulls(self, bullet: Any) -> int:
        """One rigid body of convex parts: the first is the base, the others fixed links.

        Vertices are re-centred on the mass-weighted centroid so that the base's inertial
        frame (pybullet's base pose) is the centre of mass; each part's mass is its share
        of the hulls' volume.
        """
        volumes = np.array([hull_volume(v) for v in self.convex_parts])
        centroids = np.array([v.mean(axis=0) for v in self.convex_parts])
        share = volumes / volumes.sum()
        com = share @ centroids
        shapes = [bullet.createCollisionShape(bullet.GEOM_MESH, vertices=(v - com).tolist())
                  for v in self.convex_parts]
        visuals = [hull_visual(bullet, v - com) for v in self.convex_parts]
        T = self.world_T_body.copy()
        T[:3, 3] = T[:3, :3] @ com + T[:3, 3]
        pos, quat = bullet_pose(T)
        masses = (self.mass * share).tolist()
        k = len(shapes) - 1
        return bullet.createMultiBody(
            masses[0], shapes[0], visuals[0], pos, quat,
            linkMasses=masses[1:], linkCollisionShapeIndices=shapes[1:],
            linkVisualShapeIndices=visuals[1:], linkPositions=[[0.0, 0.0, 0.0]] * k,
            linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * k,
            linkInertialFramePositions=[[0.0, 0.0, 0.0]] * k,
            linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * k,
            linkParentIndices=[0] * k, linkJointTypes=[bullet.JOINT_FIXED] * k,
            linkJointAxis=[[0.0, 0.0, 1.0]] * k)

    def create(self, bullet: Any) -> int:
        """Create the body in a client (BulletClient); returns its unique id."""
        pos, quat = bullet_pose(self.world_T_body)
        if self.urdf is not None:
            uid = bullet.loadURDF(str(self.urdf), pos, quat)
        else:
            uid = self._create_hulls(bullet)
        for link in range(-1, bullet.getNumJoints(uid)):
            bullet.changeDynamics(uid, link, lateralFriction=C.SIM_OBJECT_FRICTION,
                                  spinningFriction=C.SIM_SPINNING_FRICTION,
                                  rollingFriction=C.SIM_ROLLING_FRICTION)
        return uid


def part_centres(model: Any) -> dict[str, NDArray[np.float64]]:
    """Region -> centre (3,) of its superquadric, object frame (m), of an ObjectModel."""
    return {part.region: np.asarray(part.superquadric.translation, dtype=np.float64)
            for part in model.parts if part.superquadric is not None}


def _density_mass(volume: float) -> float:
    """kg of a volume (m^3) at ``SIM_OBJECT_DENSITY``, clamped to ``SIM_OBJECT_MASS_RANGE``."""
    lo, hi = C.SIM_OBJECT_MASS_RANGE
    return float(np.clip(C.SIM_OBJECT_DENSITY * volume, lo, hi))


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
    """
    parts, volumes, centres = _hull_parts_from_model(model)
    world_T_object = np.asarray(model.input_T_object, dtype=np.float64).copy()
    low = min(float((v @ world_T_object[:3, :3].T + world_T_object[:3, 3])[:, 2].min())
              for v in parts)
    raised = -low + TABLE_GAP
    world_T_object[2, 3] += raised
    return SimObject(name, world_T_object, world_T_object, convex_parts=tuple(parts),
                     mass=_density_mass(sum(volumes)), part_centres=centres, raised=raised)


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
    volume = abs(float(mesh.volume)) if mesh.is_volume else sum(hull_volume(v) for v in hulls)
    return SimObject(path.stem, T, T, convex_parts=hulls, mass=_density_mass(volume),
                     raised=raised)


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
    if suffix == ".urdf":
        return SimObject(path.stem, np.eye(4) if T is None else T,
                         np.eye(4) if T is None else T, urdf=path.resolve())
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
    from graspkb.synthesis.urdf import cache_dir

    folder = cache_dir() / f"object_{obj.name}_{id(obj):x}_{os.getpid()}"
    folder.mkdir(parents=True, exist_ok=True)
    path = Path(obj.to_urdf(folder / f"{obj.name}.urdf") or folder / f"{obj.name}.urdf")
    world_T_body = np.eye(4) if T is None else T
    return SimObject(obj.name, world_T_body, world_T_body, urdf=path,
                     mass=float(getattr(obj, "mass", 0.2)))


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


