"""The rank pool's trials: one executed grasp with its context features and outcome.

A trial is a mapping with the ``rank_pool_trials`` columns (:mod:`kb.schema`): the grasp
context ``primitive, grasp, approach`` (and optionally ``task``, ``object``, ``source``,
``hand``), every feature of :data:`kb.constants.RANK_POOL_FEATURES` (metres) and
``success``. This module checks trials before they are stored (:func:`trial_rows`) and
gives stored ones the array form the rank pool's kernel takes (:func:`trial_arrays`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from . import constants
from .schema import TRIAL_TEXT, canonical
from .vocabulary import check_approach, check_hand, check_task

__all__ = ["NONNEGATIVE_FEATURES", "check_trial_features", "check_success", "trial_arrays",
           "trial_rows"]

# Context features that are lengths or distances (>= 0); ``height``, the part centre's
# height above the table, may be slightly negative in a cloud reaching below the table.
NONNEGATIVE_FEATURES = frozenset({"width", "part_height", "length", "lever"})


def check_trial_features(features: Mapping[str, Any], what: str = "trial") -> list[float]:
    """The :data:`kb.constants.RANK_POOL_FEATURES` of a trial as floats.

    Parameters
    ----------
    features : mapping of str to float
        The trial (or its features), metres.
    what : str
        The trial's name in the error (``"trial 3"``, a file and row, …).

    Returns
    -------
    list of float, length d
        The features in the order of :data:`kb.constants.RANK_POOL_FEATURES`, metres.

    Raises
    ------
    ValueError
        Naming ``what``: a missing, non-numeric or non-finite feature, or a negative
        length (:data:`NONNEGATIVE_FEATURES`).
    """
    missing = [f for f in constants.RANK_POOL_FEATURES if features.get(f) is None]
    if missing:
        raise ValueError(f"{what}: features lack {', '.join(missing)}; a rank-pool trial "
                         f"needs {', '.join(constants.RANK_POOL_FEATURES)} (metres)")
    out = []
    for f in constants.RANK_POOL_FEATURES:
        v = features[f]
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.number)):
            raise ValueError(f"{what}: feature {f} must be a number (metres), got {v!r}")
        v = float(v)
        if not np.isfinite(v) or (f in NONNEGATIVE_FEATURES and v < 0.0):
            kind = "a finite length >= 0" if f in NONNEGATIVE_FEATURES else "finite"
            raise ValueError(f"{what}: feature {f} must be {kind} (metres), got {v}")
        out.append(v)
    return out


def check_success(value: Any, what: str = "trial") -> bool:
    """An outcome as a bool.

    Parameters
    ----------
    value : bool or int
        ``true``/``false`` (or 1/0); a string ``"false"`` is no outcome
        (``bool("false")`` is True).
    what : str
        The trial's name in the error.

    Returns
    -------
    bool

    Raises
    ------
    ValueError
        Naming ``what``, for anything else.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise ValueError(f"{what}: success must be true or false, got {value!r}")


def trial_arrays(trials: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """Rank-pool trials as arrays, one row per trial.

    Parameters
    ----------
    trials : sequence of mapping, length n
        Dicts with the ``rank_pool_trials`` columns.

    Returns
    -------
    dict of str to ndarray
        ``grasp, approach, primitive, task, object, source, hand`` shape (n,) str (None
        as ``""``, a missing hand as ``"right"``, the only hand before trials recorded
        it), ``features`` shape (n, d) in the order of
        :data:`kb.constants.RANK_POOL_FEATURES` (metres), ``success`` shape (n,) bool.
    """
    out = {c: np.array([t.get(c) or ("right" if c == "hand" else "") for t in trials],
                       dtype=object).astype(str)
           for c in TRIAL_TEXT}
    out["features"] = np.array([[t[f] for f in constants.RANK_POOL_FEATURES] for t in trials],
                               dtype=np.float64).reshape(len(trials),
                                                         len(constants.RANK_POOL_FEATURES))
    out["success"] = np.array([bool(t["success"]) for t in trials], dtype=bool)
    return out


def trial_rows(trials: Sequence[Mapping[str, Any]]) -> list[tuple]:
    """Executed grasps checked and made canonical, as ``rank_pool_trials`` rows.

    Parameters
    ----------
    trials : sequence of mapping, length n
        Each with ``primitive``, ``grasp``, ``approach``, ``success``, every feature of
        :data:`kb.constants.RANK_POOL_FEATURES` (metres), and optionally ``task``,
        ``object``, ``source`` (default ``"feedback"``) and ``hand`` (default
        ``"right"``).

    Returns
    -------
    list of tuple, length n
        The values of :data:`kb.schema.TRIAL_KEYS`, the features, then ``success`` (0/1).

    Raises
    ------
    ValueError
        Naming the trial by its index: a missing field, an unknown name, a bad feature
        or outcome.
    """
    rows = []
    for i, t in enumerate(trials):
        missing = [k for k in ("primitive", "grasp", "approach", "success",
                               *constants.RANK_POOL_FEATURES) if t.get(k) is None]
        if missing:
            raise ValueError(f"trial {i} lacks {', '.join(missing)}; a rank-pool trial "
                             "needs its grasp context, features and outcome")
        feats = check_trial_features(t, f"trial {i}")
        success = check_success(t["success"], f"trial {i}")
        task = t.get("task")
        hand = check_hand(str(t.get("hand") or "right"), f"trial {i}: hand")
        rows.append((str(t.get("object") or ""), str(t.get("source") or "feedback"),
                     canonical("primitive")(t["primitive"]),
                     canonical("grasp")(t["grasp"]), check_approach(t["approach"]),
                     "" if task in (None, "") else check_task(task), hand, *feats,
                     int(success)))
    return rows
