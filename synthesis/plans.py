"""What ``graspkb execute`` runs: an :class:`ExecutionPlan` built from a grasp list
(:func:`plan_from_list`) or from a query of the object (:func:`plan_from_query`).

Library logic below the command line: :mod:`synthesis.commands.sim` parses the options,
calls these and prints; :mod:`synthesis.replay` tells a cloud from a physical object with
:func:`is_physical` too.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from graspkb.synthesis.errors import UsageError
from graspkb.synthesis.formats.documents import document_errors, document_path
from graspkb.synthesis.formats.grasp_list import object_parts, read_grasp_list

__all__ = ["ExecutionPlan", "is_physical", "plan_from_list", "plan_from_query"]

log = logging.getLogger(__name__)

# (the cloud's SHA-256, its finite points, the scale it was read at), or None each
_NO_CLOUD: tuple[str | None, int | None, float | None] = (None, None, None)


@dataclass
class ExecutionPlan:
    """What ``graspkb execute`` runs: the object to simulate, the grasps and their frame.

    Attributes
    ----------
    obj : object
        What :func:`synthesis.execution.load_object` builds the body from.
    grasps : list
        The grasps to try, best first.
    world_T_object : ndarray, shape (4, 4)
        The grasps' object frame in the world (m).
    model : decomposition.ObjectModel or None
        The decomposition aligning the grasps (None: the body's).
    stored : decomposition.ObjectModel or None
        The decomposition the result keeps for replay.
    task, hand : str or None, str
    sha256 : str or None
        The grasp list's SHA-256.
    cloud_sha256, cloud_points, scale : str, int, float or None
        A cloud file simulated from ``stored``: its hash, its finite points and the factor
        its coordinates were read at.
    """

    obj: Any
    grasps: list
    world_T_object: Any
    model: Any
    stored: Any
    task: str | None
    hand: str
    sha256: str | None = None
    cloud_sha256: str | None = None
    cloud_points: int | None = None
    scale: float | None = None


def is_physical(path: Path) -> bool:
    """True for a URDF or a triangle mesh (simulated as is), False for a point cloud.

    Parameters
    ----------
    path : Path
        An object file (its suffix, and for a PLY or OBJ whether it has faces).

    Returns
    -------
    bool
    """
    # (the simulation's names: public as MESH_SUFFIXES / has_faces once synthesis.sim lands)
    from graspkb.synthesis.sim.objects import MESH_SUFFIXES, has_faces

    suffix = path.suffix.lower()
    return suffix == ".urdf" or (suffix in MESH_SUFFIXES and has_faces(path))


# ----------------------------------------------------------------------------- a grasp list


def plan_from_list(grasps: str | Path, obj: str, *, hand: str | None = None,
                   scale: float | None = None) -> ExecutionPlan:
    """The plan of ``execute --grasps``: the list's grasps, frame and stored decomposition.

    A cloud ``obj`` is built from the very superquadrics the grasps were computed on, so
    it must be that cloud (the list's file unchanged, or a cloud on its parts, read at
    the list's scale).

    Parameters
    ----------
    grasps : str or Path
        The grasp list (``graspkb query --json``).
    obj : str
        A point cloud, a triangle mesh, a URDF or a bundled object's name.
    hand : {"right", "left"}, optional
        The hand (default: the list's, else the right).
    scale : float, optional
        ``--scale``: must equal the list's own scale; a cloud only.

    Returns
    -------
    ExecutionPlan
        The list's grasps, its ``world_T_object`` (4, 4, metres) and decomposition.

    Raises
    ------
    FileNotFoundError
        ``grasps`` does not exist.
    ValueError
        A malformed grasp list, a cloud that is not the list's, or ``--scale`` where it
        does not apply (``UsageError``).
    """
    from graspkb.kb.files import file_sha256
    from graspkb.synthesis.execution import check_cloud_matches, model_from_grasp_list

    if not Path(grasps).exists():
        raise FileNotFoundError(f"grasp list not found: {grasps}")
    data = read_grasp_list(grasps)
    name = Path(grasps).name
    read_at = _scale(data.get("scale"), scale, obj, name)
    listed = data.get("hand")
    if hand and listed and hand != listed:
        log.warning("the grasps in %s were computed for the %s hand; the %s hand meets "
                    "them mirrored (query again with --hand %s)", grasps, listed, hand, hand)
    with document_errors(grasps, "grasp list"):
        stored = model_from_grasp_list(data, f'{grasps}: "object"')
        n_points = _listed_points(data)
    source = Path(obj)
    target: Any = obj
    model = stored
    cloud = _NO_CLOUD
    is_cloud = source.exists() and not source.is_dir() and not is_physical(source)
    if is_cloud and stored is not None:
        digest = check_cloud_matches(source, stored, _listed_cloud(data, Path(grasps)),
                                     what=name, n_points=n_points,
                                     sha256=data.get("cloud_sha256"), scale=read_at)
        target, model = stored, None
        cloud = (digest, n_points, read_at)
    elif scale is not None:
        raise UsageError("--scale applies to a point-cloud file; a mesh, a URDF or a "
                         "bundled object is simulated in metres" if not is_cloud else
                         f"--scale applies to a cloud checked against the list's parts, and "
                         f"{name} holds no superquadric; leave --scale out")
    return ExecutionPlan(target, data["grasps"], data["world_T_object"], model, stored,
                         data.get("task"), hand or listed or "right", file_sha256(grasps),
                         *cloud)


def _scale(listed: float | None, given: float | None, obj: str, name: str) -> float | None:
    """The scale a cloud is read at: the list's (``--scale``, when given, must equal it)."""
    if given is not None:
        if listed is not None and not math.isclose(given, listed, rel_tol=1e-9):
            raise UsageError(f"--scale {given:g} differs from the scale {listed:g} {name} "
                             "was queried at; leave --scale out (the list's is used)")
        return given
    if listed is not None and listed != 1:
        log.info("reading %s at the scale %g %s was queried at", obj, listed, name)
    return listed


def _listed_cloud(data: dict[str, Any], grasps_path: Path) -> str | None:
    """The cloud a grasp list names, found in the list's folder (only to say, when the
    cloud given is refused, whether it is that one), else None: a name leading out of that
    folder is not followed (:func:`synthesis.formats.documents.document_path`)."""
    cloud = data.get("cloud")
    if not isinstance(cloud, str) or not cloud:
        return None
    try:
        candidate = document_path(cloud, grasps_path, what="cloud")
    except ValueError:
        return None
    return str(candidate) if candidate.is_file() else None


def _listed_points(data: dict[str, Any]) -> int | None:
    """How many points the list's query used (``cloud_points``; an older list: the sum of
    its parts' ``points``), or None when it does not say."""
    if data.get("cloud_points") is not None:
        return int(data["cloud_points"])
    counts = [p.get("points") for p in object_parts(data.get("object"))]
    if not counts or any(n is None for n in counts):
        return None
    return sum(int(n) for n in counts if n is not None)


# ----------------------------------------------------------------------------- a query


def plan_from_query(obj: str, *, kb: Any = None, task: str | None = None,
                    hand: str | None = None, attempts: int | None = None,
                    scale: float | None = None, seed: int = 0) -> ExecutionPlan:
    """The plan of ``execute --task``: a cloud decomposed and queried, its best grasps kept.

    The cloud is the file ``obj``, or the virtual sensor's view of a mesh or bundled
    object; the ``attempts`` best (5 by default) are kept.

    Parameters
    ----------
    obj : str
        A point cloud, a triangle mesh or a bundled object's name.
    kb : str, Path or None
        The knowledge base (None: the bundled one).
    task : str, optional
    hand : {"right", "left"}, optional
        Default the right.
    attempts : int, optional
        How many of the best grasps to keep (default 5).
    scale : float, optional
        Multiply a cloud file's coordinates by this first (0.001 for millimetres).
    seed : int
        Seed of the object instance, the rendering and the decomposition.

    Returns
    -------
    ExecutionPlan
        The object, the ranked grasps and ``world_T_object`` (4, 4, metres).

    Raises
    ------
    ValueError
        A bad cloud or object, an unknown task, or ``--scale`` for a mesh or bundled
        object (``UsageError``).
    OSError
        An unreadable cloud or knowledge base.
    """
    import numpy as np

    from graspkb.decomposition import decompose, load_cloud
    from graspkb.kb import KnowledgeBase
    from graspkb.synthesis.planning.query import query_points, synthesize

    source = Path(obj)
    raised = 0.0  # m the simulation lifts a mesh onto the table
    body: Any = None
    if source.exists() and not is_physical(source):
        points, _ = load_cloud(source, scale=scale)
    else:
        if scale is not None:
            raise UsageError("--scale applies to a point-cloud file; a mesh or a bundled "
                             "object is rendered in metres")
        body, points, raised = _rendered_object(obj, source, seed)
    model = decompose(query_points(points), random_state=seed)
    with KnowledgeBase.open(kb) as opened:
        grasps = synthesize(model, opened, task=task, hand=hand or "right",
                            top_k=attempts or 5, random_state=seed)
    world_T_object = np.array(model.input_T_object, dtype=float)
    world_T_object[2, 3] -= raised  # execute raises the frame with the body
    cloud = _NO_CLOUD
    if body is None:  # a cloud file, simulated from its decomposition
        from graspkb.kb.files import file_sha256

        cloud = (file_sha256(source), len(model.points), scale)
    return ExecutionPlan(model if body is None else body, grasps, world_T_object, model,
                         model, task, hand or "right", None, *cloud)


def _rendered_object(name: str, source: Path, seed: int) -> tuple[Any, Any, float]:
    """A mesh or bundled object to simulate, the partial cloud (n, 3) the virtual sensor
    sees of it (world frame, m) and how far (m) the simulation raises the mesh onto the
    table (the view is of it there)."""
    import numpy as np

    from graspkb import datasets
    from graspkb.synthesis.execution import load_object

    if source.exists():
        if source.suffix.lower() == ".urdf":
            raise UsageError(f"{source}: a URDF needs --grasps (a grasp list queried on a "
                             "cloud of it); without --grasps the object is a point cloud, "
                             "a triangle mesh or a bundled object")
        import trimesh

        body = load_object(source, seed=seed)  # V-HACD, raised onto the table
        placed = np.eye(4)
        placed[2, 3] = body.raised
        points, _ = datasets.render_cloud(trimesh.load(source, force="mesh"),
                                          world_T_object=placed, seed=seed)
        return body, points, body.raised
    if name not in tuple(datasets.OBJECTS):
        if any(sep in name for sep in "/\\") or source.suffix:
            raise FileNotFoundError(f"object file not found: {name}")
        raise ValueError(f"unknown object {name!r}: without --grasps the object is a "
                         "point cloud, a triangle mesh or a bundled object "
                         f"({', '.join(datasets.OBJECTS)})")
    obj = datasets.make_object(name, seed=seed)
    points, _ = datasets.render_cloud(obj, seed=seed)
    return obj, points, 0.0
