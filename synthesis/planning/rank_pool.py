"""The rank pool's share of a query's scores (core paper Section 5.2.1): the counted
outcomes of each context and the kernel-weighted executed trials near a candidate.

:func:`synthesis.ranking.rank_pool_weights` turns the counts into the ``rank_pool`` factor.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from graspkb.kb import constants as C
from graspkb.kb.vocabulary import GRASP_IDS

__all__ = ["hand_outcomes", "kernel_counts", "rank_pool_trials"]


def hand_outcomes(kb: Any, task: str | None, hand: str
                  ) -> dict[tuple[str, str, str], tuple[float, float]]:
    """The counted rank pool of one task for ``hand``.

    Parameters
    ----------
    kb : kb.KnowledgeBase
    task : str or None
        None: the task-free context.
    hand : {"right", "left"}

    Returns
    -------
    dict
        ``(primitive, grasp, approach) -> (successes, failures)``, the other hand's counts
        added at :data:`kb.constants.RANK_POOL_OTHER_HAND`.
    """
    other = "left" if hand == "right" else "right"
    out = {k: (float(s), float(f)) for k, (s, f) in kb.outcome_table(task, hand).items()}
    w = C.RANK_POOL_OTHER_HAND
    for k, (s, f) in kb.outcome_table(task, other).items():
        s0, f0 = out.get(k, (0.0, 0.0))
        out[k] = (s0 + w * s, f0 + w * f)
    return out


def rank_pool_trials(kb: Any) -> dict[str, NDArray] | None:
    """The KB's executed trials, with the grasp index of each.

    Parameters
    ----------
    kb : kb.KnowledgeBase
        The open knowledge base.

    Returns
    -------
    dict or None
        ``kb.rank_pool_trials()`` (arrays of length n: ``features`` (n, 5) in metres,
        ``success``, ``primitive``, ``approach``, ``task``, ``hand``, ``grasp``) plus
        ``grasp_index``, shape (n,), into :data:`kb.vocabulary.GRASP_IDS`; None when the
        KB holds no trials.
    """
    get = getattr(kb, "rank_pool_trials", None)
    trials = get() if get is not None else None
    if trials is None or len(trials["success"]) == 0:
        return None
    index = {g: i for i, g in enumerate(GRASP_IDS)}
    return dict(trials, grasp_index=np.array([index[g] for g in trials["grasp"]], dtype=int))


def kernel_counts(trials: dict[str, NDArray] | None, features: Mapping[str, float],
                  primitive: str, approach: str, task: str | None,
                  cache: dict | None = None, hand: str = "right") -> tuple[NDArray, NDArray]:
    """Kernel-weighted successes and failures per grasp type at one pose's context.

    The rank pool, core Section 5.2.1; :func:`kb.rank_pool.kernel_outcomes`.

    Parameters
    ----------
    trials : dict or None
        :func:`rank_pool_trials`.
    features : mapping
        The pose's context, :data:`kb.constants.RANK_POOL_FEATURES` (m).
    primitive, approach : str
    task : str or None
    cache : dict, optional
        Keeps the trial selection and weights of each (primitive, approach) within a query.
    hand : {"right", "left"}

    Returns
    -------
    successes, failures : ndarray, shape (33,)
        In the order of :data:`kb.vocabulary.GRASP_IDS` (zeros without trials).
    """
    n = len(GRASP_IDS)
    if trials is None:
        return np.zeros(n), np.zeros(n)
    from graspkb.kb.rank_pool import kernel_outcomes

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
