"""Executing ranked grasps with the simulated hand in pybullet (issue 7).

One attempt, in a freshly reset simulation (fixed step 1/240 s, deterministic overlapping
pairs, so a seed fixes the outcome): the table plane, the object, the hand (URDF of
:mod:`synthesis.urdf`) at the pre-grasp pose in its open pre-shape; the base, driven by a
fixed constraint, moves along the approach axis to the grasp pose; each finger closes along
the grasp type's synergy until its tactile normal force passes
:data:`~kb.constants.TACTILE_CONTACT_THRESHOLD`, then a per-finger force controller (a PI
loop on the finger's motor torque limit, the low-level controller of the handover paper
Section 6.1.1) holds its force set-point; for three-finger precision grasps the set-points
satisfy the grip strength of Eq. 6.1, g = 2/3 f_thumb + 1/3 (f_index + f_middle). Once
every finger in contact presses :data:`~kb.constants.GRIP_CONVERGED` of its set-point
(after 0.15 s of force control, at most 0.5 s), the hand lifts 0.10 m and holds 2 s.
Success: the object rose at least 0.05 m and two or more fingers still touch it.

pybullet is imported here only; every call names its physics client; joints are looked up
by name.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.kb.vocabulary import FINGERS
from graspkb.kb.vocabulary import grasp as grasp_type
from graspkb.synthesis.hand import PALM_THICKNESS, HandModel

__all__ = [
    "Attempt",
    "GraspSpec",
    "Recorder",
    "SimObject",
    "check_cloud_matches",
    "execute",
    "load_object",
    "model_from_grasp_list",
    "model_to_dict",
    "object_from_model",
    "result_json",
]

log = logging.getLogger(__name__)

_MESH_SUFFIXES = {".obj", ".stl", ".off", ".glb", ".gltf", ".ply"}


# ----------------------------------------------------------------------------- data


@dataclass(frozen=True)
class Attempt:
    """Outcome of one executed grasp.

    Attributes
    ----------
    rank : int
        Rank of the grasp in its list (1 = best).
    grasp : str
        Grasp type id.
    approach, part, primitive, variant : str or None
        As in the grasp candidate.
    success : bool
        Object lifted >= ``SIM_SUCCESS_LIFT`` and touched by >= ``SIM_SUCCESS_MIN_FINGERS``
        fingers at the end of the hold.
    lift_height : float
        How far the object rose (m) between the end of closing and the end of the hold.
    contacts : dict of str to float
        Final normal force per finger (N; all the finger's links), 0 for no contact.
    grip_strength : float
        Eq. 6.1 of the handover paper on the final forces (N).
    slip : float
        Displacement of the object in the hand frame from lift start to the end (m).
    wall_time : float
        Seconds of wall-clock time for the attempt.
    sim_time : float
        Simulated seconds.
    reason : str
        Why it succeeded or failed, one line.
    features : dict or None
        The candidate's rank-pool context features (``graspkb feedback`` stores them).
    lift_contacts : dict of str to float or None
        Normal force per finger when the lift began (N); None when nothing was lifted.
    spec : GraspSpec or None
        What was executed: its poses go into :meth:`to_dict` so that ``graspkb replay``
        runs the very grasp again.
    """

    rank: int
    grasp: str
    approach: str | None
    part: str | None
    primitive: str | None
    variant: str | None
    success: bool
    lift_height: float
    contacts: dict[str, float]
    grip_strength: float
    slip: float
    wall_time: float
    sim_time: float
    reason: str
    features: dict[str, float] | None = None
    lift_contacts: dict[str, float] | None = None
    spec: GraspSpec | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the ``attempts`` entries of the execution-result file), with
        the executed grasp's ``object_T_pregrasp``, ``object_T_grasp``, ``aperture`` and
        ``depth`` when :attr:`spec` is known (:meth:`GraspSpec.from_any` reads it back)."""
        d = asdict(replace(self, spec=None))
        del d["spec"]
        for k in ("lift_height", "grip_strength", "slip", "wall_time", "sim_time"):
            d[k] = round(float(d[k]), 5)
        d["contacts"] = {f: round(float(v), 4) for f, v in self.contacts.items()}
        for k in ("features", "lift_contacts"):
            if d[k] is None:
                del d[k]
        if self.lift_contacts is not None:
            d["lift_contacts"] = {f: round(float(v), 4) for f, v in self.lift_contacts.items()}
        if self.spec is not None:
            d["object_T_pregrasp"] = self.spec.object_T_pregrasp.tolist()
            d["object_T_grasp"] = self.spec.object_T_grasp.tolist()
            d["aperture"] = float(self.spec.aperture)
            if self.spec.depth is not None:
                d["depth"] = float(self.spec.depth)
        return d


@dataclass(frozen=True, eq=False)
class GraspSpec:
    """The parts of a grasp candidate execution needs (from a GraspCandidate or JSON).

    Poses are hand-frame poses in the candidate's object frame (m).
    """

    rank: int
    grasp: str
    object_T_pregrasp: NDArray[np.float64]
    object_T_grasp: NDArray[np.float64]
    aperture: float
    approach: str | None = None
    part: str | None = None
    primitive: str | None = None
    variant: str | None = None
    depth: float | None = None  # palm centre to part centre along the approach (m)
    features: Mapping[str, float] | None = None  # the rank pool's context of the candidate

    @classmethod
    def from_any(cls, item: Any, rank: int) -> GraspSpec:
        """From a GraspSpec, a GraspCandidate-like object or a grasp-list JSON dict.

        Raises
        ------
        ValueError
            Naming the grasp and the field: a missing pose or grasp type, a pose that is
            not a finite rigid (4, 4), an ``aperture`` or ``depth`` that is not a finite
            number, a ``rank`` that is not an integer >= 1, a text field that is not text.
        """
        if isinstance(item, GraspSpec):
            return item
        get = item.get if isinstance(item, Mapping) else (lambda k, d=None: getattr(item, k, d))
        try:
            gid = grasp_type(get("grasp")).id
            pre = _check_pose(get("object_T_pregrasp"), "object_T_pregrasp")
            final = _check_pose(get("object_T_grasp"), "object_T_grasp")
        except (TypeError, KeyError) as exc:
            raise ValueError(f"grasp {rank} lacks grasp/object_T_pregrasp/object_T_grasp: "
                             f"{exc}") from None
        except ValueError as exc:
            raise ValueError(f"grasp {rank}: {exc}") from None
        try:
            listed = get("rank")
            if listed is not None and (isinstance(listed, bool)
                                       or not isinstance(listed, (int, np.integer))
                                       or listed < 1):
                raise ValueError(f"\"rank\" must be an integer >= 1, got {listed!r:.40}")
            aperture = get("aperture")
            if isinstance(aperture, float) and np.isnan(aperture):
                aperture = None  # GraspCandidate's "not given"
            aperture = _number(aperture, "aperture")
            if aperture is not None and aperture < 0:
                raise ValueError(f"\"aperture\" must be a width >= 0 (m), got {aperture:g}")
            text = {k: get(k) for k in ("approach", "part", "primitive", "variant")}
            for k, v in text.items():
                if v is not None and not isinstance(v, str):
                    raise ValueError(f"\"{k}\" must be text, got {v!r:.40}")
            features = get("features")
            return cls(
                rank=int(listed or rank), grasp=gid, object_T_pregrasp=pre,
                object_T_grasp=final, aperture=0.05 if aperture is None else aperture,
                depth=_number(get("depth"), "depth"),
                features=({str(k): _number(v, f"features.{k}") for k, v in features.items()}
                          if isinstance(features, Mapping) and features else None),
                **text,
            )
        except (TypeError, ValueError) as exc:
            raise ValueError(f"grasp {rank}: {exc}") from None


def _number(value: Any, name: str) -> float | None:
    """A finite float of a JSON number (None stays None), or a ValueError naming it."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"\"{name}\" must be a number (m), got {value!r:.40}")
    if not np.isfinite(value):
        raise ValueError(f"\"{name}\" must be finite, got {value!r}")
    return float(value)


def _check_pose(T: ArrayLike, name: str) -> NDArray[np.float64]:
    if T is None:
        raise KeyError(name)
    try:
        A = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (4, 4) pose of numbers, got {T!r:.60}") from None
    if A.shape != (4, 4) or not np.all(np.isfinite(A)):
        raise ValueError(f"{name} must be a finite (4, 4) pose, got shape {A.shape}")
    if not np.allclose(A[:3, :3].T @ A[:3, :3], np.eye(3), atol=1e-4):
        raise ValueError(f"{name} must have an orthonormal rotation block")
    return A


# ----------------------------------------------------------------------------- objects


@dataclass(frozen=True, eq=False)
class SimObject:
    """How to build the object in a simulation.

    Exactly one of ``urdf`` (a file) or ``convex_parts`` (vertex arrays, body frame) is
    set. ``world_T_body`` places the body; ``world_T_object`` is the frame the grasps'
    poses refer to (the ObjectModel frame for clouds); ``part_centres`` maps a region to
    its centre in that frame, used to align the grasp type's holding point.
    """

    name: str
    world_T_body: NDArray[np.float64]
    world_T_object: NDArray[np.float64]
    urdf: Path | None = None
    convex_parts: tuple[NDArray[np.float64], ...] = ()
    mass: float = 0.2
    part_centres: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    raised: float = 0.0  # m the body was lifted onto the table (clouds, meshes)

    def _create_hulls(self, p: Any, client: int) -> int:
        """One rigid body of convex parts: the first is the base, the others fixed links.

        Vertices are re-centred on the mass-weighted centroid so that the base's inertial
        frame (pybullet's base pose) is the centre of mass; each part's mass is its share
        of the hulls' volume.
        """
        volumes = np.array([_hull_volume(v) for v in self.convex_parts])
        centroids = np.array([v.mean(axis=0) for v in self.convex_parts])
        share = volumes / volumes.sum()
        com = share @ centroids
        shapes = [p.createCollisionShape(p.GEOM_MESH, vertices=(v - com).tolist(),
                                         physicsClientId=client) for v in self.convex_parts]
        visuals = [_hull_visual(p, client, v - com) for v in self.convex_parts]
        T = self.world_T_body.copy()
        T[:3, 3] = T[:3, :3] @ com + T[:3, 3]
        pos, quat = _pos_quat(T)
        masses = (self.mass * share).tolist()
        k = len(shapes) - 1
        return p.createMultiBody(
            masses[0], shapes[0], visuals[0], pos, quat,
            linkMasses=masses[1:], linkCollisionShapeIndices=shapes[1:],
            linkVisualShapeIndices=visuals[1:], linkPositions=[[0.0, 0.0, 0.0]] * k,
            linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * k,
            linkInertialFramePositions=[[0.0, 0.0, 0.0]] * k,
            linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * k,
            linkParentIndices=[0] * k, linkJointTypes=[p.JOINT_FIXED] * k,
            linkJointAxis=[[0.0, 0.0, 1.0]] * k, physicsClientId=client)

    def create(self, p: Any, client: int) -> int:
        """Create the body in ``client``; returns its unique id."""
        pos, quat = _pos_quat(self.world_T_body)
        if self.urdf is not None:
            uid = p.loadURDF(str(self.urdf), pos, quat, physicsClientId=client)
        else:
            uid = self._create_hulls(p, client)
        for link in range(-1, p.getNumJoints(uid, physicsClientId=client)):
            p.changeDynamics(uid, link, lateralFriction=C.SIM_OBJECT_FRICTION,
                             spinningFriction=C.SIM_SPINNING_FRICTION,
                             rollingFriction=C.SIM_ROLLING_FRICTION, physicsClientId=client)
        return uid


def _quat_xyzw(R: NDArray[np.float64]) -> list[float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0:
        r = np.sqrt(1.0 + t) * 2
        q = [(R[2, 1] - R[1, 2]) / r, (R[0, 2] - R[2, 0]) / r, (R[1, 0] - R[0, 1]) / r, r / 4]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        r = np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        q = [r / 4, (R[0, 1] + R[1, 0]) / r, (R[0, 2] + R[2, 0]) / r, (R[2, 1] - R[1, 2]) / r]
    elif R[1, 1] > R[2, 2]:
        r = np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        q = [(R[0, 1] + R[1, 0]) / r, r / 4, (R[1, 2] + R[2, 1]) / r, (R[0, 2] - R[2, 0]) / r]
    else:
        r = np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        q = [(R[0, 2] + R[2, 0]) / r, (R[1, 2] + R[2, 1]) / r, r / 4, (R[1, 0] - R[0, 1]) / r]
    q = np.asarray(q, dtype=np.float64)
    return (q / np.linalg.norm(q)).tolist()


def _hull_points(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """The vertices of the convex hull of points (n, 3) (all of them when degenerate)."""
    from scipy.spatial import ConvexHull

    try:
        return np.ascontiguousarray(v[ConvexHull(v).vertices], dtype=np.float64)
    except Exception:  # noqa: BLE001 - degenerate (flat) point set
        return np.asarray(v, dtype=np.float64)


def _part_centres(model: Any) -> dict[str, NDArray[np.float64]]:
    return {part.region: np.asarray(part.superquadric.translation, dtype=np.float64)
            for part in model.parts if part.superquadric is not None}


def _hull_visual(p: Any, client: int, v: NDArray[np.float64]) -> int:
    """A visual mesh of a convex hull (for the recorder; -1 when degenerate)."""
    from scipy.spatial import ConvexHull

    try:
        hull = ConvexHull(v)
    except Exception:  # noqa: BLE001 - degenerate (flat) hull
        return -1
    faces = hull.simplices.copy()
    a, b, c = (v[faces[:, k]] for k in range(3))
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), hull.equations[:, :3]) < 0
    faces[inward] = faces[inward][:, ::-1]  # counter-clockwise seen from outside
    return p.createVisualShape(p.GEOM_MESH, vertices=v.tolist(),
                               indices=faces.ravel().tolist(),
                               rgbaColor=[0.75, 0.35, 0.25, 1.0], physicsClientId=client)


def _hull_volume(v: NDArray[np.float64]) -> float:
    from scipy.spatial import ConvexHull

    try:
        return float(ConvexHull(v).volume)
    except Exception:  # noqa: BLE001 - degenerate (flat) hull
        return 1e-9


def _pos_quat(T: NDArray[np.float64]) -> tuple[list[float], list[float]]:
    return T[:3, 3].tolist(), _quat_xyzw(T[:3, :3])


def _from_pos_quat(pos: Sequence[float], quat: Sequence[float]) -> NDArray[np.float64]:
    x, y, z, w = quat
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = pos
    return T


def _hull_parts_from_model(model: Any) -> tuple[list[NDArray], list[float], dict]:
    parts, volumes, centres = [], [], {}
    for part in model.parts:
        sq = part.superquadric
        if sq is None:
            continue
        parts.append(_hull_points(np.asarray(sq.to_mesh(resolution=20).vertices)))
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
    raised = -low + 1e-3
    world_T_object[2, 3] += raised
    lo, hi = C.SIM_OBJECT_MASS_RANGE
    mass = float(np.clip(C.SIM_OBJECT_DENSITY * sum(volumes), lo, hi))
    return SimObject(name, world_T_object, world_T_object, convex_parts=tuple(parts),
                     mass=mass, part_centres=centres, raised=raised)


@dataclass(frozen=True)
class _SQPart:
    region: str
    superquadric: Any


@dataclass(frozen=True)
class _SQModel:
    """The parts of a grasp-list JSON's ``object`` entry, enough to build a body."""

    parts: tuple[_SQPart, ...]
    input_T_object: NDArray[np.float64]


def model_from_grasp_list(data: Mapping[str, Any], where: str = '"object"') -> Any:
    """The decomposition stored in a grasp-list document (``object.parts`` superquadrics).

    Returns an object with ``.parts`` (``.region``, ``.superquadric``) and
    ``.input_T_object`` that :func:`object_from_model` and :func:`execute` accept, or
    None when the document holds no fitted superquadric. A superquadric's ``rotation``
    matrix, when stored, is used as is (its Euler angles round-trip only to ~1e-16, and
    the simulation's contacts follow such differences). ``object`` is checked by
    :func:`synthesis.grasp_list.object_parts`; ``where`` names it in the errors (an
    execution result's ``"model"``).

    Raises
    ------
    ValueError
        A malformed ``object`` or superquadric, naming ``where`` and the part.
    """
    from graspkb.synthesis.grasp_list import object_parts

    parts = []
    for part in object_parts(data.get("object"), where):
        sq = part.get("superquadric")
        if not sq:
            continue
        try:
            superquadric = _superquadric(sq)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{where}: part {part['region']!r} has a malformed "
                             f"superquadric ({exc})") from None
        parts.append(_SQPart(part["region"], superquadric))
    if not parts:
        return None
    return _SQModel(tuple(parts), _check_pose(data["world_T_object"], "world_T_object"))


_SQ_KEYS = ("a1", "a2", "a3", "e1", "e2", "px", "py", "pz", "phi", "theta", "psi")


def _superquadric(sq: Mapping[str, Any]) -> Any:
    from graspkb.decomposition import Superquadric

    params = Superquadric.from_params([float(sq[k]) for k in _SQ_KEYS])
    if sq.get("rotation") is None:
        return params
    return replace(params, rotation=np.asarray(sq["rotation"], dtype=np.float64))


def model_to_dict(model: Any) -> dict[str, Any]:
    """The ``{"parts": [{"region", "superquadric"}]}`` of a decomposition's fitted parts,
    the form :func:`model_from_grasp_list` reads back exactly (an execution result keeps
    it)."""
    parts = []
    for part in model.parts:
        if part.superquadric is None:
            continue
        sq = part.superquadric.to_dict()  # its rotation matrix too, read back as is
        parts.append({"region": part.region,
                      "superquadric": {k: sq[k] for k in (*_SQ_KEYS, "rotation")}})
    return {"parts": parts}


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
    from graspkb.learning.logs import file_sha256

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
    object_T_world = np.linalg.inv(np.asarray(model.input_T_object, dtype=np.float64))
    local = points @ object_T_world[:3, :3].T + object_T_world[:3, 3]
    fitted = [p.superquadric for p in model.parts if p.superquadric is not None]
    distance = float(np.median(np.min([sq.radial_distance(local) for sq in fitted], axis=0)))
    if distance > C.SIM_CLOUD_MISMATCH:
        from graspkb.decomposition.io import guess_extent

        hint = (" (in millimetres? add --scale 0.001)"
                if scale is None and guess_extent(points) > C.UNIT_WARNING_EXTENT else "")
        raise ValueError(f"{mismatch}: its points lie {100 * distance:.1f} cm (median) from "
                         f"that object's parts; {fix}{hint}")
    return digest


def _vhacd(mesh_path: Path) -> Path:
    """Convex decomposition of a mesh with pybullet's V-HACD (cached by content hash)."""
    import hashlib

    import pybullet as p
    import trimesh

    from graspkb.synthesis.urdf import cache_dir

    data = mesh_path.read_bytes()
    digest = hashlib.sha1(data).hexdigest()[:16]
    out = cache_dir() / f"vhacd_{digest}.obj"
    if not out.exists():
        src = cache_dir() / f"src_{digest}.obj"
        trimesh.load(mesh_path, force="mesh").export(src)
        client = p.connect(p.DIRECT)
        saved = os.dup(1)  # V-HACD prints its progress on the C stdout: silence it
        try:
            with open(os.devnull, "w") as devnull:
                os.dup2(devnull.fileno(), 1)
                p.vhacd(str(src), str(out), str(cache_dir() / f"vhacd_{digest}.log"),
                        resolution=50000, maxNumVerticesPerCH=32, physicsClientId=client)
        finally:
            os.dup2(saved, 1)
            os.close(saved)
            p.disconnect(client)
    return out


def _mesh_object(path: Path, world_T_body: NDArray | None) -> SimObject:
    import trimesh

    mesh = trimesh.load(path, force="mesh")
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"{path} holds no triangles to simulate")
    pieces = trimesh.load(_vhacd(path), force="scene")
    geoms = list(pieces.geometry.values()) if hasattr(pieces, "geometry") else [pieces]
    hulls = tuple(np.asarray(g.vertices, dtype=np.float64) for g in geoms if len(g.vertices) >= 4)
    if not hulls:
        hulls = (_hull_points(np.asarray(mesh.vertices)),)
    T = np.eye(4) if world_T_body is None else world_T_body.copy()
    low = float((mesh.vertices @ T[:3, :3].T + T[:3, 3])[:, 2].min())
    raised = -low + 1e-3
    T[2, 3] += raised
    volume = abs(float(mesh.volume)) if mesh.is_volume else sum(_hull_volume(v) for v in hulls)
    lo, hi = C.SIM_OBJECT_MASS_RANGE
    return SimObject(path.stem, T, T, convex_parts=hulls,
                     mass=float(np.clip(C.SIM_OBJECT_DENSITY * volume, lo, hi)), raised=raised)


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
    T = None if world_T_body is None else _check_pose(world_T_body, "world_T_body")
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
            if path.is_dir():
                raise ValueError(f"{path} is a directory, not an object file")
            suffix = path.suffix.lower()
            if suffix == ".urdf":
                return SimObject(path.stem, np.eye(4) if T is None else T,
                                 np.eye(4) if T is None else T, urdf=path.resolve())
            if suffix in _MESH_SUFFIXES and _has_faces(path):
                return _mesh_object(path, T)
            from graspkb.decomposition import load_cloud

            points, _ = load_cloud(path)
            return _cloud_object(points, path.stem)
        name = str(obj)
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
    raise ValueError(f"cannot build a simulated object from {type(obj).__name__}")


def _has_faces(path: Path) -> bool:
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


# ----------------------------------------------------------------------------- simulation


def _connect(gui: bool) -> tuple[Any, int]:
    import pybullet as p

    if gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        log.warning("--gui requested but no display is available; running headless")
        gui = False
    return p, p.connect(p.GUI if gui else p.DIRECT)


class Recorder:
    """Frames from pybullet's TinyRenderer, written by Pillow.

    Where they go depends on ``path``: ``OUT.gif`` an animated GIF; a path without a
    suffix, or an existing folder, a folder of ``frame_0000.png``, ... (created when
    needed); any other suffix PNG frames beside it (``OUT.png``: ``OUT_0000.png``, ...).
    :meth:`summary` says what :meth:`write` wrote.
    """

    def __init__(self, path: str | Path | None, every: int = 12,
                 size: tuple[int, int] = (320, 240)):
        self.path = None if path is None else Path(path)
        self.every, self.size = every, size
        self.frames: list[Any] = []
        self.target = np.zeros(3)
        self.written: list[Path] = []

    @property
    def folder(self) -> bool:
        """Whether the frames go into the folder ``path``."""
        return self.path is not None and (self.path.is_dir() or not self.path.suffix)

    def capture(self, p: Any, client: int, step: int) -> None:
        if self.path is None or step % self.every:
            return
        from PIL import Image

        w, h = self.size
        view = p.computeViewMatrixFromYawPitchRoll(self.target.tolist(), 0.55, 40.0, -25.0,
                                                   0.0, 2, physicsClientId=client)
        proj = p.computeProjectionMatrixFOV(50.0, w / h, 0.02, 3.0, physicsClientId=client)
        img = p.getCameraImage(w, h, view, proj, renderer=p.ER_TINY_RENDERER,
                               physicsClientId=client)
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (h, w, 4))
        self.frames.append(Image.fromarray(rgba[:, :, :3]))

    def _frame_paths(self) -> list[Path]:
        assert self.path is not None
        if self.folder:
            return [self.path / f"frame_{i:04d}.png" for i in range(len(self.frames))]
        return [self.path.with_name(f"{self.path.stem}_{i:04d}.png")
                for i in range(len(self.frames))]

    def write(self) -> Path | None:
        """Write the frames; returns ``path`` (None when nothing was recorded)."""
        if self.path is None or not self.frames:
            return None
        if self.folder:
            self.path.mkdir(parents=True, exist_ok=True)
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.suffix.lower() == ".gif" and not self.path.is_dir():
            self.frames[0].save(self.path, save_all=True, append_images=self.frames[1:],
                                duration=int(1000 * self.every * C.SIM_TIME_STEP), loop=0)
            self.written = [self.path]
        else:
            self.written = self._frame_paths()
            for frame, out in zip(self.frames, self.written, strict=True):
                frame.save(out)
        return self.path

    def summary(self) -> str:
        """What :meth:`write` wrote, for the command line's ``wrote ...`` line."""
        n = len(self.frames)
        if not self.written:
            return "no frames (nothing was recorded)"
        if self.written == [self.path]:
            return f"{self.path} ({n} frames)"
        first, last = self.written[0], self.written[-1]
        if self.folder:
            return f"{n} frames to {self.path}{os.sep} ({first.name} ... {last.name})"
        return f"{n} frames beside {self.path}: {first.name} ... {last.name}"


@dataclass
class _Finger:
    """Controller state of one finger."""

    slots: list[int]  # positions of its joints in the HandModel joint vector
    active: bool
    s: float = 0.0
    touching: bool = False
    torque: float = 0.0
    set_point: float = 0.0


class _Sim:
    """One physics client; a fresh world per attempt."""

    def __init__(self, hand: HandModel, gui: bool = False):
        from graspkb.synthesis.urdf import write_hand_urdf

        self.p, self.client = _connect(gui)
        self.hand = hand
        self.urdf = write_hand_urdf(hand.side, hand.scale)

    def close(self) -> None:
        if self.p.isConnected(self.client):
            self.p.disconnect(self.client)

    def reset(self, obj: SimObject) -> None:
        p, c = self.p, self.client
        p.resetSimulation(physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=C.SIM_TIME_STEP,
                                    numSolverIterations=C.SIM_SOLVER_ITERATIONS,
                                    deterministicOverlappingPairs=1, physicsClientId=c)
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=c)
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
        self.table = p.createMultiBody(0.0, plane, physicsClientId=c)
        p.changeDynamics(self.table, -1, lateralFriction=C.SIM_TABLE_FRICTION,
                         physicsClientId=c)
        self.obj = obj.create(p, c)
        # let the object settle on the table before the hand appears
        for _ in range(24):
            p.stepSimulation(physicsClientId=c)

    def load_hand(self, world_T_hand: NDArray, q: NDArray) -> None:
        p, c = self.p, self.client
        pos, quat = _pos_quat(world_T_hand)
        self.uid = p.loadURDF(str(self.urdf), pos, quat, useFixedBase=False,
                              flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        info = [p.getJointInfo(self.uid, i, physicsClientId=c)
                for i in range(p.getNumJoints(self.uid, physicsClientId=c))]
        by_name = {j[1].decode(): j[0] for j in info}
        link_finger = {j[0]: j[12].decode().split("_")[0] for j in info}
        missing = [n for n in self.hand.joint_names if n not in by_name]
        if missing:  # pragma: no cover - the URDF comes from the same model
            raise RuntimeError(f"hand URDF lacks joints {missing}")
        self.joint_ids = [by_name[n] for n in self.hand.joint_names]
        self.link_finger = link_finger
        for jid, value in zip(self.joint_ids, q, strict=True):
            p.resetJointState(self.uid, jid, float(value), physicsClientId=c)
            p.changeDynamics(self.uid, jid, maxJointVelocity=6.0, physicsClientId=c)
        self.efforts = np.array([j.effort for j in self.hand.joints])
        self.constraint = p.createConstraint(self.uid, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0],
                                             [0, 0, 0], pos, childFrameOrientation=quat,
                                             physicsClientId=c)
        self.move_base(world_T_hand)

    def move_base(self, world_T_hand: NDArray) -> None:
        pos, quat = _pos_quat(world_T_hand)
        self.p.changeConstraint(self.constraint, pos, quat, maxForce=C.SIM_BASE_MAX_FORCE,
                                physicsClientId=self.client)

    def command(self, q: NDArray, torque: NDArray) -> None:
        self.p.setJointMotorControlArray(
            self.uid, self.joint_ids, self.p.POSITION_CONTROL, targetPositions=q.tolist(),
            forces=torque.tolist(), positionGains=[C.SIM_POSITION_GAIN] * len(q),
            velocityGains=[1.0] * len(q),
            physicsClientId=self.client)

    def finger_forces(self) -> dict[str, float]:
        forces = dict.fromkeys(FINGERS, 0.0)
        forces["palm"] = 0.0
        for cp in self.p.getContactPoints(self.uid, self.obj, physicsClientId=self.client):
            finger = self.link_finger.get(cp[3], "palm")
            forces[finger if finger in forces else "palm"] += float(cp[9])
        return forces

    def object_pose(self) -> NDArray:
        pos, quat = self.p.getBasePositionAndOrientation(self.obj, physicsClientId=self.client)
        return _from_pos_quat(pos, quat)

    def hand_pose(self) -> NDArray:
        pos, quat = self.p.getBasePositionAndOrientation(self.uid, physicsClientId=self.client)
        return _from_pos_quat(pos, quat)

    def step(self) -> None:
        self.p.stepSimulation(physicsClientId=self.client)


def _interp_pose(A: NDArray, B: NDArray, t: float) -> NDArray:
    """Pose a fraction t of the way from A to B (linear position, slerp rotation)."""
    T = B.copy()
    T[:3, 3] = (1 - t) * A[:3, 3] + t * B[:3, 3]
    if not np.allclose(A[:3, :3], B[:3, :3], atol=1e-9):
        from scipy.spatial.transform import Rotation, Slerp

        key = Rotation.from_matrix(np.stack([A[:3, :3], B[:3, :3]]))
        T[:3, :3] = Slerp([0.0, 1.0], key)([t]).as_matrix()[0]
    return T


def _set_points(hand: HandModel, gid: str, active: Sequence[str], mass: float) -> dict:
    """Per-finger force set-points (N) from the object's weight and the friction cone.

    Three-finger precision grasps (thumb, index, middle) take the handover paper's grip
    strength (Eq. 6.1): f_thumb = g and f_index = f_middle = g / 2 balance the thumb
    against the two fingers and give g = 2/3 f_thumb + 1/3 (f_index + f_middle).
    """
    mu = min(C.SIM_HAND_FRICTION, C.SIM_OBJECT_FRICTION)
    weight = 9.81 * max(mass, 0.01)
    n = max(len(active), 2)
    base = float(np.clip(C.GRIP_SAFETY * weight / (mu * n / 2), C.GRIP_FORCE_MIN,
                         C.GRIP_FORCE_MAX))
    g = grasp_type(gid)
    if g.grasp_class == "precision" and set(active) == {"thumb", "index", "middle"}:
        grip = float(np.clip(C.GRIP_SAFETY * weight / mu, C.GRIP_FORCE_MIN, C.GRIP_FORCE_MAX))
        return {"thumb": grip, "index": grip / 2, "middle": grip / 2}
    return dict.fromkeys(active, base)


def _grip_converged(forces: Mapping[str, float], fingers: Mapping[str, Any]) -> bool:
    """Whether every finger in contact presses at least GRIP_CONVERGED of its set-point.

    A finger that touched and lost its contact is not waited for: it cannot converge, and
    squeezing on with the others pushed the part out of the hand.
    """
    return all(forces[f] >= C.GRIP_CONVERGED * fg.set_point for f, fg in fingers.items()
               if fg.active and forces[f] >= C.TACTILE_CONTACT_THRESHOLD)


def grip_strength(forces: Mapping[str, float]) -> float:
    """Handover paper Eq. 6.1: g = 2/3 f_thumb + 1/3 (f_index + f_middle), newtons."""
    return 2.0 / 3.0 * forces.get("thumb", 0.0) + (
        forces.get("index", 0.0) + forces.get("middle", 0.0)) / 3.0  # Eq. 6.1


def _alignment_shift(spec: GraspSpec, obj: SimObject, hand: HandModel) -> NDArray:
    """The translation (3,), hand frame, m, that puts the grasp type's holding point on
    the part centre (see :func:`_aligned`)."""
    centre_obj = obj.part_centres.get(spec.part or "")
    if spec.depth is not None:  # palm centre on the surface, part centre `depth` in front
        centre = hand.palm_centre + hand.palm_normal * spec.depth
    elif centre_obj is not None:
        grasp_T_object = np.linalg.inv(spec.object_T_grasp)
        centre = grasp_T_object[:3, :3] @ centre_obj + grasp_T_object[:3, 3]
    else:
        centre = hand.palm_centre + hand.palm_normal * (spec.aperture / 2)
    depth = float(-centre[1])
    holding = hand.grasp_centre(spec.grasp, spec.aperture).copy()
    # the front of the hand (palm, or the thumb's base capsule) on the part's surface; a
    # palm grasp keeps the part's near side clear of the thumb base, so the palm touches it
    margin = 0.002 * hand.scale
    if grasp_type(spec.grasp).opposition == "palm":
        holding[1] = -(depth + PALM_THICKNESS * hand.scale / 2 + margin)
    else:  # fingertips meet at the centre, unless that would push the hand into the part
        holding[1] = min(holding[1], -(depth + hand.palm_clearance + margin))
    return centre - holding


def _check_offsets(spec: GraspSpec, obj: SimObject, hand: HandModel) -> None:
    """Refuse a grasp whose pose is not of this object: moved more than
    ``SIM_MAX_POSE_OFFSET`` onto its part, or its pre-grasp that far from it (a grasp 100 m
    away would otherwise be re-centred on the part, and lift)."""
    shift = float(np.linalg.norm(_alignment_shift(spec, obj, hand)))
    if shift > C.SIM_MAX_POSE_OFFSET:
        raise ValueError(f"grasp {spec.rank} ({spec.grasp}) lies {shift:.3g} m from the centre "
                         f"of its part {spec.part!r}, more than the {C.SIM_MAX_POSE_OFFSET:g} m "
                         "execution aligns: its pose is not of this object (query it again)")
    approach = float(np.linalg.norm(spec.object_T_pregrasp[:3, 3]
                                    - spec.object_T_grasp[:3, 3]))
    if approach > C.SIM_MAX_POSE_OFFSET:
        raise ValueError(f"grasp {spec.rank} ({spec.grasp}): its pre-grasp lies {approach:.3g} "
                         f"m from the grasp, more than {C.SIM_MAX_POSE_OFFSET:g} m (the synthesis "
                         f"puts it {C.PREGRASP_DISTANCE:g} m back)")


def _aligned(spec: GraspSpec, obj: SimObject, hand: HandModel, world_T_object: NDArray
             ) -> tuple[NDArray, NDArray]:
    """World pre-grasp and grasp poses with the grasp type's holding point on the part.

    The synthesis poses put the palm centre on the part's surface (core Eq. 35). Where a
    grasp type holds the object (its fingertips' meeting point for pad and side opposition,
    just below the knuckles for palm opposition) depends on the type; the hand is shifted
    in its own frame so that that point coincides with the part centre — the execution
    offset the core paper's Section 6.2 found necessary on the real robot.
    """
    world_T_grasp = world_T_object @ spec.object_T_grasp
    world_T_pre = world_T_object @ spec.object_T_pregrasp
    shift = np.eye(4)
    shift[:3, 3] = _alignment_shift(spec, obj, hand)
    world_T_pre, world_T_grasp = world_T_pre @ shift, world_T_grasp @ shift
    # The shift can undo the synthesis' table offset (core Section 6.2): a side pad grasp's
    # fingertips meet on the thumb side, so centring them lowers the little finger's side
    # of the hand by centimetres. Raise both poses until the open hand clears the table.
    q_open = hand.pregrasp_posture(spec.grasp)
    low = min(_lowest_point(hand, T, q_open) for T in (world_T_pre, world_T_grasp))
    if low < C.SIM_TABLE_CLEARANCE:
        world_T_pre, world_T_grasp = world_T_pre.copy(), world_T_grasp.copy()
        world_T_pre[2, 3] += C.SIM_TABLE_CLEARANCE - low
        world_T_grasp[2, 3] += C.SIM_TABLE_CLEARANCE - low
    return world_T_pre, world_T_grasp


def _lowest_point(hand: HandModel, world_T_hand: NDArray, q: NDArray) -> float:
    """Lowest world z (m) of the hand's collision shapes in posture q at a pose."""
    poses = hand.link_poses(q)
    low = np.inf
    for link in hand.links:
        if link.shape == "none":
            continue
        T = world_T_hand @ poses[link.name] @ link.link_T_shape
        if link.shape == "box":
            half = np.asarray(link.size) / 2
            z = T[2, 3] - float(np.abs(T[2, :3]) @ half)
        elif link.shape == "capsule":
            r, length = link.size
            z = T[2, 3] - abs(T[2, 2]) * length / 2 - r
        else:
            z = T[2, 3] - link.size[0]
        low = min(low, float(z))
    return low


def _attempt(sim: _Sim, spec: GraspSpec, obj: SimObject, world_T_object: NDArray,
             rng: np.random.Generator, noise: float, recorder: Recorder, frame0: int
             ) -> tuple[Attempt, int]:
    t_start = time.perf_counter()
    hand = sim.hand
    gid = spec.grasp
    sim.reset(obj)
    world_T_pre, world_T_grasp = _aligned(spec, obj, hand, world_T_object)
    if noise > 0:  # execution noise: a position error of the arm, metres
        jitter = rng.normal(0.0, noise, 3)
        world_T_pre = world_T_pre.copy()
        world_T_grasp = world_T_grasp.copy()
        world_T_pre[:3, 3] += jitter
        world_T_grasp[:3, 3] += jitter
    q_open = hand.pregrasp_posture(gid)
    dq = hand.closing_synergy(gid)
    active = hand.active_fingers(gid)
    sim.load_hand(world_T_pre, q_open)
    mass = float(sim.p.getDynamicsInfo(sim.obj, -1, physicsClientId=sim.client)[0])
    set_points = _set_points(hand, gid, active, mass)
    fingers = {}
    for f in FINGERS:
        slots = list(hand.finger_joints[f])
        fingers[f] = _Finger(slots, f in active, set_point=set_points.get(f, 0.0))
    recorder.target = world_T_grasp[:3, 3]
    dt = C.SIM_TIME_STEP
    step = frame0
    object_start = sim.object_pose()

    moving = np.abs(dq) > 1e-9
    guarded = np.where(moving, C.SIM_GUARDED_TORQUE * hand.scale, sim.efforts)
    torque = guarded.copy()
    squeeze = [False]
    order = [f for f in FINGERS if fingers[f].active]
    slots = {f: np.asarray(fingers[f].slots) for f in order}
    # anti-windup: a finger that loses its contact must not wind its torque up to the
    # motor limit and fling the part when it touches again; cap at twice the torque of its
    # set-point on a fingertip lever
    lever = C.FINGER_LEVER * hand.scale
    limits = {f: min(float(sim.efforts[slots[f]].max()), 2.0 * fingers[f].set_point * lever)
              for f in order}
    s_joint = np.zeros(len(q_open))
    rate = dt / C.SIM_SYNERGY_TIME  # closure fraction per step

    def control(forces: Mapping[str, float], closing: bool) -> None:
        """Closing along the synergy with a guarded (low) torque; on the tactile event the
        finger stops where it touched, so it does not push the part away while the others
        arrive; once every active finger touches (or the closing time is up) each finger
        is force-controlled: a PI loop on its motor torque limit towards its grip
        set-point (the low-level controller of handover Section 6.1.1)."""
        if not squeeze[0] and all(fingers[f].touching for f in order):
            squeeze[0] = True
        for f in order:
            fg = fingers[f]
            force = forces[f]
            if not fg.touching and force >= C.TACTILE_CONTACT_THRESHOLD:
                fg.touching = True  # tactile event
                fg.torque = C.SIM_GUARDED_TORQUE * hand.scale
            if (closing and not fg.touching) or squeeze[0]:
                fg.s = min(fg.s + rate, 1.0)
            idx = slots[f]
            if fg.touching and squeeze[0]:
                err = fg.set_point - force
                fg.torque = min(max(fg.torque + C.FORCE_KI * err * dt, 0.02), limits[f])
                tau = min(max(fg.torque + C.FORCE_KP * err, 0.02), limits[f])
                torque[idx] = np.where(moving[idx], np.minimum(tau, sim.efforts[idx]),
                                       sim.efforts[idx])
            s_joint[idx] = fg.s
        q = np.clip(q_open + s_joint * dq, hand.lower, hand.upper)
        sim.command(q, torque)

    # approach: pre-grasp -> grasp along the approach axis, hand open
    n_app = int(round(C.SIM_APPROACH_TIME / dt))
    for k in range(1, n_app + 1):
        sim.move_base(_interp_pose(world_T_pre, world_T_grasp, k / n_app))
        sim.command(q_open, sim.efforts)
        sim.step()
        recorder.capture(sim.p, sim.client, step)
        step += 1
    displaced = np.linalg.norm(sim.object_pose()[:3, 3] - object_start[:3, 3])
    # close with tactile feedback
    n_close = int(round(C.SIM_CLOSE_TIME / dt))
    for _ in range(n_close):
        control(sim.finger_forces(), closing=True)
        sim.step()
        recorder.capture(sim.p, sim.client, step)
        step += 1
        if all(fg.touching or not fg.active for fg in fingers.values()):
            break
    touched = [f for f, fg in fingers.items() if fg.touching]
    if touched:
        # Force control before the lift, with whatever touches when the closing time is
        # up: at least SIM_SETTLE_TIME, then until the grip has converged (lifting on a
        # half-built grip, at a third of the set-points, slid the part out of the fingers).
        squeeze[0] = True
        n_min = int(round(C.SIM_SETTLE_TIME / dt))
        for k in range(1, int(round(C.SIM_SETTLE_MAX / dt)) + 1):
            forces = sim.finger_forces()
            control(forces, closing=False)
            sim.step()
            recorder.capture(sim.p, sim.client, step)
            step += 1
            if k >= n_min and _grip_converged(forces, fingers):
                break
    if not touched:  # nothing to lift: skip the lift and hold
        forces = sim.finger_forces()
        reason = "no finger reached the object" + (
            f" (the approach pushed it {displaced:.3f} m)" if displaced > 0.01 else "")
        return Attempt(
            rank=spec.rank, grasp=gid, approach=spec.approach, part=spec.part,
            primitive=spec.primitive, variant=spec.variant, success=False, lift_height=0.0,
            contacts={f: forces[f] for f in FINGERS}, grip_strength=grip_strength(forces),
            slip=0.0, wall_time=time.perf_counter() - t_start,
            sim_time=(step - frame0) * dt, reason=reason,
            features=None if spec.features is None else dict(spec.features), spec=spec,
        ), step
    lift_contacts = sim.finger_forces()
    hand_T_obj0 = np.linalg.inv(sim.hand_pose()) @ sim.object_pose()
    z0 = sim.object_pose()[2, 3]
    # lift, then hold
    n_lift = int(round(C.SIM_LIFT_TIME / dt))
    n_hold = int(round(C.SIM_HOLD_TIME / dt))
    lifted = world_T_grasp.copy()
    lifted[2, 3] += C.SIM_LIFT_HEIGHT
    hand_T_last = hand_T_obj0
    for k in range(1, n_lift + n_hold + 1):
        if k <= n_lift:
            sim.move_base(_interp_pose(world_T_grasp, lifted, k / n_lift))
        control(sim.finger_forces(), closing=False)
        sim.step()
        recorder.capture(sim.p, sim.client, step)
        step += 1
        if k % C.SLIP_CHECK_STEPS == 0:
            obj_pose = sim.object_pose()
            if obj_pose[2, 3] < z0 - C.SIM_DROP_DISTANCE:
                break  # dropped: nothing more to learn from the hold
            # High-level stabiliser (handover Section 6.1.1 regulates the object position
            # by the force set-points): the part moving in the hand raises every set-point.
            hand_T_obj = np.linalg.inv(sim.hand_pose()) @ obj_pose
            if np.linalg.norm(hand_T_obj[:3, 3] - hand_T_last[:3, 3]) > C.SLIP_REFLEX_DISTANCE:
                for fg in fingers.values():
                    fg.set_point = min(fg.set_point * C.SLIP_REFLEX_GAIN, C.GRIP_FORCE_MAX)
                for f in order:
                    limits[f] = min(float(sim.efforts[slots[f]].max()),
                                    2.0 * fingers[f].set_point * lever)
            hand_T_last = hand_T_obj
    forces = sim.finger_forces()
    final = sim.object_pose()
    lift = float(final[2, 3] - z0)
    hand_T_obj = np.linalg.inv(sim.hand_pose()) @ final
    slip = float(np.linalg.norm(hand_T_obj[:3, 3] - hand_T_obj0[:3, 3]))
    touching = [f for f in FINGERS if forces[f] > 1e-3]
    ok = lift >= C.SIM_SUCCESS_LIFT and len(touching) >= C.SIM_SUCCESS_MIN_FINGERS
    if ok:
        reason = f"lifted {lift:.3f} m, held by {', '.join(touching)}"
    elif lift < C.SIM_SUCCESS_LIFT:
        reason = f"object slipped out: rose {lift:.3f} m of {C.SIM_LIFT_HEIGHT:.2f} m"
    else:
        reason = f"only {len(touching)} finger(s) still touch the object"
    attempt = Attempt(
        rank=spec.rank, grasp=gid, approach=spec.approach, part=spec.part,
        primitive=spec.primitive, variant=spec.variant, success=bool(ok), lift_height=lift,
        contacts={f: forces[f] for f in FINGERS}, grip_strength=grip_strength(forces),
        slip=slip, wall_time=time.perf_counter() - t_start, sim_time=(step - frame0) * dt,
        reason=reason, features=None if spec.features is None else dict(spec.features),
        lift_contacts={f: lift_contacts[f] for f in FINGERS}, spec=spec,
    )
    log.info("grasp %d (%s, %s): %s", spec.rank, gid, spec.approach, reason)
    return attempt, step


def execute(
    grasps: Iterable[Any],
    obj: Any,
    *,
    world_T_object: ArrayLike | None = None,
    world_T_body: ArrayLike | None = None,
    model: Any = None,
    hand: str = "right",
    attempts: int | None = None,
    seed: int = 0,
    noise: float = 0.0,
    record: str | Path | None = None,
    gui: bool = False,
    stop_on_success: bool = True,
) -> list[Attempt]:
    """Try ranked grasps on an object in pybullet until one lifts it.

    Parameters
    ----------
    grasps : iterable of GraspCandidate, dict (grasp-list JSON entries) or GraspSpec
        In rank order; poses are hand-frame poses in the grasps' object frame.
    obj : str, Path, EverydayObject, ObjectModel, ndarray or SimObject
        See :func:`load_object`.
    world_T_object : array_like, shape (4, 4), optional
        Pose of the grasps' object frame in the world (the grasp-list JSON's
        ``world_T_object``). Default: the built object's own (for a cloud or ObjectModel,
        its ``input_T_object``; otherwise the body frame).
    world_T_body : array_like, shape (4, 4), optional
        Placement of a bundled object, URDF or mesh.
    model : ObjectModel, optional
        The decomposition the grasps were synthesised on: its ``input_T_object`` is the
        default ``world_T_object`` and its parts' centres align the grasps.
    hand : {"right", "left"}
    attempts : int, optional
        At most this many grasps are tried (default all).
    seed : int
        Seeds the execution noise and a bundled object's instance.
    noise : float
        Standard deviation (m) of a position error added to each attempt's hand poses.
    record : path or Recorder, optional
        Write the attempts as a GIF (``.gif``), a folder of PNG frames (a path without a
        suffix, or a folder) or PNG frames beside the path (any other suffix); see
        :class:`Recorder`.
    gui : bool
        Open the pybullet window (falls back to headless with a warning without display).
    stop_on_success : bool
        Stop at the first success (default); False runs every grasp (benchmarks).

    Returns
    -------
    list of Attempt
        In the order tried.
    """
    specs = [GraspSpec.from_any(g, i + 1) for i, g in enumerate(grasps)]
    if attempts is not None:
        if int(attempts) < 1:
            raise ValueError(f"attempts must be >= 1, got {attempts}")
        specs = specs[: int(attempts)]
    if not specs:
        raise ValueError("no grasps to execute; run `graspkb query` first or pass --task")
    if noise < 0 or not np.isfinite(noise):
        raise ValueError(f"noise must be a standard deviation >= 0 in metres, got {noise}")
    hand_model = HandModel(hand)
    sim_obj = load_object(obj, world_T_body=world_T_body, seed=seed)
    if model is not None:
        sim_obj = replace(sim_obj, part_centres=_part_centres(model))
        if world_T_object is None:
            world_T_object = model.input_T_object
    if world_T_object is not None:
        frame = _check_pose(world_T_object, "world_T_object").copy()
        frame[2, 3] += sim_obj.raised  # the body was raised onto the table: follow it
    else:
        frame = sim_obj.world_T_object
    for spec in specs:
        _check_offsets(spec, sim_obj, hand_model)
    rng = np.random.default_rng(seed)
    recorder = record if isinstance(record, Recorder) else Recorder(record)
    sim = _Sim(hand_model, gui=gui)
    results: list[Attempt] = []
    try:
        step = 0
        for spec in specs:
            attempt, step = _attempt(sim, spec, sim_obj, frame, rng, noise, recorder, step)
            results.append(attempt)
            if attempt.success and stop_on_success:
                break
    finally:
        sim.close()
    recorder.write()
    return results


def result_json(attempts: Sequence[Attempt], *, task: str | None = None,
                obj: str | None = None, grasps_file: str | None = None,
                hand: str | None = None, world_T_object: ArrayLike | None = None,
                model: Any = None, seed: int | None = None,
                grasps_sha256: str | None = None, object_sha256: str | None = None,
                object_points: int | None = None, scale: float | None = None
                ) -> dict[str, Any]:
    """The execution-result document (input of ``graspkb feedback`` and ``graspkb replay``).

    ``hand`` is the hand that executed; each attempt carries the poses it executed
    (:meth:`Attempt.to_dict`), and ``world_T_object`` (the grasps' object frame in the
    world), ``model`` (the decomposition's superquadrics, :func:`model_to_dict`) and
    ``seed`` (a bundled object's instance) are what ``graspkb replay`` needs to run them
    again without the grasp list; ``grasps_sha256`` is the grasp list file's hash. For a
    cloud file ``obj``, ``object_sha256`` (its hash), ``object_points`` (its finite points)
    and ``scale`` (the factor its coordinates were read at) let replay tell that the file
    is still the cloud ``model`` was decomposed from (:func:`check_cloud_matches`).
    """
    from graspkb.synthesis.ranking import RESULT_FORMAT, RESULT_VERSION

    doc: dict[str, Any] = {
        "graspkb": RESULT_FORMAT,
        "version": RESULT_VERSION,
        "task": task,
        "object": obj,
        "grasps": grasps_file,
        "hand": hand,
        "success": any(a.success for a in attempts),
        "attempts": [a.to_dict() for a in attempts],
    }
    for key, value in (("grasps_sha256", grasps_sha256), ("object_sha256", object_sha256),
                       ("object_points", object_points), ("scale", scale)):
        if value is not None:
            doc[key] = value
    if seed is not None:
        doc["seed"] = int(seed)
    if world_T_object is not None:
        doc["world_T_object"] = _check_pose(world_T_object, "world_T_object").tolist()
    if model is not None:
        doc["model"] = model_to_dict(model)
    return doc
