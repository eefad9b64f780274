"""From a point cloud to a ranked grasp list (core paper Algorithm 4, Section 5.2).

Algorithm 4, step by step, as :func:`synthesize_query` runs it:

1. ``segment`` + 2. ``getShapeSQ`` — :func:`decomposition.decompose` splits the cloud into
   parts and fits a superquadric to each (the 15 numbers per part of Section 5.1).
3. ``getGraspList`` — inference on the knowledge base:
   the graspable-part posterior (Eq. 23 from the pair table; with a task, Eq. 28 with the
   Eq. 23 posterior as its prior, as :meth:`kb.KnowledgeBase.infer`), the grasp-type
   posterior of each part's primitive (Eq. 30, prior ``P(G | task)`` or uniform, the prior
   the paper names), and the object identity (Eq. 32): when the parts match a known object
   with posterior >= :data:`kb.constants.OBJECT_IDENTITY_MIN_POSTERIOR`, it is reported and
   its own task table is used (Eq. 28, Section 4.4.1).
4. ``genGraspPose`` — top and side hand poses per part (:func:`synthesis.poses.grasp_poses`,
   Eqs. 33-35), the feasibility rules of Section 6.1 (:mod:`synthesis.feasibility`), and the
   score of :mod:`synthesis.ranking` with the rank pool.

Poses are of the hand frame of ``DESIGN.md`` in the object frame of the
:class:`decomposition.ObjectModel`; ``world_T_object`` (= ``ObjectModel.input_T_object``)
maps them to the world.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.kb.vocabulary import (
    APPROACHES,
    GRASP_IDS,
    GRASPS,
    REGIONS,
    check_hand,
    check_task,
    grasp,
)
from graspkb.synthesis import feasibility as feas
from graspkb.synthesis.alignment import align_candidates
from graspkb.synthesis.poses import check_transform, grasp_poses, quat_xyzw
from graspkb.synthesis.ranking import (
    aperture_fit_all,
    approach_term,
    lever_term,
    rank_pool_weights,
    read_json,
)

__all__ = [
    "GraspCandidate",
    "GraspQuery",
    "MIN_POINTS",
    "load_frame",
    "object_parts",
    "query_points",
    "read_grasp_list",
    "save_frame",
    "synthesize",
    "synthesize_query",
    "write_grasp_list",
]

log = logging.getLogger(__name__)

FORMAT = "grasp-list"
VERSION = 1
# Fewer points than this cannot be split into parts and fitted (11 superquadric parameters).
MIN_POINTS = 30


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
        """JSON-ready dict (DESIGN.md / common brief grasp-list entry)."""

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
        """Inverse of :meth:`to_dict` (validates the poses)."""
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


class _Lazy(Sequence):
    """A list built from ``items`` by ``make`` on first access."""

    def __init__(self, items: list, make: Any):
        self._items, self._make, self._list = items, make, None

    def _built(self) -> list:
        if self._list is None:
            self._list = [self._make(i) for i in self._items]
        return self._list

    def __getitem__(self, index: Any) -> Any:
        return self._built()[index]

    def __len__(self) -> int:
        return len(self._items)

    def __add__(self, other: Any) -> list:
        return self._built() + list(other)

    def __radd__(self, other: Any) -> list:
        return list(other) + self._built()

    def __repr__(self) -> str:
        return repr(self._built())


@dataclass(frozen=True)
class GraspQuery:
    """Everything one query produced.

    Attributes
    ----------
    model : decomposition.ObjectModel
    candidates : list of GraspCandidate
        Feasible, ranked (``top_k`` best when given).
    discarded : list of GraspCandidate
        Infeasible ones, best score first, each with its reason.
    part_posterior : dict
        region -> posterior of being the graspable part.
    grasp_posteriors : dict
        region -> {grasp id -> posterior}.
    object_posterior : dict
        known object -> posterior (empty when the KB knows no objects).
    identity : str or None
        The known object the parts match (posterior >= the threshold).
    task, hand : str or None, str
    timings : dict
        Stage -> seconds (``decompose`` and the decomposition's own stages, ``inference``,
        ``poses``, ``total``).
    """

    model: Any
    candidates: list[GraspCandidate]
    discarded: Sequence[GraspCandidate]
    part_posterior: dict[str, float]
    grasp_posteriors: dict[str, dict[str, float]]
    object_posterior: dict[str, float]
    identity: str | None
    task: str | None
    hand: str
    timings: dict[str, float]

    @property
    def why_empty(self) -> str:
        """One line saying why no candidate is feasible (the most frequent reasons)."""
        if self.candidates:
            return ""
        counts: dict[str, int] = {}
        for c in self.discarded:
            key = (c.reason or "").split(" (")[0].split(" at the ")[0]
            counts[key] = counts.get(key, 0) + 1
        top = sorted(counts.items(), key=lambda kv: -kv[1])[:3]
        return "; ".join(f"{n} x {r}" for r, n in top) or "no candidates"


# ----------------------------------------------------------------------------- Algorithm 4


def query_points(points: ArrayLike) -> NDArray[np.float64]:
    """The finite points of an object cloud a query can use, or a one-line ValueError.

    (n, 3) metres; at least :data:`MIN_POINTS` finite points; at most
    :data:`~kb.constants.UNIT_WARNING_EXTENT` wide (a wider cloud is in millimetres or holds
    a whole scene: every candidate would be discarded, a silent empty answer). A cloud that
    still holds its table, or lies far above or below the table top z = 0 (another frame),
    is warned of (:func:`decomposition.io.check_table_frame`; its grasps are computed, in
    the frame given).
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got {pts.shape}")
    finite = np.isfinite(pts).all(axis=1)
    if int(finite.sum()) < MIN_POINTS:
        raise ValueError(f"cloud has {int(finite.sum())} finite points; a query needs at "
                         f"least {MIN_POINTS} (is the file empty or the crop too tight?)")
    from graspkb.decomposition.io import check_metres, check_table_frame

    pts = pts[finite]
    check_metres(pts)  # load_cloud only warns
    check_table_frame(pts)
    return pts


def _as_model(points_or_model: Any, method: str, random_state: int) -> Any:
    if hasattr(points_or_model, "parts") and hasattr(points_or_model, "input_T_object"):
        return points_or_model
    from graspkb.decomposition import decompose

    return decompose(query_points(points_or_model), method=method, random_state=random_state)


def _identity(kb: Any, primitives: list[str], regions: list[str]) -> tuple[dict, str | None]:
    from graspkb.kb.store import KnowledgeBaseError

    try:
        post = kb.object_posterior(primitives, regions)
    except KnowledgeBaseError as exc:  # a KB without object tables: no identity
        log.info("no object identity: %s", exc)
        return {}, None
    if not post:
        return {}, None
    name, p = max(post.items(), key=lambda kv: kv[1])
    return post, (name if p >= C.OBJECT_IDENTITY_MIN_POSTERIOR else None)


def synthesize_query(
    points_or_model: Any,
    kb: Any,
    task: str | None = None,
    hand: str = "right",
    top_k: int | None = None,
    method: str = "major-axis",
    *,
    view: ArrayLike = C.ROBOT_VIEW_DIRECTION,
    random_state: int = 0,
) -> GraspQuery:
    """Run Algorithm 4 and return the ranked candidates with everything behind them.

    Parameters
    ----------
    points_or_model : ndarray, shape (n, 3), or decomposition.ObjectModel
        The object's cloud in the world frame (m, z up, table z = 0), or its decomposition.
    kb : kb.KnowledgeBase, path or None
        The knowledge base; a path or None (the bundled default one) is opened for this
        query.
    task : str, optional
        ``pick_place``, ``pick_lift`` or ``pick_pour``.
    hand : {"right", "left"}
    top_k : int, optional
        Keep the ``top_k`` best feasible candidates.
    method : {"major-axis", "gmm"}
        Segmentation method.
    view : array_like, shape (3,)
        The robot's viewing direction in the world (it stands on the -view side).
    random_state : int
        Seed of the decomposition.

    Raises
    ------
    ValueError
        A bad cloud (too few points, or metres wide: millimetres or a whole scene),
        nothing fittable, an unknown task or hand, a KB without the tables the query needs.
    FileNotFoundError
        A KB path that does not exist.
    """
    if kb is None or isinstance(kb, (str, os.PathLike)):
        from graspkb.kb import KnowledgeBase

        with KnowledgeBase.open(kb) as opened:  # a missing path: its one-line error
            return synthesize_query(points_or_model, opened, task, hand, top_k, method,
                                    view=view, random_state=random_state)
    t0 = time.perf_counter()
    if task is not None:
        task = check_task(task)
    check_hand(hand)
    if top_k is not None and int(top_k) < 1:
        raise ValueError(f"top_k must be a positive number of grasps, got {top_k}")
    timings: dict[str, float] = {}

    # 1-2. segment + getShapeSQ
    model = _as_model(points_or_model, method, random_state)
    t1 = time.perf_counter()
    timings["decompose"] = t1 - t0
    for stage, sec in getattr(model, "timings", {}).items():
        timings[f"decompose.{stage}"] = float(sec)
    fitted = [p for p in model.parts if p.fitted and p.superquadric is not None]
    if not fitted:
        why = "; ".join(f"{p.region}: {p.reason}" for p in model.parts) or "no parts"
        raise ValueError(f"the cloud decomposes into nothing fittable ({why})")
    primitives = [p.primitive for p in fitted]
    regions = [p.region for p in fitted]

    # 3. getGraspList
    objects, identity = _identity(kb, primitives, regions)
    if len(fitted) == 1:
        part_post = {regions[0]: 1.0}
    else:
        part_post = kb.part_posterior(primitives, regions, bool(model.vertical))  # Eq. 23
        if task is not None:  # Eq. 28, the pair posterior as its prior (as KnowledgeBase.infer)
            part_post = kb.part_posterior_task(primitives, regions, task, identity,
                                               prior=[part_post[r] for r in regions])
    grasp_post = {p.region: kb.grasp_posterior(p.primitive, task=task) for p in fitted}  # Eq. 30
    t2 = time.perf_counter()
    timings["inference"] = t2 - t1

    # 4. genGraspPose + feasibility + ranking
    T_io = check_transform(model.input_T_object, "input_T_object")
    up = T_io[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    view_obj = T_io[:3, :3].T @ np.asarray(view, dtype=np.float64)
    approach_weight = {a: approach_term(a, task) for a in ("top", "side")}
    names = {g.id: g.name for g in GRASPS}
    order = {r: i for i, r in enumerate(regions)}
    # Ties: the hand's side before the front (Section 5.2.1 names "the right side of the
    # object or its frontal side" in that order).
    variant_order = {None: 0, hand: 1, "front": 2}
    # (sort key, context index, grasp index, reason), a context per pose of a part; the
    # reason is a rule's message, True for the aperture rule (worded when the candidate is
    # built) or False for a feasible candidate
    records: list[tuple[tuple, int, int, str | bool]] = []
    contexts: list[tuple] = []
    # the object's centroid from its parts (superquadric volumes, uniform density): the
    # weight's lever about a grasp (ranking.lever_term)
    volumes = np.array([float(p.superquadric.volume) for p in fitted])
    centres = np.array([np.asarray(p.superquadric.translation, dtype=np.float64)
                        for p in fitted])
    centroid = volumes @ centres / max(float(volumes.sum()), 1e-12)
    length = float(model.segmentation.length)
    trials = _rank_pool_trials(kb)
    kernel_cache: dict = {}
    # the counted rank pool: this hand's outcomes, the other hand's at RANK_POOL_OTHER_HAND
    # (as its trials count in the kernel sums)
    outcomes = _hand_outcomes(kb, task, hand)
    grasp_rows = {r: np.array([float(post[g]) for g in GRASP_IDS])
                  for r, post in grasp_post.items()}
    limits = np.array([feas.aperture_limits(g, hand) for g in GRASP_IDS])
    lo_ap, hi_ap = limits[:, 0], limits[:, 1]
    side_only = [g in C.SIDE_ONLY_GRASPS for g in GRASP_IDS]
    for part in fitted:
        sq = part.superquadric
        obstacles = [(o.region, o.superquadric) for o in fitted if o is not part]
        p_part = float(part_post[part.region])
        half_height = float(sq.scale[int(np.argmax(np.abs(sq.rotation.T @ up)))])
        offset = np.asarray(sq.translation, dtype=np.float64) - centroid
        lever_distance = float(np.linalg.norm(offset - (offset @ up) * up))
        lever = lever_term(lever_distance)
        height = float(T_io[2, :3] @ np.asarray(sq.translation, dtype=np.float64) + T_io[2, 3])
        reach_reason = feas.check_reach("top", height + half_height, hand)  # the part's top
        placed = []
        for pose in grasp_poses(sq.rotation, sq.scale, sq.translation, hand=hand, up=up,
                                view=view_obj, eps=sq.eps):
            G, P, lift = pose.object_T_grasp, pose.object_T_pregrasp, 0.0
            if pose.approach == "side":  # Section 6.2: offset off the table
                lift = feas.table_lift(G, P, T_io, C.TABLE_LIFT_MAX_FRACTION * half_height)
                if lift:
                    G, P = G.copy(), P.copy()
                    G[:3, 3] += lift * up
                    P[:3, 3] += lift * up
                lift = lift or 0.0
            placed.append((pose, G, P, lift))
        pose_reasons = feas.check_poses([x[1] for x in placed], [x[2] for x in placed], T_io,
                                        obstacles)
        for (pose, G, P, lift), pose_reason in zip(placed, pose_reasons, strict=True):
            approach_reason = (feas.check_top_on_standing(pose.approach, part.region,
                                                          bool(model.vertical))
                               or (reach_reason if pose.approach == "top" else None))
            features = {"width": float(pose.width), "height": height,
                        "part_height": 2.0 * half_height, "length": length,
                        "lever": lever_distance}
            kernel_s, kernel_f = _kernel_counts(trials, features, part.primitive,
                                                pose.approach, task, kernel_cache, hand)
            counts = np.array([outcomes.get((part.primitive, g, pose.approach), (0.0, 0.0))
                               for g in GRASP_IDS], dtype=np.float64).reshape(-1, 2)
            fit = aperture_fit_all(pose.approach, pose.width)
            weight = rank_pool_weights(counts[:, 0] + kernel_s, counts[:, 1] + kernel_f)
            p_grasp = grasp_rows[part.region]
            a_w = approach_weight[pose.approach]
            # the product in the order of ranking.FACTORS (score() of each factors dict)
            totals = p_part * p_grasp * a_w * fit * lever * weight
            if not np.all(np.isfinite(totals) & (totals >= 0.0)):
                raise ValueError(f"a score factor of {part.region} is not a finite number "
                                 ">= 0")
            ctx = len(contexts)
            contexts.append((part, pose, P, G, lift, features, p_part, p_grasp, a_w, fit,
                             lever, weight))
            # the rules in check_candidate's order: 1, 2, 4-5, 3
            ap_ok = (lo_ap <= pose.width) & (pose.width <= hi_ap)
            rank_key = (order[part.region], pose.approach != "top",
                        variant_order.get(pose.variant, 3))
            for gi, gid in enumerate(GRASP_IDS):
                reason = (approach_reason
                          or (side_only[gi] and pose.approach == "top"
                              and feas.check_side_only(pose.approach, gid))
                          or pose_reason
                          or (not ap_ok[gi]))
                total = float(totals[gi])
                records.append(((reason is not False, -total, *rank_key, gid), ctx, gi,
                                reason))

    def candidate(record: tuple, rank: int | None) -> GraspCandidate:
        _, ctx, gi, reason = record
        part, pose, P, G, lift, features, p_part, p_grasp, a_w, fit, lever, weight = \
            contexts[ctx]
        gid = GRASP_IDS[gi]
        if reason is True:
            reason = feas.check_aperture(gid, pose.width, hand)
        elif reason is False:
            reason = None
        factors = {"part": p_part, "grasp": float(p_grasp[gi]), "approach": a_w,
                   "fit": float(fit[gi]), "lever": lever, "rank_pool": float(weight[gi])}
        return GraspCandidate(
            rank=rank, score=-record[0][1], grasp=gid, grasp_name=names[gid],
            part=part.region, primitive=part.primitive, approach=pose.approach,
            variant=pose.variant, object_T_pregrasp=P, object_T_grasp=G, factors=factors,
            aperture=pose.width, lift=lift, feasible=reason is None, reason=reason,
            features=features)

    records.sort(key=lambda r: r[0])
    n_feasible = sum(1 for r in records if not r[0][0])
    keep = n_feasible if top_k is None else min(n_feasible, int(top_k))
    ranked = align_candidates([candidate(r, i) for i, r in enumerate(records[:keep], start=1)],
                              model, hand)  # the listed poses are the aligned ones
    # the discarded are built when asked for (--explain, why_empty): most queries never do
    discarded = _Lazy(records[n_feasible:],
                      lambda r: align_candidates([candidate(r, None)], model, hand)[0])
    t3 = time.perf_counter()
    timings["poses"] = t3 - t2
    timings["total"] = t3 - t0
    return GraspQuery(model, ranked, discarded, dict(part_post), grasp_post, objects,
                      identity, task, hand, timings)


def _hand_outcomes(kb: Any, task: str | None, hand: str
                   ) -> dict[tuple[str, str, str], tuple[float, float]]:
    """The counted rank pool of one task for ``hand``: ``(primitive, grasp, approach) ->
    (successes, failures)``, the other hand's counts added at ``RANK_POOL_OTHER_HAND``."""
    other = "left" if hand == "right" else "right"
    out = {k: (float(s), float(f)) for k, (s, f) in kb.outcome_table(task, hand).items()}
    w = C.RANK_POOL_OTHER_HAND
    for k, (s, f) in kb.outcome_table(task, other).items():
        s0, f0 = out.get(k, (0.0, 0.0))
        out[k] = (s0 + w * s, f0 + w * f)
    return out


def _rank_pool_trials(kb: Any) -> dict[str, NDArray] | None:
    """The KB's executed trials, with the grasp index of each (None when it has none)."""
    get = getattr(kb, "rank_pool_trials", None)
    trials = get() if get is not None else None
    if trials is None or len(trials["success"]) == 0:
        return None
    index = {g: i for i, g in enumerate(GRASP_IDS)}
    return dict(trials, grasp_index=np.array([index[g] for g in trials["grasp"]], dtype=int))


def _kernel_counts(trials: dict[str, NDArray] | None, features: Mapping[str, float],
                   primitive: str, approach: str, task: str | None,
                   cache: dict | None = None, hand: str = "right") -> tuple[NDArray, NDArray]:
    """Kernel-weighted successes and failures (33,) per grasp type at one pose's context
    (rank pool, core Section 5.2.1; :func:`kb.inference.kernel_outcomes`). ``cache`` keeps
    the trial selection and weights of each (primitive, approach) within a query."""
    n = len(GRASP_IDS)
    if trials is None:
        return np.zeros(n), np.zeros(n)
    from graspkb.kb.inference import kernel_outcomes

    key = (primitive, approach)
    sel = None if cache is None else cache.get(key)
    if sel is None:
        same = trials["approach"] == approach
        w = np.where(trials["primitive"][same] == primitive, 1.0, C.RANK_POOL_OTHER_PRIMITIVE)
        w = w * np.where(trials["task"][same] == (task or ""), 1.0, C.RANK_POOL_OTHER_TASK)
        w = w * np.where(trials["hand"][same] == hand, 1.0, C.RANK_POOL_OTHER_HAND)
        sel = (trials["features"][same], trials["success"][same], w,
               trials["grasp_index"][same])
        if cache is not None:
            cache[key] = sel
    feats, success, w, gi = sel
    x = np.array([[features[f] for f in C.RANK_POOL_FEATURES]])
    s, f = kernel_outcomes(x, feats, success, C.RANK_POOL_LENGTH_SCALES, trial_weights=w,
                           groups=gi, n_groups=n)
    return s[0], f[0]


def synthesize(
    points_or_model: Any,
    kb: Any,
    task: str | None = None,
    hand: str = "right",
    top_k: int | None = None,
    method: str = "major-axis",
    *,
    explain: bool = False,
    view: ArrayLike = C.ROBOT_VIEW_DIRECTION,
    random_state: int = 0,
) -> list[GraspCandidate]:
    """Ranked grasp candidates for an object cloud (core Algorithm 4).

    See :func:`synthesize_query` for the parameters. Returns the feasible candidates, best
    first; with ``explain=True`` the discarded ones follow (``feasible=False``, ``rank``
    None, each with its ``reason``).
    """
    q = synthesize_query(points_or_model, kb, task, hand, top_k, method, view=view,
                         random_state=random_state)
    return q.candidates + (q.discarded if explain else [])


# ----------------------------------------------------------------------------- JSON


def _object_dict(q: GraspQuery) -> dict[str, Any]:
    m = q.model
    parts = [p.to_dict() for p in m.parts]
    return {"method": getattr(m, "method", None), "frame": getattr(m, "frame", None),
            "vertical": bool(m.vertical), "parts": parts,
            "part_posterior": q.part_posterior,
            "identity": q.identity, "object_posterior": q.object_posterior}


def write_grasp_list(
    path: str | Path, query: GraspQuery, cloud: str | None = None, explain: bool = False,
    input_T_world: ArrayLike | None = None, *, scale: float | None = None,
) -> Path:
    """Write the JSON of a query (common brief, "Grasp candidates").

    Parameters
    ----------
    path : str or Path
        Output file.
    query : GraspQuery
        From :func:`synthesize_query`.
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
    """
    if scale is not None and not _is_positive(scale):
        raise ValueError(f"scale must be a positive number (0.001 for millimetres), got "
                         f"{scale!r}")
    data: dict[str, Any] = {
        "graspkb": FORMAT, "version": VERSION, "cloud": cloud, "task": query.task,
        "hand": query.hand,
        "world_T_object": np.asarray(query.model.input_T_object, dtype=float).tolist(),
        "object": _object_dict(query),
        "grasps": [c.to_dict() for c in query.candidates],
        "timings": query.timings,
    }
    if cloud is not None and Path(cloud).is_file():
        from graspkb.learning.logs import file_sha256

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
    path = Path(path)
    path.write_text(json.dumps(data, indent=1))
    return path


def read_grasp_list(path: str | Path) -> dict[str, Any]:
    """Read a grasp-list JSON, or a one-line error naming the file and the field.

    Returns
    -------
    dict
        The file's keys, with ``world_T_object`` a (4, 4) array and ``grasps`` (and
        ``discarded`` when present) lists of :class:`GraspCandidate`; ``object`` is
        checked by :func:`object_parts`, and ``cloud_sha256``, ``cloud_points`` and
        ``scale`` (lists written before them lack them) are checked when present.
    """
    path = Path(path)
    data = read_json(path)
    if not isinstance(data, dict) or data.get("graspkb") != FORMAT:
        raise ValueError(f"{path} is not a graspkb grasp list (expected \"graspkb\": "
                         f"\"{FORMAT}\")")
    if data.get("version") != VERSION:
        raise ValueError(f"{path}: grasp-list version {data.get('version')!r} is not "
                         f"supported (expected {VERSION})")
    for key, what in (("world_T_object", "the object frame's pose in the world, 4 x 4"),
                      ("grasps", "the ranked grasps, a list")):
        if key not in data:
            raise ValueError(f"{path} lacks \"{key}\" ({what}); write the list with "
                             "graspkb query --json")
    try:
        data["world_T_object"] = check_transform(data["world_T_object"], "world_T_object")
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: {exc}") from None
    for key, check in (("hand", check_hand), ("task", check_task)):
        if data.get(key) is not None:
            try:
                check(data[key])
            except ValueError as exc:
                raise ValueError(f"{path}: \"{key}\": {exc}") from None
    _check_cloud_fields(data, path)
    regions = _object_regions(data, path)
    data["grasps"] = _grasp_entries(data["grasps"], "grasps", regions, path)
    if "discarded" in data:
        data["discarded"] = _grasp_entries(data["discarded"], "discarded", regions, path)
    return data


_VARIANTS = (None, "right", "left", "front", "back")


def _is_count(value: Any) -> bool:
    """A JSON integer >= 0 (``true`` is no count, though Python's bool is an int)."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _is_positive(value: Any) -> bool:
    """A finite JSON number > 0 (not a bool)."""
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and 0 < value < float("inf"))


def object_parts(obj: Any, where: str = '"object"') -> list[Mapping[str, Any]]:
    """The parts of a grasp list's ``object`` (or an execution result's ``model``), or a
    one-line ValueError naming ``where`` and the field.

    The one check of that document, for every reader: :func:`read_grasp_list` (the
    regions its grasps may name), ``graspkb execute`` (the point count) and
    :func:`synthesis.execution.model_from_grasp_list` (the superquadrics). ``obj`` None, or
    without ``parts``, holds no parts; otherwise ``obj`` is a JSON object whose ``parts``
    is a list of objects, each with a ``region`` of :data:`kb.vocabulary.REGIONS`,
    ``points`` (when given) an integer >= 0 and ``superquadric`` (when given) an object.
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
        if n is not None and not _is_count(n):
            raise ValueError(f"{at} ({part['region']}): \"points\" must be an integer >= 0, "
                             f"got {n!r:.60}")
        sq = part.get("superquadric")
        if sq is not None and not isinstance(sq, Mapping):
            raise ValueError(f"{at} ({part['region']}): \"superquadric\" must be an object "
                             f"of a1 ... psi, got {sq!r:.60}")
    return parts


def _object_regions(data: Mapping[str, Any], path: Path) -> tuple[str, ...]:
    """The regions of the list's object parts (every region when it lists none)."""
    parts = object_parts(data.get("object"), f'{path}: "object"')
    return tuple(p["region"] for p in parts) if parts else REGIONS


def _check_cloud_fields(data: Mapping[str, Any], path: Path) -> None:
    """``cloud`` a string, ``cloud_sha256`` 64 hex digits, ``cloud_points`` an integer >= 0
    and ``scale`` a positive number, each when present."""
    cloud = data.get("cloud")
    if cloud is not None and not isinstance(cloud, str):
        raise ValueError(f"{path}: \"cloud\" must be the cloud's file name, got {cloud!r:.60}")
    digest = data.get("cloud_sha256")
    if digest is not None and not (isinstance(digest, str) and len(digest) == 64
                                   and all(c in "0123456789abcdef" for c in digest)):
        raise ValueError(f"{path}: \"cloud_sha256\" must be 64 hex digits (the cloud file's "
                         f"SHA-256), got {digest!r:.60}; remove it or query again")
    n = data.get("cloud_points")
    if n is not None and not _is_count(n):
        raise ValueError(f"{path}: \"cloud_points\" must be an integer >= 0, got {n!r:.60}")
    scale = data.get("scale")
    if scale is not None and not _is_positive(scale):
        raise ValueError(f"{path}: \"scale\" must be a positive number (0.001 for "
                         f"millimetres), got {scale!r:.60}")


def _grasp_entries(entries: Any, key: str, regions: Sequence[str], path: Path
                   ) -> list[GraspCandidate]:
    """:class:`GraspCandidate` of each entry, its approach, variant and part checked."""
    if not isinstance(entries, list):
        raise ValueError(f"{path}: \"{key}\" must be a list of grasps, got "
                         f"{type(entries).__name__}")
    out = []
    for i, entry in enumerate(entries):
        where = f"{path}: {key}[{i}]"
        if not isinstance(entry, Mapping):
            raise ValueError(f"{where} must be an object, got {entry!r}")
        where += f" (rank {entry.get('rank')})" if entry.get("rank") is not None else ""
        checks = (("approach", APPROACHES), ("variant", _VARIANTS), ("part", regions))
        for field_name, valid in checks:
            if entry.get(field_name) not in valid:
                shown = ", ".join("null" if v is None else v for v in valid)
                raise ValueError(f"{where}: \"{field_name}\" must be one of {shown}, got "
                                 f"{entry.get(field_name)!r}")
        try:
            out.append(GraspCandidate.from_dict(entry))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}: {exc}") from None
    return out


FRAME_FORMAT = "frame"
FRAME_VERSION = 1


def save_frame(path: str | Path, world_T_input: ArrayLike, plane: ArrayLike | None = None,
               cloud: str | None = None) -> Path:
    """Write the ``world_T_input`` of ``graspkb clean --level --transform`` as JSON:
    ``{"graspkb": "frame", "version": 1, "cloud", "world_T_input", "plane"}``."""
    T = check_transform(world_T_input, "world_T_input")
    doc = {"graspkb": FRAME_FORMAT, "version": FRAME_VERSION, "cloud": cloud,
           "world_T_input": T.tolist(),
           "plane": None if plane is None else [float(v) for v in np.ravel(plane)]}
    path = Path(path)
    path.write_text(json.dumps(doc, indent=2) + "\n")
    return path


def load_frame(path: str | Path) -> NDArray[np.float64]:
    """The ``world_T_input`` (4, 4) of a frame file of :func:`save_frame`, or a one-line
    error naming what is wrong."""
    path = Path(path)
    doc = read_json(path)
    if not isinstance(doc, dict) or doc.get("graspkb") != FRAME_FORMAT:
        raise ValueError(f"{path} is not a graspkb frame file (expected \"graspkb\": "
                         f"\"{FRAME_FORMAT}\"; write one with graspkb clean --level "
                         "--transform)")
    if doc.get("version") != FRAME_VERSION:
        raise ValueError(f"{path}: frame-file version {doc.get('version')!r} is not "
                         f"supported (expected {FRAME_VERSION})")
    return check_transform(doc.get("world_T_input"), f"{path}: world_T_input")
