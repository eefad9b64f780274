"""Feasibility rules for grasp candidates (core paper Section 6.1; multi paper Section 8.2).

Each rule is a small function that returns ``None`` when the candidate passes, or a
one-line reason when it fails; :class:`GraspVerdicts` orders them (1, 6, 2, 4, 5, 3) for the
planner and :func:`check_candidate`, which returns
the first reason. A discarded candidate keeps its reason (``graspkb query --explain``).

Rules:

1. **Top approach on a standing object** (core Section 6.1): "if the graspable part is the
   middle component of the object, then, top-grasp orientation is not allowed for that
   component if it is in a vertical position, and the same happens to the bottom part".
2. **Side-only grasp types** (core Section 5.2.1): "some grasps are limited to the side
   position, such as adducted thumb or medium wrap" (:data:`kb.constants.SIDE_ONLY_GRASPS`).
3. **Aperture** (core Section 6.1, "grasp configurations for the top and bottom parts of the
   object may be not proper, due to the size of the segmented part"): the part's width
   across the grasp must lie within what the grasp type can enclose —
   ``HandModel.max_aperture(grasp_id)`` (and ``min_aperture``) of ``synthesis.hand`` when it
   is importable, else the per-class limits of :data:`kb.constants.MAX_APERTURE_BY_CLASS`;
   "pinches need thin parts": two-digit grasps (one finger against the thumb) are also
   capped at :data:`kb.constants.MAX_APERTURE_PINCH`.
4. **Table** (core Section 6.2, "the robotic hand pose not being reachable, because it is so
   close to the table"; multi paper "avoid the support on which the object is located"): no
   point of the hand volume, at the grasp or the pre-grasp, below the table plane z = 0 of
   the world.
5. **Other parts** (multi paper Section 8.2, Eqs. 8.10-8.11: the other superquadrics of the
   object are obstacles, tested with their inside-outside function at points representing
   the hand occupancy, Fig. 8.9): no hand-volume point inside another part.
6. **Reach from the top** (graspkb's, for the hand of ``synthesis.hand``): a top grasp holds
   a part by its sides, and the fingertip pads, resting at least their radius above the
   table, press a part whose top is lower than that radius on its upper edge only (a coin,
   a card: it is squeezed out, or nothing is touched).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.kb.vocabulary import GRASP_IDS
from graspkb.kb.vocabulary import grasp as lookup_grasp
from graspkb.synthesis.hand.volume import hand_volume_points

__all__ = [
    "GraspVerdicts",
    "aperture_limits",
    "aperture_table",
    "check_aperture",
    "check_candidate",
    "check_obstacles",
    "check_pose",
    "check_poses",
    "check_reach",
    "check_side_only",
    "check_table",
    "check_top_on_standing",
    "fingertip_radius",
    "hand_volume_points",
    "judge_grasps",
    "table_lift",
]

log = logging.getLogger(__name__)


class _InsideOutside(Protocol):
    eps: Any

    def inside_outside(self, points: NDArray[np.float64]) -> NDArray[np.float64]: ...


# ----------------------------------------------------------------------------- rules


def check_top_on_standing(approach: str, region: str, vertical: bool) -> str | None:
    """Rule 1: no top approach to the middle or bottom part of a standing object.

    Parameters
    ----------
    approach : {"top", "side"}
    region : {"top", "middle", "bottom"}
        The graspable part's region.
    vertical : bool
        The object stands.

    Returns
    -------
    str or None
        The reason (one line), or None when the rule passes.
    """
    if approach == "top" and vertical and region in ("middle", "bottom"):
        return f"top approach to the {region} part of a standing object (core Section 6.1)"
    return None


def check_side_only(approach: str, grasp_id: str) -> str | None:
    """Rule 2: grasp types limited to the side position.

    Parameters
    ----------
    approach : {"top", "side"}
    grasp_id : str
        The grasp type id (``g1`` … ``g33``), as in :data:`kb.constants.SIDE_ONLY_GRASPS`.

    Returns
    -------
    str or None
        The reason (one line), or None when the rule passes.
    """
    if approach == "top" and grasp_id in C.SIDE_ONLY_GRASPS:
        g = lookup_grasp(grasp_id)
        return f"{g.id} ({g.name}) is limited to side approaches (core Section 5.2.1)"
    return None


def _is_pinch(grasp_id: str) -> bool:
    g = lookup_grasp(grasp_id)
    return g.opposition in ("pad", "side") and len(g.vf2) == 1


@lru_cache(maxsize=256)
def aperture_limits(grasp_id: str, hand: str = "right") -> tuple[float, float]:
    """``(min, max)`` width (m) of a part that grasp type can hold.

    From ``synthesis.hand.HandModel`` (the aperture of the grasp's pre-shape and of its full
    closure) when that module is importable; otherwise ``(0, limit)`` with the per-class
    limit of :data:`kb.constants.MAX_APERTURE_BY_CLASS`. Two-digit grasps are capped at
    :data:`kb.constants.MAX_APERTURE_PINCH`.

    Parameters
    ----------
    grasp_id : str
        The grasp type, any key of :func:`kb.vocabulary.grasp`.
    hand : {"right", "left"}

    Returns
    -------
    lo, hi : float
        The narrowest and widest part the grasp type holds (m).

    Raises
    ------
    ValueError
        An unknown grasp type (from :func:`kb.vocabulary.grasp`).
    """
    g = lookup_grasp(grasp_id)
    # "Pinches need thin parts" (issue rule, from the taxonomy: one finger against the thumb
    # holds small things) caps two-digit grasps whatever the hand's pre-shape opens to.
    cap = C.MAX_APERTURE_PINCH if _is_pinch(g.id) else np.inf
    try:
        from graspkb.synthesis.hand import HandModel
    except ImportError:  # the hand model is not installed: the constants' limits
        return 0.0, float(min(cap, C.MAX_APERTURE_BY_CLASS[g.grasp_class]))
    model = _hand_model(hand, HandModel)
    return float(model.min_aperture(g.id)), float(min(cap, model.max_aperture(g.id)))


@lru_cache(maxsize=2)
def _hand_model(hand: str, cls: Any) -> Any:
    return cls(hand)


def _two_lengths_cm(a: float, b: float) -> tuple[str, str]:
    """Two lengths (m) in cm with one decimal, or two when one would show them equal
    ("8.5 cm is below the closure 8.5 cm" reads as a bug)."""
    for digits in (1, 2, 3):
        fa, fb = f"{a * 100:.{digits}f}", f"{b * 100:.{digits}f}"
        if fa != fb:
            break
    return fa, fb


def check_aperture(grasp_id: str, width: float, hand: str = "right") -> str | None:
    """Rule 3: the part's width across the grasp within the grasp type's aperture range.

    Parameters
    ----------
    grasp_id : str
        The grasp type, any key of :func:`kb.vocabulary.grasp`.
    width : float
        The part's width across the grasp (m).
    hand : {"right", "left"}

    Returns
    -------
    str or None
        The reason, the widths in cm, or None when :func:`aperture_limits` holds ``width``.

    Raises
    ------
    ValueError
        An unknown grasp type (from :func:`kb.vocabulary.grasp`).
    """
    lo, hi = aperture_limits(grasp_id, hand)
    if lo <= width <= hi:
        return None
    g = lookup_grasp(grasp_id)
    if width > hi:
        w, limit = _two_lengths_cm(width, hi)
        return f"part width {w} cm exceeds the {g.id} ({g.name}) aperture {limit} cm"
    if width < lo:
        w, limit = _two_lengths_cm(width, lo)
        return f"part width {w} cm is below the {g.id} ({g.name}) closure {limit} cm"
    return None


def fingertip_radius(hand: str = "right") -> float:
    """Radius (m) of the fingertip pads.

    ``HandModel.tip_radius``, or :data:`kb.constants.FINGERTIP_RADIUS` without the hand
    model.

    Parameters
    ----------
    hand : {"right", "left"}

    Returns
    -------
    float
        The radius (m).
    """
    try:
        from graspkb.synthesis.hand import HandModel
    except ImportError:  # the hand model is not installed
        return float(C.FINGERTIP_RADIUS)
    return float(_hand_model(hand, HandModel).tip_radius)


def check_reach(approach: str, part_top: float, hand: str = "right") -> str | None:
    """Rule 6: a top grasp needs the part's top at or above the fingertips' radius.

    Below it the fingertips cannot reach the part's sides.

    Parameters
    ----------
    approach : {"top", "side"}
        A side approach always passes.
    part_top : float
        The part's highest point above the table (m).
    hand : {"right", "left"}
        Whose :func:`fingertip_radius`.

    Returns
    -------
    str or None
        The reason (one line), or None when the rule passes.
    """
    radius = fingertip_radius(hand)
    if approach == "top" and part_top < radius:
        return (f"part top {part_top * 1000:.1f} mm above the table, below the fingertips' "
                f"{radius * 1000:.0f} mm radius: they cannot reach its sides from the top")
    return None


def check_table(
    points: NDArray[np.float64],
    input_T_object: ArrayLike,
    clearance: float = C.TABLE_CLEARANCE,
) -> str | None:
    """Rule 4: no hand point below the table plane z = 0 of the world.

    Parameters
    ----------
    points : ndarray, shape (n, 3)
        Hand-volume points in the object frame (m).
    input_T_object : array_like, shape (4, 4)
        Object frame -> world (input cloud) frame, metres.
    clearance : float
        How far (m) a point may dip below z = 0 before it collides with the table.

    Returns
    -------
    str or None
        The reason (the depth in cm), or None when the hand clears the table.
    """
    T = np.asarray(input_T_object, dtype=np.float64)
    z = points @ T[2, :3] + T[2, 3]
    lowest = float(z.min())
    if lowest < -clearance:
        return f"hand goes {-lowest * 100:.1f} cm below the table"
    return None


def check_obstacles(
    points: NDArray[np.float64],
    obstacles: Sequence[tuple[str, _InsideOutside]],
    shrink: float = C.OBSTACLE_SHRINK,
) -> str | None:
    """Rule 5: no hand point inside another part (multi paper Section 8.2).

    A point is inside obstacle k when it lies inside the superquadric shrunk radially by
    ``shrink``: ``F_k(p)^(e1/2) < shrink`` (F scales as ``s^(-2/e1)`` under a uniform
    scaling by s, so ``F^(e1/2)`` is the radial distance in units of the surface's).

    Parameters
    ----------
    points : ndarray, shape (n, 3)
        Hand-volume points in the object frame (m).
    obstacles : sequence of (str, Superquadric)
        The other parts (region name, superquadric), object frame.
    shrink : float
        The radial factor (dimensionless, :data:`kb.constants.OBSTACLE_SHRINK`).

    Returns
    -------
    str or None
        The reason (the first part hit, and how many points), or None when no point is
        inside any part.
    """
    for name, sq in obstacles:
        F = np.asarray(sq.inside_outside(points), dtype=np.float64)
        radial = np.power(np.maximum(F, 0.0), float(sq.eps[0]) / 2.0)
        inside = int(np.count_nonzero(radial < shrink))
        if inside:
            return f"hand collides with the {name} part ({inside} of {len(points)} hand points)"
    return None


@lru_cache(maxsize=4)
def aperture_table(hand: str = "right") -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`aperture_limits` of every grasp type, in the order of ``GRASP_IDS``.

    Parameters
    ----------
    hand : {"right", "left"}

    Returns
    -------
    lo, hi : ndarray, shape (33,), float64
        The limits (m) of each grasp type of :data:`kb.vocabulary.GRASP_IDS`, read-only.
    """
    limits = np.array([aperture_limits(g, hand) for g in GRASP_IDS])
    lo, hi = limits[:, 0].copy(), limits[:, 1].copy()
    lo.setflags(write=False)
    hi.setflags(write=False)
    return lo, hi


_SIDE_ONLY = np.array([g in C.SIDE_ONLY_GRASPS for g in GRASP_IDS])
_SIDE_ONLY.setflags(write=False)


@dataclass(frozen=True)
class GraspVerdicts:
    """The rules' verdict on every grasp type at one hand pose of one part.

    The one rule order of graspkb (:func:`check_candidate` and the planner both read it
    here): rules 1 and 6 (the approach to this part: top on a standing object, reach),
    2 (the grasp type: side-only), 4-5 (the pose: table, other parts), 3 (the aperture),
    so that a pose that cannot be reached is reported as such for every grasp type.

    Attributes
    ----------
    approach, grasp_ids : str, tuple of str
        The approach judged and the grasp types, :data:`kb.vocabulary.GRASP_IDS`.
    width : float
        The part's width across the grasp (m).
    hand : str
    approach_reason, pose_reason : str or None
        Rules 1/6 and 4/5, the same for every grasp type at this pose.
    side_only, aperture_ok : ndarray of bool, shape (33,)
        Rule 2 fails; rule 3 passes.
    feasible : ndarray of bool, shape (33,)
        Every rule passes.
    """

    approach: str
    width: float
    hand: str
    approach_reason: str | None
    pose_reason: str | None
    side_only: NDArray[np.bool_]
    aperture_ok: NDArray[np.bool_]
    feasible: NDArray[np.bool_]

    def reason(self, index: int) -> str | None:
        """The first failing rule's reason for grasp type ``GRASP_IDS[index]``, or None.

        Parameters
        ----------
        index : int
            The grasp type's index in :data:`kb.vocabulary.GRASP_IDS` (0 .. 32).

        Returns
        -------
        str or None
            The reason of the first failing rule in the order of this class, or None.
        """
        if self.approach_reason:
            return self.approach_reason
        if self.side_only[index]:
            return check_side_only(self.approach, GRASP_IDS[index])
        if self.pose_reason:
            return self.pose_reason
        if not self.aperture_ok[index]:
            return check_aperture(GRASP_IDS[index], self.width, self.hand)
        return None


def judge_grasps(
    *,
    approach: str,
    region: str,
    vertical: bool,
    width: float,
    pose_reason: str | None,
    hand: str = "right",
    part_top: float | None = None,
) -> GraspVerdicts:
    """Every rule on every grasp type at one pose (:class:`GraspVerdicts`).

    Parameters
    ----------
    approach : {"top", "side"}
    region : str
        The part's region.
    vertical : bool
        The object stands (rule 1).
    width : float
        The part's width across the grasp (m; rule 3).
    pose_reason : str or None
        Rules 4-5 at this pose (:func:`check_poses`).
    hand : {"right", "left"}
    part_top : float, optional
        The part's highest point above the table (m); rule 6 when given.

    Returns
    -------
    GraspVerdicts
        The verdicts of the 33 grasp types at this pose.
    """
    approach_reason = (check_top_on_standing(approach, region, vertical)
                       or (None if part_top is None else check_reach(approach, part_top, hand)))
    lo, hi = aperture_table(hand)
    side_only = _SIDE_ONLY if approach == "top" else np.zeros(len(GRASP_IDS), dtype=bool)
    aperture_ok = (lo <= width) & (width <= hi)
    if approach_reason or pose_reason:
        feasible = np.zeros(len(GRASP_IDS), dtype=bool)
    else:
        feasible = aperture_ok & ~side_only
    return GraspVerdicts(approach, float(width), hand, approach_reason, pose_reason,
                         side_only, aperture_ok, feasible)


def check_candidate(
    *,
    approach: str,
    region: str,
    vertical: bool,
    grasp_id: str,
    width: float,
    object_T_grasp: ArrayLike,
    object_T_pregrasp: ArrayLike,
    input_T_object: ArrayLike,
    obstacles: Sequence[tuple[str, _InsideOutside]] = (),
    hand: str = "right",
    wrist_to_palm: float = C.HAND_WRIST_TO_PALM,
    part_top: float | None = None,
) -> str | None:
    """All rules on one candidate; the first failing rule's reason, or None when feasible.

    The order of :class:`GraspVerdicts` (rules 1, 6, 2, 4-5, 3; rule 6 when ``part_top``,
    the part's highest point above the table in metres, is given); ``width`` in metres,
    the poses (4, 4) in the object frame.

    Parameters
    ----------
    approach : {"top", "side"}
    region : {"top", "middle", "bottom"}
        The graspable part's region.
    vertical : bool
        The object stands (rule 1).
    grasp_id : str
        The grasp type, any key of :func:`kb.vocabulary.grasp`.
    width : float
        The part's width across the grasp (m; rule 3).
    object_T_grasp : array_like, shape (4, 4)
        The grasp pose of the hand frame, metres, object frame.
    object_T_pregrasp : array_like, shape (4, 4)
        The pre-grasp pose of the hand frame, metres, object frame.
    input_T_object : array_like, shape (4, 4)
        Object frame -> world (input cloud) frame, metres; the table is its plane z = 0.
    obstacles : sequence of (str, Superquadric)
        The other parts (region name, superquadric), object frame (rule 5).
    hand : {"right", "left"}
    wrist_to_palm : float
        ΔW_H (m, core Eq. 35).
    part_top : float, optional
        The part's highest point above the table (m); rule 6 when given.

    Returns
    -------
    str or None
        The first failing rule's reason, or None when the candidate is feasible.

    Raises
    ------
    ValueError
        An unknown grasp type (from :func:`kb.vocabulary.grasp`).
    """
    pose_reason = check_pose(object_T_grasp, object_T_pregrasp, input_T_object, obstacles,
                             wrist_to_palm)
    verdicts = judge_grasps(approach=approach, region=region, vertical=vertical,
                            width=width, pose_reason=pose_reason, hand=hand,
                            part_top=part_top)
    return verdicts.reason(GRASP_IDS.index(lookup_grasp(grasp_id).id))


def check_pose(
    object_T_grasp: ArrayLike,
    object_T_pregrasp: ArrayLike,
    input_T_object: ArrayLike,
    obstacles: Sequence[tuple[str, _InsideOutside]] = (),
    wrist_to_palm: float = C.HAND_WRIST_TO_PALM,
) -> str | None:
    """Rules 4 and 5 (they depend on the pose only) at the grasp and at the pre-grasp.

    Parameters
    ----------
    object_T_grasp : array_like, shape (4, 4)
        The grasp pose of the hand frame, metres, object frame.
    object_T_pregrasp : array_like, shape (4, 4)
        The pre-grasp pose of the hand frame, metres, object frame.
    input_T_object : array_like, shape (4, 4)
        Object frame -> world (input cloud) frame, metres; the table is its plane z = 0.
    obstacles : sequence of (str, Superquadric)
        The other parts (region name, superquadric), object frame (rule 5).
    wrist_to_palm : float
        ΔW_H (m, core Eq. 35).

    Returns
    -------
    str or None
        The reason (ending "at the grasp" or "at the pre-grasp"), or None when both pass.
    """
    return check_poses([object_T_grasp], [object_T_pregrasp], input_T_object, obstacles,
                       wrist_to_palm)[0]


def check_poses(
    object_T_grasps: Sequence[ArrayLike],
    object_T_pregrasps: Sequence[ArrayLike],
    input_T_object: ArrayLike,
    obstacles: Sequence[tuple[str, _InsideOutside]] = (),
    wrist_to_palm: float = C.HAND_WRIST_TO_PALM,
    clearance: float = C.TABLE_CLEARANCE,
    shrink: float = C.OBSTACLE_SHRINK,
) -> list[str | None]:
    """:func:`check_pose` of several poses at once (one inside-outside call per obstacle).

    Returns the reason of each (grasp, pre-grasp) pair, as :func:`check_pose` words it
    (the grasp first, then the pre-grasp; at each the table, then the obstacles in order),
    or None.

    Parameters
    ----------
    object_T_grasps : sequence of array_like, shape (4, 4) each
        The grasp poses (n of them), metres, object frame.
    object_T_pregrasps : sequence of array_like, shape (4, 4) each
        The matching pre-grasp poses (n), metres, object frame.
    input_T_object : array_like, shape (4, 4)
        Object frame -> world (input cloud) frame, metres; the table is its plane z = 0.
    obstacles : sequence of (str, Superquadric)
        The other parts (region name, superquadric), object frame (rule 5).
    wrist_to_palm : float
        ΔW_H (m, core Eq. 35).
    clearance : float
        Table clearance (m), as :func:`check_table`.
    shrink : float
        Obstacle shrink factor (dimensionless), as :func:`check_obstacles`.

    Returns
    -------
    list of (str or None), length n
        The reason of each pair, or None where it passes.
    """
    n = len(object_T_grasps)
    if n == 0:
        return []
    T = np.stack([np.asarray(G, dtype=np.float64) for G in object_T_grasps]
                 + [np.asarray(P, dtype=np.float64) for P in object_T_pregrasps])
    pts = hand_volume_points(T, wrist_to_palm)                 # (2n, m, 3)
    m = pts.shape[1]
    T_io = np.asarray(input_T_object, dtype=np.float64)
    lowest = (pts @ T_io[2, :3] + T_io[2, 3]).min(axis=1)      # (2n,)
    flat = pts.reshape(-1, 3)
    inside = []
    for _, sq in obstacles:
        F = np.asarray(sq.inside_outside(flat), dtype=np.float64)
        radial = np.power(np.maximum(F, 0.0), float(sq.eps[0]) / 2.0)
        inside.append(np.count_nonzero((radial < shrink).reshape(2 * n, m), axis=1))
    reasons: list[str | None] = []
    for i in range(n):
        reason = None
        for label, row in (("grasp", i), ("pre-grasp", n + i)):
            if lowest[row] < -clearance:
                reason = f"hand goes {-lowest[row] * 100:.1f} cm below the table"
            else:
                for (name, _), counts in zip(obstacles, inside, strict=True):
                    if counts[row]:
                        reason = (f"hand collides with the {name} part ({counts[row]} of "
                                  f"{m} hand points)")
                        break
            if reason:
                reason = f"{reason} at the {label}"
                break
        reasons.append(reason)
    return reasons


def table_lift(
    object_T_grasp: ArrayLike,
    object_T_pregrasp: ArrayLike,
    input_T_object: ArrayLike,
    max_lift: float,
    wrist_to_palm: float = C.HAND_WRIST_TO_PALM,
) -> float | None:
    """How far to raise a pose so that its hand clears the table (core Section 6.2 offsets).

    Core Section 6.2: "after some improvements using offsets for hand pose to avoid some
    restrictions (table limit, hand kinematics)". The grasp and pre-grasp are raised along
    the world's up by the smallest amount that puts every hand point at or above the table
    plane z = 0.

    Parameters
    ----------
    object_T_grasp : array_like, shape (4, 4)
        The grasp pose of the hand frame, metres, object frame.
    object_T_pregrasp : array_like, shape (4, 4)
        The pre-grasp pose of the hand frame, metres, object frame.
    input_T_object : array_like, shape (4, 4)
        Object frame -> world (input cloud) frame, metres; the table is its plane z = 0.
    max_lift : float
        The largest lift allowed (m).
    wrist_to_palm : float
        ΔW_H (m, core Eq. 35).

    Returns
    -------
    float or None
        The lift (m, 0 when none is needed), or None when it would exceed ``max_lift``.
    """
    T = np.asarray(input_T_object, dtype=np.float64)
    lowest = min(float((hand_volume_points(P, wrist_to_palm) @ T[2, :3] + T[2, 3]).min())
                 for P in (object_T_grasp, object_T_pregrasp))
    lift = max(0.0, -lowest)
    return lift if lift <= max_lift else None
