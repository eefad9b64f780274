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
   score of :mod:`synthesis.ranking` with the rank pool (:mod:`.candidates`).

Poses are of the hand frame of ``DESIGN.md`` in the object frame of the
:class:`decomposition.ObjectModel`; ``world_T_object`` (= ``ObjectModel.input_T_object``)
maps them to the world.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.kb.vocabulary import GRASP_IDS, check_hand, check_task
from graspkb.synthesis.alignment import align_candidates
from graspkb.synthesis.formats.grasp_list import GraspCandidate
from graspkb.synthesis.planning.candidates import (
    Inference,
    PoseScore,
    Scene,
    candidate,
    score_part,
)

__all__ = [
    "GraspQuery",
    "LazyList",
    "MIN_POINTS",
    "infer",
    "query_points",
    "rank",
    "synthesize",
    "synthesize_query",
]

log = logging.getLogger(__name__)

# Fewer points than this cannot be split into parts and fitted (11 superquadric parameters).
MIN_POINTS = 30


class LazyList(Sequence):
    """A list built from ``items`` by ``make`` on first access."""

    def __init__(self, items: list, make: Any):
        self._items, self._make = items, make
        self._list: list | None = None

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

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The object's cloud, metres, world frame (z up, table top z = 0).

    Returns
    -------
    ndarray, shape (m, 3), float64
        Its finite points (m <= n), metres, world frame.

    Raises
    ------
    ValueError
        Another shape, fewer than :data:`MIN_POINTS` finite points, or a cloud too wide
        to be in metres.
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

    Returns
    -------
    GraspQuery
        The ranked candidates (poses (4, 4), object frame, m), the discarded ones, the
        posteriors and the stages' timings (s).
    """
    if kb is None or isinstance(kb, (str, os.PathLike)):
        from graspkb.kb import KnowledgeBase

        with KnowledgeBase.open(kb) as opened:  # a missing path: its one-line error
            return synthesize_query(points_or_model, opened, task, hand, top_k, method,
                                    view=view, random_state=random_state)
    t0 = time.perf_counter()
    task = None if task is None else check_task(task)
    check_hand(hand)
    if top_k is not None and int(top_k) < 1:
        raise ValueError(f"top_k must be a positive number of grasps, got {top_k}")
    timings: dict[str, float] = {}
    model, fitted = _decomposed(points_or_model, method, random_state)  # 1-2.
    t1 = time.perf_counter()
    timings["decompose"] = t1 - t0
    for stage, sec in getattr(model, "timings", {}).items():
        timings[f"decompose.{stage}"] = float(sec)
    inference = infer(kb, model, fitted, task)  # 3.
    t2 = time.perf_counter()
    timings["inference"] = t2 - t1
    scene = Scene.build(model, fitted, kb, inference, task, hand, view)  # 4.
    scores = [s for part in fitted for s in score_part(scene, part, fitted)]
    ranked, discarded = rank(scores, [p.region for p in fitted], hand, top_k, model)
    t3 = time.perf_counter()
    timings["poses"] = t3 - t2
    timings["total"] = t3 - t0
    return GraspQuery(model, ranked, discarded, dict(inference.part_posterior),
                      inference.grasp_posteriors, inference.object_posterior,
                      inference.identity, task, hand, timings)


def _decomposed(points_or_model: Any, method: str, random_state: int
                ) -> tuple[Any, list[Any]]:
    """Steps 1-2 (``segment``, ``getShapeSQ``): the decomposition (given, or of the
    points) and its fitted parts, or a one-line error when nothing could be fitted."""
    if hasattr(points_or_model, "parts") and hasattr(points_or_model, "input_T_object"):
        model = points_or_model
    else:
        from graspkb.decomposition import decompose

        model = decompose(query_points(points_or_model), method=method,
                          random_state=random_state)
    fitted = [p for p in model.parts if p.fitted and p.superquadric is not None]
    if not fitted:
        why = "; ".join(f"{p.region}: {p.reason}" for p in model.parts) or "no parts"
        raise ValueError(f"the cloud decomposes into nothing fittable ({why})")
    return model, fitted


def infer(kb: Any, model: Any, fitted: Sequence[Any], task: str | None) -> Inference:
    """Step 3 (``getGraspList``): the part, grasp-type and object posteriors.

    The graspable-part posterior (Eq. 23 from the pair table; with a task Eq. 28, the
    Eq. 23 posterior as its prior, as :meth:`kb.KnowledgeBase.infer`), each part's
    grasp-type posterior (Eq. 30) and the object identity (Eq. 32).

    Parameters
    ----------
    kb : kb.KnowledgeBase
    model : decomposition.ObjectModel
    fitted : sequence of decomposition.Part
        The parts of ``model`` with a superquadric.
    task : str or None

    Returns
    -------
    Inference
    """
    primitives = [p.primitive for p in fitted]
    regions = [p.region for p in fitted]
    objects, identity = _identity(kb, primitives, regions)
    if len(fitted) == 1:
        part_post = {regions[0]: 1.0}
    else:
        part_post = kb.part_posterior(primitives, regions, bool(model.vertical))  # Eq. 23
        if task is not None:  # Eq. 28, the pair posterior as its prior
            part_post = kb.part_posterior_task(primitives, regions, task, identity,
                                               prior=[part_post[r] for r in regions])
    grasp_post = {p.region: kb.grasp_posterior(p.primitive, task=task) for p in fitted}
    return Inference(part_post, grasp_post, objects, identity)


def rank(scores: Sequence[PoseScore], regions: Sequence[str], hand: str,
         top_k: int | None, model: Any = None) -> tuple[list[GraspCandidate], LazyList]:
    """The feasible candidates of every grasp type at every pose, best first.

    The ``top_k`` best when given, and the discarded ones (built when asked for).

    Ties: the parts' order (``regions``), top before side, the hand's side before the
    front (Section 5.2.1 names "the right side of the object or its frontal side" in
    that order), then the grasp id.

    Parameters
    ----------
    scores : sequence of PoseScore
        Every pose of every part (:func:`.candidates.score_part`).
    regions : sequence of str
        The fitted parts' regions, in the model's order.
    hand : {"right", "left"}
    top_k : int or None
    model : ObjectModel, optional
        The decomposition: given, every candidate's poses are aligned on its part
        (:func:`graspkb.synthesis.alignment.align_candidates`), so that the listed pose is
        the one the simulation runs.

    Returns
    -------
    ranked : list of GraspCandidate
        Feasible, ranks 1, 2, ...
    discarded : LazyList of GraspCandidate
        Infeasible, best score first, each with its reason.
    """
    order = {r: i for i, r in enumerate(regions)}
    variant_order = {None: 0, hand: 1, "front": 2}
    records: list[tuple[tuple, int, int]] = []  # (sort key, pose score, grasp index)
    for si, s in enumerate(scores):
        tie = (order[s.part.region], s.pose.approach != "top",
               variant_order.get(s.pose.variant, 3))
        feasible, totals = s.verdicts.feasible.tolist(), s.totals.tolist()
        for gi, gid in enumerate(GRASP_IDS):
            records.append(((not feasible[gi], -totals[gi], *tie, gid), si, gi))
    records.sort(key=lambda r: r[0])
    n_feasible = sum(1 for r in records if not r[0][0])
    keep = n_feasible if top_k is None else min(n_feasible, int(top_k))
    ranked = [candidate(scores[si], gi, i)
              for i, (_, si, gi) in enumerate(records[:keep], start=1)]

    def build(r: tuple) -> Any:
        return candidate(scores[r[1]], r[2], None)

    if model is not None:  # the listed poses are the aligned ones (synthesis.alignment)
        ranked = align_candidates(ranked, model, hand)

        def build(r: tuple) -> Any:
            return align_candidates([candidate(scores[r[1]], r[2], None)], model, hand)[0]

    # the discarded are built when asked for (--explain, why_empty): most queries never do
    discarded = LazyList(records[n_feasible:], build)
    return ranked, discarded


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

    Parameters
    ----------
    points_or_model : ndarray, shape (n, 3), or decomposition.ObjectModel
        The object's cloud in the world frame (m, z up, table z = 0), or its decomposition.
    kb : kb.KnowledgeBase, path or None
        The knowledge base (None: the bundled default one).
    task : str, optional
        ``pick_place``, ``pick_lift`` or ``pick_pour``.
    hand : {"right", "left"}
    top_k : int, optional
        Keep the ``top_k`` best feasible candidates.
    method : {"major-axis", "gmm"}
        Segmentation method.
    explain : bool
        Append the discarded candidates.
    view : array_like, shape (3,)
        The robot's viewing direction in the world.
    random_state : int
        Seed of the decomposition.

    Returns
    -------
    list of GraspCandidate
        Poses (4, 4) in the object frame (m).

    Raises
    ------
    ValueError, FileNotFoundError
        As :func:`synthesize_query`.
    """
    q = synthesize_query(points_or_model, kb, task, hand, top_k, method, view=view,
                         random_state=random_state)
    return q.candidates + (list(q.discarded) if explain else [])
