"""The execution-result document: what was tried and how it went (issue 7).

Everything that writes or reads an execution result lives here: :class:`Attempt` (one
outcome, and its ``attempts`` entry), :func:`result_json` (the document ``graspkb
execute --json`` writes, input of ``graspkb feedback`` and ``graspkb replay``) and the
stored decomposition (:func:`model_to_dict`, :func:`model_from_grasp_list`), which a grasp
list's ``object`` and a result's ``model`` share.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.synthesis.sim.spec import GraspSpec, check_pose

__all__ = ["SQ_KEYS", "Attempt", "ClosedHand", "model_from_grasp_list", "model_to_dict",
           "result_json"]


@dataclass(frozen=True, eq=False)
class ClosedHand:
    """The hand as it closed on the object: what a robot is sent to repeat the attempt.

    Attributes
    ----------
    object_T_wrist : ndarray, shape (4, 4)
        The wrist pose measured when the lift began (when nothing was touched: at the end
        of the closing), in the grasps' object frame as the object was placed (m).
    joints : dict of str to float
        The finger joints then, by joint name (rad).
    """

    object_T_wrist: NDArray[np.float64]
    joints: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        """``{"object_T_wrist": 4x4 list, "joints": {name: rad}}`` (joints to 1e-6 rad)."""
        return {"object_T_wrist": self.object_T_wrist.tolist(),
                "joints": {k: round(float(v), 6) for k, v in self.joints.items()}}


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
        Criterion A: object lifted >= ``SIM_SUCCESS_LIFT`` and touched by >=
        ``SIM_SUCCESS_MIN_FINGERS`` fingers at the end of the hold.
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
    closed : ClosedHand or None
        The wrist pose and finger joints measured once the hand closed (``"closed"`` in
        :meth:`to_dict`).
    success_b : bool
        Criterion B (tried once A passed): the object moved less than
        ``SIM_DISTURBANCE_MAX_MOVE`` in the hand under its weight along each of +x, -x,
        +y, -y, +z, -z.
    failure : str or None
        The failing phase (:data:`synthesis.sim.attempt.FAILURES`; criterion B's names
        its direction, ``"failed the disturbance along -z"``); None when A and B passed.
    disturbance : dict of str to float or None
        Criterion B's pushes: direction -> largest displacement in the hand (m); None when
        A failed (B was not tried).
    conditions : dict or None
        What was simulated and how it was judged: the object, its mass (kg, over all its
        links) and where it and the inertia come from, the friction coefficients
        (:meth:`SimObject.physics <synthesis.sim.objects.SimObject.physics>`);
        :func:`result_json` writes it once, as ``"simulation"``.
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
    closed: ClosedHand | None = field(default=None, repr=False, compare=False)
    success_b: bool = False
    failure: str | None = None
    disturbance: dict[str, float] | None = None
    conditions: dict[str, Any] | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the ``attempts`` entries of the execution-result file), with
        the executed grasp's ``object_T_pregrasp``, ``object_T_grasp``, ``aperture`` and
        ``depth`` when :attr:`spec` is known (:meth:`GraspSpec.from_any` reads it back)."""
        d = asdict(replace(self, spec=None, closed=None, conditions=None))
        del d["spec"], d["closed"], d["conditions"]
        for k in ("lift_height", "grip_strength", "slip", "wall_time", "sim_time"):
            d[k] = round(float(d[k]), 5)
        d["contacts"] = {f: round(float(v), 4) for f, v in self.contacts.items()}
        for k in ("features", "lift_contacts", "failure", "disturbance"):
            if d[k] is None:
                del d[k]
        if self.disturbance is not None:
            d["disturbance"] = {k: round(float(v), 5) for k, v in self.disturbance.items()}
        if self.lift_contacts is not None:
            d["lift_contacts"] = {f: round(float(v), 4) for f, v in self.lift_contacts.items()}
        if self.spec is not None:
            d["object_T_pregrasp"] = self.spec.object_T_pregrasp.tolist()
            d["object_T_grasp"] = self.spec.object_T_grasp.tolist()
            d["aperture"] = float(self.spec.aperture)
            if self.spec.depth is not None:
                d["depth"] = float(self.spec.depth)
        if self.closed is not None:
            d["closed"] = self.closed.to_dict()
        return d


def result_json(attempts: Sequence[Attempt], *, task: str | None = None,
                obj: str | None = None, grasps_file: str | None = None,
                hand: str | None = None, world_T_object: ArrayLike | None = None,
                model: Any = None, seed: int | None = None,
                grasps_sha256: str | None = None, object_sha256: str | None = None,
                object_points: int | None = None, scale: float | None = None
                ) -> dict[str, Any]:
    """The execution-result document (input of ``graspkb feedback`` and ``graspkb replay``).

    Keyword-only fields, each optional and each a key of the document (its many
    parameters are that document's fields, not options): ``hand`` is the hand that
    executed; each attempt carries the poses it executed (:meth:`Attempt.to_dict`), and
    ``world_T_object`` (the grasps' object frame in the world, (4, 4), m), ``model`` (the
    decomposition's superquadrics, :func:`model_to_dict`) and ``seed`` (a bundled object's
    instance) are what ``graspkb replay`` needs to run them again without the grasp list;
    ``grasps_sha256`` is the grasp list file's hash. For a cloud file ``obj``,
    ``object_sha256`` (its hash), ``object_points`` (its finite points) and ``scale`` (the
    factor its coordinates were read at) let replay tell that the file is still the cloud
    ``model`` was decomposed from (:func:`~synthesis.sim.objects.check_cloud_matches`).
    ``"simulation"`` states what was simulated and how it was judged (the attempts'
    :attr:`Attempt.conditions`).

    Parameters
    ----------
    attempts : sequence of Attempt
        The executed attempts, in order.
    task : str, optional
        The task the grasps were ranked for (``"pick_lift"``).
    obj : str, optional
        The object executed on (a bundled name or a file).
    grasps_file : str, optional
        The grasp list file the grasps came from.
    hand : str, optional
        ``"right"`` or ``"left"``.
    world_T_object : array_like, shape (4, 4), optional
        The grasps' object frame (metres, world frame).
    model : ObjectModel, optional
        The decomposition whose superquadrics the body was built from.
    seed : int, optional
        A bundled object's instance seed.
    grasps_sha256, object_sha256 : str, optional
        The SHA-256 (hex) of the grasp list file and of the cloud file.
    object_points : int, optional
        The cloud file's number of finite points.
    scale : float, optional
        The factor the cloud's coordinates were read at (0.001 for millimetres).

    Returns
    -------
    dict of str to Any
        The JSON-ready document (``"graspkb": "execution-result"``).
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
        "success_b": any(a.success_b for a in attempts),
        "attempts": [a.to_dict() for a in attempts],
    }
    for key, value in (("grasps_sha256", grasps_sha256), ("object_sha256", object_sha256),
                       ("object_points", object_points), ("scale", scale)):
        if value is not None:
            doc[key] = value
    conditions = next((a.conditions for a in attempts if a.conditions is not None), None)
    if conditions is not None:
        doc["simulation"] = conditions
    if seed is not None:
        doc["seed"] = int(seed)
    if world_T_object is not None:
        doc["world_T_object"] = check_pose(world_T_object, "world_T_object").tolist()
    if model is not None:
        doc["model"] = model_to_dict(model)
    return doc


# ----------------------------------------------------------------------------- stored model


@dataclass(frozen=True)
class _StoredPart:
    region: str
    superquadric: Any


@dataclass(frozen=True)
class _StoredModel:
    """The parts of a grasp-list JSON's ``object`` entry, enough to build a body."""

    parts: tuple[_StoredPart, ...]
    input_T_object: NDArray[np.float64]


SQ_KEYS = ("a1", "a2", "a3", "e1", "e2", "px", "py", "pz", "phi", "theta", "psi")


def model_from_grasp_list(data: Mapping[str, Any], where: str = '"object"') -> Any:
    """The decomposition stored in a grasp-list document (``object.parts`` superquadrics).

    Returns an object with ``.parts`` (``.region``, ``.superquadric``) and
    ``.input_T_object`` that :func:`~synthesis.sim.objects.object_from_model` and
    :func:`~synthesis.sim.runner.execute` accept, or None when the document holds no
    fitted superquadric. A superquadric's ``rotation`` matrix, when stored, is used as is
    (its Euler angles round-trip only to ~1e-16, and the simulation's contacts follow such
    differences). ``object`` is checked by :func:`synthesis.formats.grasp_list.object_parts`;
    ``where`` names it in the errors (an execution result's ``"model"``).

    Parameters
    ----------
    data : mapping of str to Any
        The grasp-list (or execution-result) document, its ``object`` (or ``model``) and
        ``world_T_object`` ((4, 4), metres, world frame).
    where : str, optional
        The key that names the stored model in the messages.

    Returns
    -------
    object or None
        The stored decomposition (superquadrics in metres, object frame), or None.

    Raises
    ------
    ValueError
        A malformed ``object`` or superquadric, naming ``where`` and the part.
    """
    from graspkb.synthesis.formats.grasp_list import object_parts

    parts = []
    for part in object_parts(data.get("object"), where):
        sq = part.get("superquadric")
        if not sq:
            continue
        try:
            superquadric = _superquadric(sq)
        except (KeyError, TypeError, ValueError, OverflowError) as exc:
            raise ValueError(f"{where}: part {part['region']!r} has a malformed "
                             f"superquadric ({exc})") from None
        parts.append(_StoredPart(part["region"], superquadric))
    if not parts:
        return None
    return _StoredModel(tuple(parts), check_pose(data["world_T_object"], "world_T_object"))


def _superquadric(sq: Mapping[str, Any]) -> Any:
    from graspkb.decomposition import Superquadric

    values = [sq[k] for k in SQ_KEYS]
    bad = [k for k, v in zip(SQ_KEYS, values, strict=True)
           if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v)]
    if bad:  # a NaN size or centre would pass as a body nobody can grasp
        raise ValueError(f"{', '.join(bad)} must be finite numbers")
    params = Superquadric.from_params([float(v) for v in values])
    if sq.get("rotation") is None:
        return params
    return replace(params, rotation=np.asarray(sq["rotation"], dtype=np.float64))


def model_to_dict(model: Any) -> dict[str, Any]:
    """The ``{"parts": [{"region", "superquadric"}]}`` of a decomposition's fitted parts,
    the form :func:`model_from_grasp_list` reads back exactly (an execution result keeps
    it).

    Parameters
    ----------
    model : ObjectModel
        The decomposition (its parts' superquadrics, metres, object frame).

    Returns
    -------
    dict of str to Any
        ``{"parts": [...]}``, JSON-ready.
    """
    parts = []
    for part in model.parts:
        if part.superquadric is None:
            continue
        sq = part.superquadric.to_dict()  # its rotation matrix too, read back as is
        parts.append({"region": part.region,
                      "superquadric": {k: sq[k] for k in (*SQ_KEYS, "rotation")}})
    return {"parts": parts}
