"""Scoring and ranking grasp candidates; the rank pool (core paper Section 5.2.1).

The score of a candidate is a product of factors, every one kept in the output::

    score = P(part) * P(grasp type | part's primitive) * approach * fit * lever * rank pool

* ``part``: the graspable-part posterior (Eq. 23 from the pair table, or Eq. 28 from the
  task table when a task is given).
* ``grasp``: the grasp-type posterior for the part's primitive (Eq. 30).
* ``approach``: the prior of the approach direction, per task (Section 5.2.1: the top
  approach is "usually the chosen one for simple tasks like pick-up and place";
  :data:`kb.constants.APPROACH_PRIOR_BY_TASK`).
* ``fit``: the approach/fit term of the hand (Section 5.2.1: the approach depends on "the
  object size" and "the hand kinematic" as well as the task) — how well this hand does this
  grasp type from this approach on a part this wide (:func:`aperture_fit`).
* ``lever``: the weight's torque about the grasp (:func:`lever_term`): parts far from the
  object's centroid, horizontally, rank lower.
* ``rank_pool``: the learned re-weighting of Section 5.2.1 ("a high weight is assigned to the
  grasp in case of a success in a specific context, if a failure happens, the grasp will have
  a lower weight"). The paper's rank pool is a partner's Gaussian-process regressor; graspkb
  keeps, per context (primitive, grasp type, approach, task, hand), the counts of successes s
  and failures f in the KB (the other hand's at ``RANK_POOL_OTHER_HAND``), and weights by
  the Beta(1, 1) posterior mean of the success rate relative to the prior mean 0.5::

      rank_pool = ((s + 1) / (s + f + 2)) / 0.5

  1 with no outcomes, > 1 after successes, < 1 after failures, tending to 2 s/(s+f).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.kb.vocabulary import (
    GRASP_IDS,
    check_approach,
    check_hand,
    check_region,
    check_task,
    grasp,
    primitive,
)

# The execution-result format's names, for synthesis.execution, which imports them from
# here: they live in synthesis.formats.result.
from graspkb.synthesis.formats.result import RESULT_FORMAT, RESULT_VERSION  # noqa: F401

__all__ = [
    "FACTORS",
    "aperture_fit",
    "aperture_fit_all",
    "approach_term",
    "lever_term",
    "rank_pool_weight",
    "rank_pool_weights",
    "record_feedback",
    "score",
]

log = logging.getLogger(__name__)

FACTORS: tuple[str, ...] = ("part", "grasp", "approach", "fit", "lever", "rank_pool")
_PALM_OPPOSITION = np.array([grasp(g).opposition == "palm" for g in GRASP_IDS])


def approach_term(approach: str, task: str | None = None) -> float:
    """Prior weight of the approach direction for a task (None: task-free prior).

    Parameters
    ----------
    approach : {"top", "side"}
    task : str, optional
        ``pick_place``, ``pick_lift`` or ``pick_pour``; None for the task-free prior.

    Returns
    -------
    float
        The weight (dimensionless), from :data:`kb.constants.APPROACH_PRIOR` (by task).

    Raises
    ------
    ValueError
        An unknown approach or task.
    """
    approach = check_approach(approach)
    table = C.APPROACH_PRIOR if task is None else C.APPROACH_PRIOR_BY_TASK[check_task(task)]
    return float(table[approach])


def aperture_fit(grasp_id: str, approach: str, width: float) -> float:
    """The approach/fit term: how well the hand holds a part this wide (1 = no reservation).

    In this grasp type from this approach.

    Side approaches of pad and side opposition (the fingertips, not the palm, against the
    thumb): the hand comes from the side with its thumb up (:mod:`synthesis.poses`), so the
    VF2 fingertips close horizontally round the part while it stands on the table. A part
    up to :data:`~kb.constants.FIT_SIDE_PAD_WIDTH` ``[0]`` wide is enclosed by the pads
    before they touch it; a wider one is met by the fingertips on its near flank only and
    is pushed or tipped over as they sweep in: the term falls linearly to
    :data:`~kb.constants.FIT_MIN` at ``FIT_SIDE_PAD_WIDTH[1]`` (the widths are this
    hand's, measured in simulation: side pad grasps of 4-8 cm parts lifted about one time
    in seven, top pad grasps and side wraps of the same parts two times in three). Every
    other combination: 1 (the aperture rule of :mod:`synthesis.feasibility` already
    removes what the hand cannot span).

    Parameters
    ----------
    grasp_id : str
    approach : {"top", "side"}
    width : float
        The part's width across the grasp (m), the candidate's ``aperture``.

    Returns
    -------
    float
        The term, in ``[FIT_MIN, 1]`` (dimensionless).

    Raises
    ------
    ValueError
        ``width`` is not a finite length >= 0, or an unknown grasp type or approach.

    Examples
    --------
    >>> aperture_fit("g27", "top", 0.06), aperture_fit("g27", "side", 0.03)
    (1.0, 1.0)
    >>> round(aperture_fit("g27", "side", 0.05), 3)  # midway between 3.5 and 6.5 cm
    0.65
    """
    approach = check_approach(approach)
    width = float(width)
    if not math.isfinite(width) or width < 0.0:
        raise ValueError(f"width must be a finite length >= 0 in metres, got {width}")
    g = grasp(grasp_id)
    if approach != "side" or g.opposition == "palm":
        return 1.0
    lo, hi = C.FIT_SIDE_PAD_WIDTH
    t = min(max((width - lo) / (hi - lo), 0.0), 1.0)
    return float(1.0 - t * (1.0 - C.FIT_MIN))


def aperture_fit_all(approach: str, width: float) -> NDArray[np.float64]:
    """:func:`aperture_fit` of every grasp type, for one approach and width (one query pose).

    Parameters
    ----------
    approach : {"top", "side"}
    width : float
        The part's width across the grasp (m).

    Returns
    -------
    ndarray, shape (33,), float64
        The terms in the order of :data:`kb.vocabulary.GRASP_IDS` (dimensionless).

    Raises
    ------
    ValueError
        As :func:`aperture_fit`.
    """
    fit = aperture_fit("g1", "side", width)  # validates width; g1 is palm opposition: 1
    if check_approach(approach) != "side":
        return np.ones(len(GRASP_IDS))
    lo, hi = C.FIT_SIDE_PAD_WIDTH
    t = min(max((float(width) - lo) / (hi - lo), 0.0), 1.0)
    fit = 1.0 - t * (1.0 - C.FIT_MIN)
    return np.where(_PALM_OPPOSITION, 1.0, fit)


def lever_term(distance: float) -> float:
    """Part of the fit term: how far (m, horizontally) the grasp is from the object's centroid.

    The hand holds the weight m g at a lever ``distance`` from the grasp; the fingers resist
    the torque only by torsional friction at their pads (a pad grasp) or by a wrap's span,
    so a lying ladle or screwdriver held at its end tips out of the hand while one held
    near its middle does not. 1 at the centroid, falling linearly to
    :data:`~kb.constants.FIT_MIN` at :data:`~kb.constants.FIT_LEVER_LENGTH`. The centroid
    is estimated from the cloud (the parts' superquadric volumes, uniform density).

    Parameters
    ----------
    distance : float
        The horizontal distance from the grasp to the centroid (m).

    Returns
    -------
    float
        The term, in ``[FIT_MIN, 1]`` (dimensionless).

    Raises
    ------
    ValueError
        ``distance`` is not a finite length >= 0.

    Examples
    --------
    >>> lever_term(0.0), round(lever_term(0.05), 3)
    (1.0, 0.825)
    """
    d = float(distance)
    if not math.isfinite(d) or d < 0.0:
        raise ValueError(f"distance must be a finite length >= 0 in metres, got {distance}")
    return float(max(C.FIT_MIN, 1.0 - d / C.FIT_LEVER_LENGTH * (1.0 - C.FIT_MIN)))


def rank_pool_weight(
    successes: int, failures: int, prior: tuple[float, float] = C.RANK_POOL_PRIOR
) -> float:
    """Beta-posterior mean of the success rate relative to the prior mean.

    Parameters
    ----------
    successes, failures : float
        Outcome counts of the context (kernel-weighted pseudo-counts are fractional).
    prior : (float, float)
        Beta prior (alpha, beta); the default Beta(1, 1) gives ``(s + 1) / (s + f + 2) / 0.5``.

    Returns
    -------
    float
        The weight (dimensionless, 1 = no evidence either way).

    Raises
    ------
    ValueError
        A negative count, or a prior parameter <= 0.

    Examples
    --------
    >>> rank_pool_weight(0, 0), rank_pool_weight(2, 0), rank_pool_weight(0, 2)
    (1.0, 1.5, 0.5)
    """
    s, f = float(successes), float(failures)
    if not (s >= 0 and f >= 0 and math.isfinite(s + f)):
        raise ValueError(f"outcome counts must be >= 0, got successes={s}, failures={f}")
    alpha, beta = (float(v) for v in prior)
    if not (alpha > 0 and beta > 0):
        raise ValueError(f"Beta prior parameters must be > 0, got {prior}")
    return ((s + alpha) / (s + f + alpha + beta)) / (alpha / (alpha + beta))


def rank_pool_weights(successes: ArrayLike, failures: ArrayLike,
                      prior: tuple[float, float] = C.RANK_POOL_PRIOR) -> NDArray[np.float64]:
    """:func:`rank_pool_weight` elementwise over arrays of (pseudo-)counts.

    Parameters
    ----------
    successes, failures : array_like, shape (k,)
        Outcome (pseudo-)counts, broadcast together.
    prior : (float, float)
        Beta prior (alpha, beta).

    Returns
    -------
    ndarray, shape (k,), float64
        The weights (dimensionless).

    Raises
    ------
    ValueError
        A count that is not finite and >= 0, or a prior parameter <= 0.
    """
    s = np.asarray(successes, dtype=np.float64)
    f = np.asarray(failures, dtype=np.float64)
    if not (np.all(s >= 0) and np.all(f >= 0) and np.all(np.isfinite(s + f))):
        raise ValueError("outcome counts must be finite and >= 0")
    alpha, beta = (float(v) for v in prior)
    if not (alpha > 0 and beta > 0):
        raise ValueError(f"Beta prior parameters must be > 0, got {prior}")
    return ((s + alpha) / (s + f + alpha + beta)) / (alpha / (alpha + beta))


def score(factors: Mapping[str, float]) -> float:
    """The product of the factors (every one a non-negative finite number).

    Parameters
    ----------
    factors : mapping of str to float
        Factor name (:data:`FACTORS`) -> its value (dimensionless).

    Returns
    -------
    float
        The candidate's score.

    Raises
    ------
    ValueError
        A factor that is not a finite number >= 0, naming it.
    """
    values = [float(v) for v in factors.values()]
    out = math.prod(values)
    if not (math.isfinite(out) and min(values, default=0.0) >= 0.0):
        for name, value in factors.items():
            if not math.isfinite(float(value)) or float(value) < 0.0:
                raise ValueError(f"factor {name!r} must be a finite number >= 0, got {value}")
    return out


# ----------------------------------------------------------------------------- feedback


def _outcomes(data: Mapping[str, Any]
              ) -> Iterable[tuple[str, str, str, str | None, bool, list[float] | None]]:
    """Each attempt's validated ``(primitive, grasp, approach, task, success, features)``
    (``features`` in the order of :data:`kb.constants.RANK_POOL_FEATURES`, None when the
    attempt has none); ``ValueError`` naming the attempt for anything malformed."""
    from graspkb.kb.store import check_success, check_trial_features

    task_default = data.get("task")
    for i, a in enumerate(data["attempts"]):
        if not isinstance(a, Mapping):
            raise ValueError(f"attempt {i} is {type(a).__name__} {a!r}, not an object; each "
                             "attempt is a JSON object with grasp, primitive, approach and "
                             "success (graspkb execute --json writes them)")
        missing = [k for k in ("grasp", "primitive", "approach", "success") if a.get(k) is None]
        if missing:
            raise ValueError(f"attempt {i} lacks {', '.join(missing)}; feedback needs grasp, "
                             "primitive, approach and success per attempt")
        where = f"attempt {i}"
        try:
            task = a.get("task", task_default)  # None: the task-free context of the pool
            if a.get("part") is not None:  # not stored, but a wrong one is a wrong file
                check_region(a["part"])
            features = a.get("features") or None  # {}: no context, like a missing one
            if features is not None and not isinstance(features, Mapping):
                raise ValueError(f"features must be an object of "
                                 f"{', '.join(C.RANK_POOL_FEATURES)}, got {features!r}")
            if features is not None:
                lack = [f for f in C.RANK_POOL_FEATURES if features.get(f) is None]
                if lack:
                    raise ValueError(f"features lack {', '.join(lack)}; give all of "
                                     f"{', '.join(C.RANK_POOL_FEATURES)} (metres) or none")
            yield (primitive(a["primitive"]).id, grasp(a["grasp"]).id,
                   check_approach(a["approach"]), None if task is None else check_task(task),
                   check_success(a["success"], where),
                   None if features is None else check_trial_features(features, where))
        except ValueError as exc:
            msg = str(exc)
            raise ValueError(msg if msg.startswith(where) else f"{where}: {msg}") from None


def record_feedback(kb: Any, data: Mapping[str, Any], force: bool = False) -> dict[str, int]:
    """Add the outcomes of an execution result to the KB's rank pool.

    An attempt that carries its candidate's context ``features`` (every attempt of
    ``graspkb execute`` on a ``graspkb query`` list does) is stored as a trial
    (``rank_pool_trials``, with the result's ``hand``, weighted by its similarity to later
    candidates); one without them adds to the counts of its (primitive, grasp, approach,
    task, hand) context. A result read from a file
    (:func:`synthesis.formats.result.read_execution_result`) is recorded in the provenance
    (kind ``feedback``, with its SHA-256) and counted once.

    Parameters
    ----------
    kb : kb.KnowledgeBase
        A writable knowledge base.
    data : dict
        A parsed execution result
        (:func:`synthesis.formats.result.read_execution_result`).
    force : bool
        Count a result file again although the KB already holds it.

    Returns
    -------
    dict
        ``{"successes": n, "failures": m}`` recorded.

    Raises
    ------
    ValueError
        A malformed attempt, or (without ``force``) a result file already fed to this KB;
        nothing is written.
    """
    outcomes = list(_outcomes(data))  # validate everything before writing anything
    # results from before they recorded it: the right hand
    hand = check_hand(data.get("hand") or "right", "the result's hand")
    sha256 = getattr(data, "sha256", None)
    name = Path(getattr(data, "path", None) or "execution result")
    if sha256 is not None and not force:
        seen = kb.provenance_of(sha256, "feedback")
        if seen is not None:
            raise ValueError(
                f"{name} was already fed to {kb.path} on {seen['learned_at']} (SHA-256 "
                f"{sha256[:12]}…): its outcomes are counted once; pass --force to count "
                "them again")
    counts = {"successes": 0, "failures": 0}
    trials = []
    with kb.transaction():  # all or nothing
        for prim, gid, approach, task, success, features in outcomes:
            if features is not None:
                trials.append({"primitive": prim, "grasp": gid, "approach": approach,
                               "task": task, "success": success, "source": "feedback",
                               "object": str(data.get("object") or ""), "hand": hand,
                               **dict(zip(C.RANK_POOL_FEATURES, features, strict=True))})
            else:
                kb.record_outcome(prim, gid, approach, task, success, hand=hand)
            counts["successes" if success else "failures"] += 1
        kb.record_trials(trials)
        if sha256 is not None:
            n = len(outcomes)
            kb.add_provenance("feedback", name.name, sha256, n, n, n, recount=force)
    return counts
