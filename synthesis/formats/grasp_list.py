"""The grasp-list format: ``graspkb query --json``, read by ``graspkb execute --grasps``.

One grasp list holds the ranked grasps of one query (:class:`GraspCandidate` entries),
the object's decomposition they were computed on and the frame that maps them to the
world. Its fields are documented, and checked, by the JSON Schema
``graspkb/synthesis/formats/schemas/grasp_list.schema.json``; :func:`read_grasp_list` adds
what a schema cannot say (rigid transforms, the parts the grasps name, a finite scale).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb.files import atomic_write, file_sha256
from graspkb.kb.rotations import check_transform
from graspkb.kb.rotations import quat_xyzw_from_matrix as quat_xyzw
from graspkb.kb.vocabulary import REGIONS, grasp
from graspkb.synthesis.formats.documents import (
    check_format,
    document_errors,
    document_name,
    is_count,
    is_positive,
    read_document,
    validate,
)

__all__ = [
    "FORMAT",
    "VERSION",
    "GraspCandidate",
    "object_parts",
    "read_grasp_list",
    "write_grasp_list",
]

FORMAT = "grasp-list"
VERSION = 1
SCHEMA = "grasp_list"


@dataclass(frozen=True)
class GraspCandidate:
    """One grasp hypothesis: a grasp type on a part, with its hand poses and score.

    Attributes
    ----------
    rank : int or None
        1 = best; None for a discarded (infeasible) candidate.
    score : float
        The product of :attr:`factors`.
    grasp, grasp_name : str
        Grasp type id (``g1`` … ``g33``) and name.
    part : str
        Region of the part (``top``, ``middle``, ``bottom``, ``whole``).
    primitive : str
        The part's primitive id.
    approach : str
        ``"top"`` or ``"side"``.
    variant : str or None
        Side approach seen from the robot: ``"right"``, ``"left"``, ``"front"``, ``"back"``.
    object_T_pregrasp, object_T_grasp : ndarray, shape (4, 4)
        Hand-frame poses in the object frame (m).
    factors : dict
        ``part``, ``grasp``, ``approach``, ``fit``, ``lever``, ``rank_pool``; ``score`` is
        their product.
    aperture : float
        Width of the part across the grasp (m), what the hand has to span.
    lift : float
        How far a side grasp was raised above the part's centre so that the hand clears the
        table (m; core Section 6.2's offsets), 0 when not.
    feasible : bool
    reason : str or None
        Why the candidate was discarded.
    """

    rank: int | None
    score: float
    grasp: str
    grasp_name: str
    part: str
    primitive: str
    approach: str
    variant: str | None
    object_T_pregrasp: NDArray[np.float64] = field(repr=False)
    object_T_grasp: NDArray[np.float64] = field(repr=False)
    factors: dict[str, float] = field(repr=False)
    aperture: float
    lift: float = 0.0
    feasible: bool = True
    reason: str | None = None
    features: dict[str, float] = field(default_factory=dict, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (DESIGN.md / common brief grasp-list entry).

        Returns
        -------
        dict
            The entry: the poses as ``{"position": [x, y, z] (m), "quat_xyzw": [...]}``
            in the object frame, the factors and the other attributes.
        """

        def pose(T: NDArray) -> dict[str, list[float]]:
            return {"position": T[:3, 3].tolist(), "quat_xyzw": quat_xyzw(T[:3, :3]).tolist()}

        out: dict[str, Any] = {
            "rank": self.rank, "score": self.score, "grasp": self.grasp,
            "grasp_name": self.grasp_name, "part": self.part, "primitive": self.primitive,
            "approach": self.approach, "variant": self.variant,
            "object_T_pregrasp": self.object_T_pregrasp.tolist(),
            "object_T_grasp": self.object_T_grasp.tolist(),
            "pregrasp": pose(self.object_T_pregrasp), "grasp_pose": pose(self.object_T_grasp),
            "factors": dict(self.factors), "aperture": self.aperture, "lift": self.lift,
        }
        if self.features:
            out["features"] = dict(self.features)
        if not self.feasible:
            out["feasible"] = False
            out["reason"] = self.reason
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> GraspCandidate:
        """Inverse of :meth:`to_dict` (validates the poses).

        Parameters
        ----------
        d : mapping
            One grasp-list entry, as :meth:`to_dict` writes it.

        Returns
        -------
        GraspCandidate

        Raises
        ------
        ValueError
            A missing key, or a pose that is no rigid transform.
        """
        try:
            return cls(
                rank=None if d.get("rank") is None else int(d["rank"]),
                score=float(d["score"]), grasp=grasp(d["grasp"]).id,
                grasp_name=str(d.get("grasp_name", grasp(d["grasp"]).name)),
                part=str(d["part"]), primitive=str(d["primitive"]),
                approach=str(d["approach"]), variant=d.get("variant"),
                object_T_pregrasp=check_transform(d["object_T_pregrasp"], "object_T_pregrasp"),
                object_T_grasp=check_transform(d["object_T_grasp"], "object_T_grasp"),
                factors={k: float(v) for k, v in d.get("factors", {}).items()},
                aperture=float(d.get("aperture", float("nan"))),
                lift=float(d.get("lift", 0.0)),
                feasible=bool(d.get("feasible", True)), reason=d.get("reason"),
                features={k: float(v) for k, v in (d.get("features") or {}).items()})
        except KeyError as exc:
            raise ValueError(f"grasp entry lacks {exc.args[0]!r}") from None


def read_grasp_list(path: str | Path) -> dict[str, Any]:
    """Read a grasp-list JSON, or a one-line error naming the file and the field.

    Parameters
    ----------
    path : str or Path
        The grasp list (``graspkb query --json``).

    Returns
    -------
    dict
        The file's keys, with ``world_T_object`` a (4, 4) array and ``grasps`` (and
        ``discarded`` when present) lists of :class:`GraspCandidate`. The schema checks
        every field (``cloud_sha256``, ``cloud_points`` and ``scale``, which lists
        written before them lack, when present).

    Raises
    ------
    ValueError, OSError
        A missing, unreadable or malformed file, naming it and the field.
    """
    path = Path(path)
    data = read_document(path, "grasp list")
    with document_errors(path, "grasp list"):
        return _checked_grasp_list(data, path)


def _checked_grasp_list(data: Any, path: Path) -> dict[str, Any]:
    check_format(data, path, FORMAT, "grasp list", version=VERSION)
    validate(data, SCHEMA, path)
    try:
        data["world_T_object"] = check_transform(data["world_T_object"], "world_T_object")
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: {exc}") from None
    scale = data.get("scale")
    if scale is not None and not is_positive(scale):  # NaN and infinity are JSON numbers
        raise ValueError(f"{path}: scale: must be a finite number > 0 (0.001 for "
                         f"millimetres), got {scale!r:.40}")
    parts = object_parts(data.get("object"), f'{path}: "object"')
    regions = tuple(p["region"] for p in parts) if parts else REGIONS
    data["grasps"] = _grasp_entries(data["grasps"], "grasps", regions, path)
    if "discarded" in data:
        data["discarded"] = _grasp_entries(data["discarded"], "discarded", regions, path)
    return data


def object_parts(obj: Any, where: str = '"object"') -> list[Mapping[str, Any]]:
    """The parts of a grasp list's ``object`` (or an execution result's ``model``).

    What the schema's ``$defs/model`` says, for a model handed over in memory (a grasp
    list read from a file has passed the schema already):
    :func:`synthesis.execution.model_from_grasp_list` and ``graspkb execute`` check it
    here. ``obj`` None, or without ``parts``, holds no parts; otherwise ``obj`` is a JSON
    object whose ``parts`` is a list of objects, each with a ``region`` of
    :data:`kb.vocabulary.REGIONS`, ``points`` (when given) an integer >= 0 and
    ``superquadric`` (when given) an object.

    Parameters
    ----------
    obj : object
        The parsed ``object`` (or ``model``), or None.
    where : str
        Where ``obj`` is, for the message.

    Returns
    -------
    list of mapping
        The parts, as they are (empty when ``obj`` holds none).

    Raises
    ------
    ValueError
        A malformed model, one line naming ``where`` and the field.
    """
    if obj is None:
        return []
    if not isinstance(obj, Mapping):
        raise ValueError(f"{where} must be an object with a \"parts\" list, got "
                         f"{type(obj).__name__} {obj!r:.60}")
    parts = obj.get("parts")
    if parts is None:
        return []
    if not isinstance(parts, list):
        raise ValueError(f"{where}.parts must be a list of parts, got "
                         f"{type(parts).__name__} {parts!r:.60}")
    for i, part in enumerate(parts):
        at = f"{where}.parts[{i}]"
        if not isinstance(part, Mapping):
            raise ValueError(f"{at} must be an object with region and superquadric, got "
                             f"{part!r:.60}")
        if part.get("region") not in REGIONS:
            raise ValueError(f"{at}: \"region\" must be one of {', '.join(REGIONS)}, got "
                             f"{part.get('region')!r:.60}")
        n = part.get("points")
        if n is not None and not is_count(n):
            raise ValueError(f"{at} ({part['region']}): \"points\" must be an integer >= 0, "
                             f"got {n!r:.60}")
        sq = part.get("superquadric")
        if sq is not None and not isinstance(sq, Mapping):
            raise ValueError(f"{at} ({part['region']}): \"superquadric\" must be an object "
                             f"of a1 ... psi, got {sq!r:.60}")
    return parts


def _grasp_entries(entries: list[Any], key: str, regions: tuple[str, ...], path: Path
                   ) -> list[GraspCandidate]:
    """:class:`GraspCandidate` of each (schema-checked) entry; its part one the object
    lists."""
    out = []
    for i, entry in enumerate(entries):
        where = f"{path}: {key}[{i}]"
        where += f" (rank {entry.get('rank')})" if entry.get("rank") is not None else ""
        if entry["part"] not in regions:
            raise ValueError(f"{where}: \"part\" must be one of the object's parts "
                             f"{', '.join(regions)}, got {entry['part']!r}")
        try:
            out.append(GraspCandidate.from_dict(entry))
        except (TypeError, ValueError, OverflowError) as exc:  # 1e400 as an int: overflow
            raise ValueError(f"{where}: {exc}") from None
    return out


def _object_dict(q: Any) -> dict[str, Any]:
    m = q.model
    parts = [p.to_dict() for p in m.parts]
    return {"method": getattr(m, "method", None), "frame": getattr(m, "frame", None),
            "vertical": bool(m.vertical), "parts": parts,
            "part_posterior": q.part_posterior,
            "identity": q.identity, "object_posterior": q.object_posterior}


def write_grasp_list(
    path: str | Path, query: Any, cloud: str | None = None, explain: bool = False,
    input_T_world: ArrayLike | None = None, *, scale: float | None = None,
) -> Path:
    """Write the JSON of a query (common brief, "Grasp candidates").

    Parameters
    ----------
    path : str or Path
        Output file.
    query : synthesis.planning.GraspQuery
        From :func:`synthesis.planning.synthesize_query`.
    cloud : str, optional
        Where the cloud came from. When it names a file, its SHA-256 (``cloud_sha256``)
        and the number of points the query used (``cloud_points``) are written too:
        ``graspkb execute --grasps`` accepts that file unchanged without reading it, and
        checks any other cloud against the list's parts.
    explain : bool
        Also write the discarded candidates (key ``discarded``).
    input_T_world : array_like, shape (4, 4), optional
        The sensor frame the cloud was levelled from (the inverse of ``graspkb clean
        --level``'s ``world_T_input``): then ``input_T_world`` and each grasp's
        ``input_T_grasp`` and ``input_T_pregrasp`` (hand poses in that frame) are written
        too, for a robot that works in it.
    scale : float, optional
        The factor the cloud file's coordinates were multiplied by (``--scale``; 0.001 for
        millimetres), written as ``scale``: a cloud checked against the list is read at it.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        ``scale`` is not a positive number.
    OSError
        ``path`` cannot be written.
    """
    if scale is not None and not is_positive(scale):
        raise ValueError(f"scale must be a positive number (0.001 for millimetres), got "
                         f"{scale!r}")
    path = Path(path)
    data: dict[str, Any] = {
        "graspkb": FORMAT, "version": VERSION, "cloud": cloud, "task": query.task,
        "hand": query.hand,
        "world_T_object": np.asarray(query.model.input_T_object, dtype=float).tolist(),
        "object": _object_dict(query),
        "grasps": [c.to_dict() for c in query.candidates],
        "timings": query.timings,
    }
    if cloud is not None and Path(cloud).is_file():
        data["cloud"] = document_name(cloud, path)  # found from the list's folder
        data["cloud_sha256"] = file_sha256(cloud)
        data["cloud_points"] = len(query.model.points)
    if scale is not None:
        data["scale"] = float(scale)
    if explain:
        data["discarded"] = [c.to_dict() for c in query.discarded]
    if input_T_world is not None:
        in_T_w = check_transform(input_T_world, "input_T_world")
        in_T_obj = in_T_w @ np.asarray(query.model.input_T_object, dtype=float)
        data["input_T_world"] = in_T_w.tolist()
        for entry, c in zip(data["grasps"], query.candidates, strict=True):
            entry["input_T_grasp"] = (in_T_obj @ c.object_T_grasp).tolist()
            entry["input_T_pregrasp"] = (in_T_obj @ c.object_T_pregrasp).tolist()
    with atomic_write(path, "w", encoding="utf-8") as fh:  # the old list stays on an error
        json.dump(data, fh, indent=1)
    return path
