"""The rank pool's kernel-smoothed outcomes (core paper Section 5.2.1).

Executed grasp trials (success or failure, with the context features of their candidate)
weight a new candidate of the same grasp type and approach by the success rate of the
trials near its context: Gaussian kernel weights over the features, scaled per feature by
:data:`graspkb.kb.constants.RANK_POOL_LENGTH_SCALES`. Pure functions over numpy arrays,
like :mod:`graspkb.kb.inference`, whose Bayesian tables they complement.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["kernel_outcomes", "kernel_weights"]

FloatArray = NDArray[np.float64]


def kernel_outcomes(
    query: ArrayLike,
    trials: ArrayLike,
    success: ArrayLike,
    length_scales: ArrayLike,
    trial_weights: ArrayLike | None = None,
    groups: ArrayLike | None = None,
    n_groups: int | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Kernel-weighted success and failure counts of executed trials at query contexts.

    The rank pool of core Section 5.2.1 weighs a grasp up after successes "in a specific
    context" and down after failures; the paper's pool is a Gaussian-process regressor over
    the context. graspkb keeps the Beta–Bernoulli form of its counted pool and lets every
    trial count by its similarity to the query, a squared-exponential kernel::

        k_ij = w_j exp(-1/2 sum_d ((x_id - t_jd) / l_d)^2)
        S_i = sum_j k_ij y_j,   F_i = sum_j k_ij (1 - y_j)

    so a trial in exactly the query's context counts 1, as a stored count does, and one far
    from it nothing. ``(S + 1) / (S + F + 2)`` is then the kernel-smoothed success rate
    (Nadaraya–Watson with a Beta(1, 1) prior).

    Parameters
    ----------
    query : array_like, shape (m, d)
        Context features of the candidates.
    trials : array_like, shape (n, d)
        Context features of the executed trials.
    success : array_like, shape (n,)
        Outcome of each trial (bool or 0/1).
    length_scales : array_like, shape (d,)
        Kernel length scale per feature (> 0, units of the features).
    trial_weights : array_like, shape (n,) or (m, n), optional
        Extra weight per trial (or per candidate and trial), in [0, 1]; default 1.
    groups : array_like of int, shape (n,), optional
        A group index per trial (a grasp type, say): the sums are then taken per group.
    n_groups : int, optional
        Number of groups (default: the largest index + 1).

    Returns
    -------
    S, F : ndarray, shape (m,), or (m, n_groups) with ``groups``
        Weighted successes and failures.

    Raises
    ------
    ValueError
        ``success`` or ``groups`` does not have one entry per trial, or ``length_scales``
        is not ``d`` positive lengths.

    Examples
    --------
    One success at the query's own context and one failure one length scale away:

    >>> S, F = kernel_outcomes([[0.0]], [[0.0], [1.0]], [1, 0], [1.0])
    >>> float(S[0]), round(float(F[0]), 4)  # exp(-1/2) = 0.6065
    (1.0, 0.6065)
    """
    y = np.asarray(success, dtype=np.float64).reshape(-1)
    k = kernel_weights(query, trials, length_scales)
    if len(y) != k.shape[1]:
        raise ValueError(f"success must have one outcome per trial ({k.shape[1]}), "
                         f"got {len(y)}")
    if trial_weights is not None:
        k = k * np.asarray(trial_weights, dtype=np.float64)
    if groups is None:
        return k @ y, k @ (1.0 - y)
    g = np.asarray(groups, dtype=np.intp).reshape(-1)
    if len(g) != len(y):
        raise ValueError(f"groups must have one index per trial ({len(y)}), got {len(g)}")
    size = int(g.max()) + 1 if n_groups is None and len(g) else int(n_groups or 0)

    def per_group(weights: FloatArray) -> FloatArray:
        if len(weights) == 1:  # one query: one bincount
            return np.bincount(g, weights=weights[0], minlength=size)[None]
        return np.stack([np.bincount(g, weights=row, minlength=size) for row in weights])

    return per_group(k * y), per_group(k * (1.0 - y))


def kernel_weights(query: ArrayLike, trials: ArrayLike, length_scales: ArrayLike) -> FloatArray:
    """Squared-exponential kernel ``exp(-1/2 sum_d ((x_id - t_jd) / l_d)^2)``, shape (m, n).

    Parameters
    ----------
    query : array_like, shape (m, d) or (d,)
        Context features of the candidates (one row when 1-d).
    trials : array_like, shape (n, d)
        Context features of the executed trials (reshaped to ``d`` columns).
    length_scales : array_like, shape (d,)
        Kernel length scale per feature (> 0, units of the features).

    Returns
    -------
    ndarray, shape (m, n)
        ``k[i, j]`` in (0, 1]: 1 where trial ``j`` is at candidate ``i``'s context.

    Raises
    ------
    ValueError
        ``length_scales`` is not ``d`` positive lengths.

    Examples
    --------
    >>> round(float(kernel_weights([[0.0, 0.0]], [[0.02, 0.0]], [0.01, 1.0])[0, 0]), 4)
    0.1353
    """
    x = np.asarray(query, dtype=np.float64)
    if x.ndim == 1:
        x = x[None]
    t = np.asarray(trials, dtype=np.float64).reshape(-1, x.shape[1])
    ell = np.asarray(length_scales, dtype=np.float64)
    if ell.shape != (x.shape[1],) or not np.all(ell > 0):
        raise ValueError(f"length_scales must be {x.shape[1]} positive lengths, got {ell}")
    z = (x[:, None, :] - t) / ell
    z *= z
    return np.exp(-0.5 * z.sum(axis=2))
