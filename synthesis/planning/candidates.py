"""Step 4 of Algorithm 4 (``genGraspPose``): every hand pose of every part, judged by the
feasibility rules and scored for every grasp type (core paper Sections 5.2.1, 6.1-6.2).

A :class:`Scene` holds what every pose of one query shares (frames, posteriors, the rank
pool); :func:`score_part` gives a :class:`PoseScore` per hand pose of a part (the 33 grasp
types' factors and the rules' verdicts, :func:`synthesis.feasibility.judge_grasps`); and
:func:`candidate` turns one grasp type at one pose into a
:class:`~synthesis.formats.grasp_list.GraspCandidate`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.kb.rotations import check_transform
from graspkb.kb.vocabulary import GRASP_IDS, GRASPS
from graspkb.synthesis import feasibility as feas
from graspkb.synthesis.formats.grasp_list import GraspCandidate
from graspkb.synthesis.planning.rank_pool import hand_outcomes, kernel_counts, rank_pool_trials
from graspkb.synthesis.poses import grasp_poses
from graspkb.synthesis.ranking import aperture_fit_all, approach_term, lever_term, rank_pool_weights

__all__ = ["Inference", "PoseScore", "Scene", "candidate", "score_part"]

_NAMES = {g.id: g.name for g in GRASPS}


@dataclass(frozen=True)
class Inference:
    """Step 3 of Algorithm 4 (``getGraspList``): the knowledge base's posteriors.

    Attributes
    ----------
    part_posterior : dict
        region -> posterior of being the graspable part (Eq. 23, or Eq. 28 with a task).
    grasp_posteriors : dict
        region -> {grasp id -> posterior} (Eq. 30).
    object_posterior : dict
        known object -> posterior (Eq. 32; empty when the KB knows no objects).
    identity : str or None
        The known object the parts match.
    """

    part_posterior: dict[str, float]
    grasp_posteriors: dict[str, dict[str, float]]
    object_posterior: dict[str, float]
    identity: str | None


@dataclass
class Scene:
    """What every hand pose of one query shares.

    Attributes
    ----------
    input_T_object : ndarray, shape (4, 4)
        The object frame in the world (m).
    up, view : ndarray, shape (3,)
        The world's up and the robot's viewing direction, in the object frame.
    centroid : ndarray, shape (3,)
        The object's centroid from its parts' volumes (object frame, m): the weight's
        lever about a grasp (:func:`synthesis.ranking.lever_term`).
    length : float
        The object's length along its segmentation axis (m).
    vertical : bool
        The object stands.
    task, hand : str or None, str
    inference : Inference
    approach_weight : dict
        approach -> :func:`synthesis.ranking.approach_term`.
    grasp_rows : dict
        region -> the grasp posterior, shape (33,), in the order of ``GRASP_IDS``.
    trials, outcomes, kernel_cache
        The rank pool: executed trials (:func:`.rank_pool.rank_pool_trials`), the counted
        outcomes (:func:`.rank_pool.hand_outcomes`) and the kernel's per-query cache.
    """

    input_T_object: NDArray[np.float64]
    up: NDArray[np.float64]
    view: NDArray[np.float64]
    centroid: NDArray[np.float64]
    length: float
    vertical: bool
    task: str | None
    hand: str
    inference: Inference
    approach_weight: dict[str, float]
    grasp_rows: dict[str, NDArray[np.float64]]
    trials: dict[str, NDArray] | None
    outcomes: dict[tuple[str, str, str], tuple[float, float]]
    kernel_cache: dict = field(default_factory=dict)

    @classmethod
    def build(cls, model: Any, fitted: Sequence[Any], kb: Any, inference: Inference,
              task: str | None, hand: str, view: ArrayLike) -> Scene:
        """The scene of a query on ``model`` (its ``fitted`` parts).

        Parameters
        ----------
        model : decomposition.ObjectModel
            The decomposed object, with its ``input_T_object`` (4, 4), metres.
        fitted : sequence of decomposition.Part
            The parts with a superquadric (object frame, m).
        kb : kb.KnowledgeBase
            The open knowledge base (its rank pool).
        inference : Inference
            The query's posteriors.
        task : str or None
            ``pick_place``, ``pick_lift`` or ``pick_pour``.
        hand : {"right", "left"}
        view : array_like, shape (3,)
            The robot's viewing direction in the world (unit-free direction).

        Returns
        -------
        Scene

        Raises
        ------
        ValueError
            ``model.input_T_object`` is no rigid transform.
        """
        T_io = check_transform(model.input_T_object, "input_T_object")
        volumes = np.array([float(p.superquadric.volume) for p in fitted])
        centres = np.array([np.asarray(p.superquadric.translation, dtype=np.float64)
                            for p in fitted])
        # the counted rank pool: this hand's outcomes, the other hand's at
        # RANK_POOL_OTHER_HAND (as its trials count in the kernel sums)
        return cls(
            input_T_object=T_io,
            up=T_io[:3, :3].T @ np.array([0.0, 0.0, 1.0]),
            view=T_io[:3, :3].T @ np.asarray(view, dtype=np.float64),
            centroid=volumes @ centres / max(float(volumes.sum()), 1e-12),
            length=float(model.segmentation.length), vertical=bool(model.vertical),
            task=task, hand=hand, inference=inference,
            approach_weight={a: approach_term(a, task) for a in ("top", "side")},
            grasp_rows={r: np.array([float(post[g]) for g in GRASP_IDS])
                        for r, post in inference.grasp_posteriors.items()},
            trials=rank_pool_trials(kb), outcomes=hand_outcomes(kb, task, hand))


@dataclass(frozen=True)
class PoseScore:
    """One hand pose of one part, with what every grasp type at it shares.

    Attributes
    ----------
    part : decomposition.Part
    pose : synthesis.poses.HandPose
        The pose as :func:`synthesis.poses.grasp_poses` proposed it.
    object_T_pregrasp, object_T_grasp : ndarray, shape (4, 4)
        The poses in the object frame, raised off the table by ``lift`` (m).
    lift : float
    features : dict
        The rank pool's context (m): width, height, part_height, length, lever.
    p_part, approach_weight, lever : float
        The factors every grasp type at this pose shares.
    p_grasp, fit, rank_pool, totals : ndarray, shape (33,)
        Per grasp type: its posterior, aperture fit, rank-pool weight and the score.
    verdicts : synthesis.feasibility.GraspVerdicts
    """

    part: Any
    pose: Any
    object_T_pregrasp: NDArray[np.float64]
    object_T_grasp: NDArray[np.float64]
    lift: float
    features: dict[str, float]
    p_part: float
    p_grasp: NDArray[np.float64]
    approach_weight: float
    fit: NDArray[np.float64]
    lever: float
    rank_pool: NDArray[np.float64]
    totals: NDArray[np.float64]
    verdicts: feas.GraspVerdicts


@dataclass(frozen=True)
class _PartFrame:
    """What every pose of one part shares: its obstacles, height and lever."""

    obstacles: list[tuple[str, Any]]
    p_part: float
    half_height: float
    height: float          # the part's centre above the table (m)
    lever_distance: float  # horizontal distance of its centre to the object's centroid (m)


def _part_frame(scene: Scene, part: Any, fitted: Sequence[Any]) -> _PartFrame:
    sq = part.superquadric
    up, T_io = scene.up, scene.input_T_object
    half_height = float(sq.scale[int(np.argmax(np.abs(sq.rotation.T @ up)))])
    offset = np.asarray(sq.translation, dtype=np.float64) - scene.centroid
    return _PartFrame(
        obstacles=[(o.region, o.superquadric) for o in fitted if o is not part],
        p_part=float(scene.inference.part_posterior[part.region]), half_height=half_height,
        height=float(T_io[2, :3] @ np.asarray(sq.translation, dtype=np.float64) + T_io[2, 3]),
        lever_distance=float(np.linalg.norm(offset - (offset @ up) * up)))


def _placed_poses(scene: Scene, sq: Any, half_height: float, hand: str) -> list[tuple]:
    """The part's hand poses ``(pose, object_T_grasp, object_T_pregrasp, lift)``, a side
    pose raised off the table (core Section 6.2's offsets) by at most a fraction of the
    part's height."""
    placed = []
    for pose in grasp_poses(sq.rotation, sq.scale, sq.translation, hand=hand, up=scene.up,
                            view=scene.view, eps=sq.eps):
        G, P, lift = pose.object_T_grasp, pose.object_T_pregrasp, 0.0
        if pose.approach == "side":
            raised = feas.table_lift(G, P, scene.input_T_object,
                                     C.TABLE_LIFT_MAX_FRACTION * half_height)
            if raised:
                G, P = G.copy(), P.copy()
                G[:3, 3] += raised * scene.up
                P[:3, 3] += raised * scene.up
            lift = raised or 0.0
        placed.append((pose, G, P, lift))
    return placed


def score_part(scene: Scene, part: Any, fitted: Sequence[Any]) -> list[PoseScore]:
    """Every hand pose of ``part``, judged and scored for all 33 grasp types.

    Parameters
    ----------
    scene : Scene
    part : decomposition.Part
        One of ``fitted``, with its superquadric (object frame, m).
    fitted : sequence of decomposition.Part
        The query's fitted parts; the others are ``part``'s obstacles (rule 5).

    Returns
    -------
    list of PoseScore
        One per pose of :func:`synthesis.poses.grasp_poses`, in its order.

    Raises
    ------
    ValueError
        A score factor of a pose that is not a finite number >= 0, naming the part.
    """
    frame = _part_frame(scene, part, fitted)
    hand, T_io = scene.hand, scene.input_T_object
    placed = _placed_poses(scene, part.superquadric, frame.half_height, hand)
    pose_reasons = feas.check_poses([x[1] for x in placed], [x[2] for x in placed], T_io,
                                    frame.obstacles)
    lever = lever_term(frame.lever_distance)
    scores = []
    for (pose, G, P, lift), pose_reason in zip(placed, pose_reasons, strict=True):
        features = {"width": float(pose.width), "height": frame.height,
                    "part_height": 2.0 * frame.half_height, "length": scene.length,
                    "lever": frame.lever_distance}
        weight = _rank_pool_weight(scene, part.primitive, pose.approach, features)
        fit = aperture_fit_all(pose.approach, pose.width)
        p_grasp = scene.grasp_rows[part.region]
        a_w = scene.approach_weight[pose.approach]
        # the product in the order of ranking.FACTORS (score() of each factors dict)
        totals = frame.p_part * p_grasp * a_w * fit * lever * weight
        if not np.all(np.isfinite(totals) & (totals >= 0.0)):
            raise ValueError(f"a score factor of {part.region} is not a finite number >= 0")
        verdicts = feas.judge_grasps(
            approach=pose.approach, region=part.region, vertical=scene.vertical,
            width=pose.width, pose_reason=pose_reason, hand=hand,
            part_top=frame.height + frame.half_height)
        scores.append(PoseScore(part, pose, P, G, lift, features, frame.p_part, p_grasp,
                                a_w, fit, lever, weight, totals, verdicts))
    return scores


def _rank_pool_weight(scene: Scene, primitive: str, approach: str,
                      features: Mapping[str, float]) -> NDArray[np.float64]:
    """The rank-pool factor, shape (33,), of each grasp type at one pose: the counted
    outcomes of its context plus the kernel-weighted trials near ``features``."""
    kernel_s, kernel_f = kernel_counts(scene.trials, features, primitive, approach,
                                       scene.task, scene.kernel_cache, scene.hand)
    counts = np.array([scene.outcomes.get((primitive, g, approach), (0.0, 0.0))
                       for g in GRASP_IDS], dtype=np.float64).reshape(-1, 2)
    return rank_pool_weights(counts[:, 0] + kernel_s, counts[:, 1] + kernel_f)


def candidate(score: PoseScore, index: int, rank: int | None) -> GraspCandidate:
    """The candidate of one grasp type at one pose.

    Parameters
    ----------
    score : PoseScore
    index : int
        The grasp type, ``GRASP_IDS[index]``.
    rank : int or None
        1 = best; None for a discarded candidate (then with its first failing rule's
        reason, :meth:`synthesis.feasibility.GraspVerdicts.reason`).

    Returns
    -------
    GraspCandidate
        Its poses (4, 4) in the object frame (m), its factors and score.
    """
    gid = GRASP_IDS[index]
    pose = score.pose
    reason = score.verdicts.reason(index)
    factors = {"part": score.p_part, "grasp": float(score.p_grasp[index]),
               "approach": score.approach_weight, "fit": float(score.fit[index]),
               "lever": score.lever, "rank_pool": float(score.rank_pool[index])}
    return GraspCandidate(
        rank=rank, score=float(score.totals[index]), grasp=gid, grasp_name=_NAMES[gid],
        part=score.part.region, primitive=score.part.primitive, approach=pose.approach,
        variant=pose.variant, object_T_pregrasp=score.object_T_pregrasp,
        object_T_grasp=score.object_T_grasp, factors=factors, aperture=pose.width,
        lift=score.lift, feasible=reason is None, reason=reason, features=score.features)
