"""Discrete Bayesian inference over the knowledge-base tables (core paper Section 4).

Pure functions over numpy arrays: counts in, probabilities out. Each names the equation
it implements. :func:`kb.tables.derived_arrays` turns a knowledge base's stored counts into
the arrays these functions take (rows and columns in the order of :mod:`kb.vocabulary`).

Readings of the paper where it is loose
---------------------------------------
* **Smoothing.** Eq. 29 (rule of succession) gives unseen states ``1 / (N + chi)``; we use
  its standard (Laplace) form ``(n_i + 1) / (N + chi)`` for *every* state so a table stays
  normalised. It is applied to every learned table, with ``chi`` the number of states of
  the variable (33 grasp types, 13 primitives, 3 tasks, 2 outcomes of a pair).
* **Pair table** (Eqs. 21-22, Fig. 13). ``W[i, j]`` is the probability that primitive
  ``i`` is chosen when shown with ``j``: ``(n_ij + 1) / (n_ij + n_ji + 2)``. It is the
  likelihood ``P(c_k | Q = q_i)`` of Eq. 23; ``W[i, j] + W[j, i] = 1``, ``W[i, i] = 1/2``.
* **Dual combination** (Section 4.3): part 1 is compared with part 2, the winner with part
  3 (:func:`dual_combination`). The full posterior over the parts is the sequential update
  of Section 4.1 over every pair ``(1, 2), (1, 3), (2, 3)`` (:func:`part_posterior_pairs`):
  a pair that does not contain part ``i`` is uninformative about it and, since each part
  is missing from the same number of pairs, drops out of the normalisation, leaving
  ``P(i) ∝ prior_i · prod_{j != i} W[q_i, q_j]``. For two parts both agree.
* **Vertical-bottom bias** (Section 4.3, no value given): the bottom part's prior is
  multiplied by :data:`kb.constants.VERTICAL_BOTTOM_FACTOR` when the object stands upright.
* **Eq. 28.** The likelihood ``P(T | q)`` comes from the region-chosen counts across tasks;
  the prior ``P(q)`` is the learned frequency with which the part is chosen at all (with it
  the posterior is the empirical ``P(q | T)`` of Fig. 16, smoothed). A uniform prior — the
  Section 4.1 start — would let a part chosen once in one task outrank a part chosen in
  every task, so it is used only when a caller passes it.
* **Eqs. 30-31.** The likelihood is the Fig. 19 table ``P(G | Q)`` (each primitive's row
  normalised over the 33 grasp types, Eq. 29 smoothing), read along the grasp axis for
  Eq. 30 and along the primitive axis for Eq. 31, as the paper does (Section 4.5: "the
  probability table gives us the likelihood useful for estimating both"). With a uniform
  prior one primitive reproduces its own row of Fig. 19. The prior ``P(G)`` of Eq. 30 is,
  per Section 4.5.1, "obtained from another distribution function (probability table)";
  the only other learned table over grasp types is ``P(G | T)`` of Eq. 27, so we take it
  when a task is given and the uniform Section 4.1 start otherwise.
* **Eq. 32.** ``P(Q, s | O) = prod_s P(Q = q_s | O, region_s)``: the object's component
  table (Fig. 20) gives, per region, the distribution over the 13 primitives; the prior
  ``P(O)`` is uniform over the known objects.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import constants
from .vocabulary import REGIONS

__all__ = [
    "DualStage",
    "DualResult",
    "bayes_update",
    "sequential_update",
    "map_estimate",
    "normalise_counts",
    "rule_of_succession",
    "pair_preference",
    "part_prior",
    "part_posterior_pairs",
    "dual_combination",
    "task_likelihood",
    "part_posterior_task",
    "grasp_posterior",
    "primitive_posterior",
    "object_posterior",
    "default_regions",
]

FloatArray = NDArray[np.float64]
_SHORT_SEQUENCE = 8  # up to this many observations are multiplied in one step


# --------------------------------------------------------------------------- Bayes


def bayes_update(prior: ArrayLike, likelihood: ArrayLike) -> FloatArray:
    """One discrete Bayes step, Eq. 20: ``P(G | e) = P(e | G) P(G) / sum_j P(e | G_j) P(G_j)``.

    Parameters
    ----------
    prior : array_like, shape (k,)
        ``P(G)``, non-negative (need not be normalised).
    likelihood : array_like, shape (k,)
        ``P(e | G = g_j)`` for every state ``j``.

    Returns
    -------
    ndarray, shape (k,)
        The posterior, summing to 1.

    Raises
    ------
    ValueError
        If the shapes differ, a value is negative or not finite, or every state gets zero
        probability (the evidence rules out every hypothesis).
    """
    prior = np.asarray(prior, dtype=np.float64)
    likelihood = np.asarray(likelihood, dtype=np.float64)
    if prior.ndim != 1 or prior.shape != likelihood.shape:
        raise ValueError(
            f"prior and likelihood must be 1-d of equal length, got {prior.shape} and "
            f"{likelihood.shape}"
        )
    joint = prior * likelihood
    total = joint.sum()
    # Two reductions: a NaN fails `min() >= 0`, an infinity fails `isfinite(total)`.
    if not (joint.min() >= 0.0 and np.isfinite(total)):
        raise ValueError("prior and likelihood must be finite and non-negative")
    if total <= 0.0:
        raise ValueError("every state has zero posterior probability; smooth the table "
                         "(rule of succession, Eq. 29) or use a non-zero prior")
    return joint / total


def sequential_update(prior: ArrayLike, likelihoods: Iterable[ArrayLike]) -> FloatArray:
    """The dynamic model of Section 4.1: each posterior becomes the next prior (Eq. 20).

    Parameters
    ----------
    prior : array_like, shape (k,)
        Prior before the first observation.
    likelihoods : iterable of array_like, each shape (k,)
        One likelihood vector per observation, in time order.

    Returns
    -------
    ndarray, shape (k,)
        ``P(G | e_1 … e_t) ∝ prod_t P(e_t | G) · P(G)`` (normalised after every step, so
        long sequences do not underflow).

    Raises
    ------
    ValueError
        As :func:`bayes_update`, at the first observation that fails it.
    """
    posterior = np.asarray(prior, dtype=np.float64)
    posterior = posterior / posterior.sum()
    for likelihood in likelihoods:
        posterior = bayes_update(posterior, likelihood)
    return posterior


def map_estimate(posterior: ArrayLike, states: Sequence[str]) -> str:
    """Maximum a posteriori state, ``argmax_g P(G | e)`` (Eq. 20); ties go to the first.

    Parameters
    ----------
    posterior : array_like, shape (k,)
        ``P(G | e)``, e.g. from :func:`bayes_update`.
    states : sequence of str, length k
        The state names, in the order of ``posterior`` (``GRASP_IDS``, ``PRIMITIVE_IDS``).

    Returns
    -------
    str
        The name of the most probable state.

    Raises
    ------
    ValueError
        ``posterior`` is not of shape ``(len(states),)``.
    """
    posterior = np.asarray(posterior, dtype=np.float64)
    if posterior.shape != (len(states),):
        raise ValueError(f"posterior has shape {posterior.shape}, expected ({len(states)},)")
    return states[int(np.argmax(posterior))]


# --------------------------------------------------------------------------- histograms


def normalise_counts(counts: ArrayLike, axis: int = -1) -> FloatArray:
    """Eq. 22, ``P(c_k) = n_k / N`` along ``axis``; an all-zero slice stays all zero.

    Parameters
    ----------
    counts : array_like
        Non-negative occurrence counts, any shape; ``axis`` runs over the states.
    axis : int
        The state axis.

    Returns
    -------
    ndarray
        Same shape as ``counts``, float64; each slice along ``axis`` sums to 1 (or is all
        zero where it had no counts: no smoothing here, see :func:`rule_of_succession`).

    Raises
    ------
    ValueError
        A count is negative.
    """
    counts = np.asarray(counts, dtype=np.float64)
    if np.any(counts < 0):
        raise ValueError("counts must be non-negative")
    total = counts.sum(axis=axis, keepdims=True)
    return np.divide(counts, total, out=np.zeros_like(counts), where=total > 0)


def rule_of_succession(counts: ArrayLike, axis: int = -1, chi: int | None = None) -> FloatArray:
    """Eq. 29 (Laplace's rule of succession): ``P(i) = (n_i + 1) / (N + chi)``.

    Parameters
    ----------
    counts : array_like
        Non-negative occurrence counts; ``axis`` runs over the states of the variable.
    axis : int
        The state axis.
    chi : int, optional
        Number of possible states (Eq. 29's chi: 33 for grasp types). Defaults to the length
        of ``axis``, which makes every slice sum to 1.

    Returns
    -------
    ndarray
        Same shape as ``counts``; an unseen state gets ``1 / (N + chi)`` exactly as Eq. 29.

    Raises
    ------
    ValueError
        A count is negative, NaN or infinite.
    """
    counts = np.asarray(counts, dtype=np.float64)
    if np.any(counts < 0) or not np.all(np.isfinite(counts)):
        raise ValueError("counts must be finite and non-negative")
    if chi is None:
        chi = counts.shape[axis]
    total = counts.sum(axis=axis, keepdims=True)
    return (counts + 1.0) / (total + chi)


# --------------------------------------------------------------------------- parts (4.3)


def pair_preference(pair_counts: ArrayLike) -> FloatArray:
    """The learned pair table of Fig. 13 from questionnaire counts (Eqs. 21-22).

    Parameters
    ----------
    pair_counts : array_like, shape (k, k)
        ``pair_counts[i, j]``: how often primitive ``i`` was chosen when shown with ``j``.

    Returns
    -------
    ndarray, shape (k, k)
        ``W[i, j] = (n_ij + 1) / (n_ij + n_ji + 2)`` — Eq. 22 over the two outcomes of the
        pair with the rule of succession (Eq. 29, chi = 2), so an unasked pair is 1/2.

    Raises
    ------
    ValueError
        ``pair_counts`` is not square or has a negative count.
    """
    n = np.asarray(pair_counts, dtype=np.float64)
    if n.ndim != 2 or n.shape[0] != n.shape[1]:
        raise ValueError(f"pair_counts must be square, got shape {n.shape}")
    if np.any(n < 0):
        raise ValueError("pair_counts must be non-negative")
    w = (n + 1.0) / (n + n.T + 2.0)
    np.fill_diagonal(w, 0.5)
    return w


def default_regions(n_parts: int) -> tuple[str, ...]:
    """Region names of ``n_parts`` parts ordered top → bottom (core Section 3.1.1).

    Parameters
    ----------
    n_parts : int
        Number of parts of the segmented object, 1 to 3.

    Returns
    -------
    tuple of str, length n_parts
        ``("whole",)``, ``("top", "bottom")`` or ``("top", "middle", "bottom")``.

    Raises
    ------
    ValueError
        ``n_parts`` is not 1, 2 or 3.
    """
    if n_parts == 1:
        return ("whole",)
    if n_parts == 2:
        return ("top", "bottom")
    if n_parts == 3:
        return ("top", "middle", "bottom")
    raise ValueError(f"an object has 1 to 3 parts, got {n_parts}")


def part_prior(
    regions: Sequence[str],
    vertical: bool,
    factor: float = constants.VERTICAL_BOTTOM_FACTOR,
) -> FloatArray:
    """Uniform prior over the parts with the vertical-bottom bias of Section 4.3.

    Parameters
    ----------
    regions : sequence of str, length n_parts
        Region of each part (:func:`default_regions`); only ``"bottom"`` is special.
    vertical : bool
        The object stands upright; only then is the bottom part down-weighted.
    factor : float
        The bottom part's weight relative to the others, in (0, 1]
        (:data:`kb.constants.VERTICAL_BOTTOM_FACTOR`; the paper gives no value).

    Returns
    -------
    ndarray, shape (n_parts,)
        Normalised; the ``bottom`` part weighs ``factor`` times the others when
        ``vertical`` (a horizontal object keeps the bottom as any other part).

    Raises
    ------
    ValueError
        ``factor`` is not in (0, 1].
    """
    if not 0.0 < factor <= 1.0:
        raise ValueError(f"the vertical-bottom factor must be in (0, 1], got {factor}")
    prior = np.ones(len(regions))
    if vertical and len(regions) > 1:
        prior[[r == "bottom" for r in regions]] *= factor
    return prior / prior.sum()


def part_posterior_pairs(
    preference: ArrayLike, primitive_indices: Sequence[int], prior: ArrayLike
) -> FloatArray:
    """Posterior of the graspable part from every pair of parts (Eq. 23, Section 4.1).

    ``P(Q = part_i | c_12, c_13, c_23) ∝ P(part_i) · prod_{j != i} W[q_i, q_j]``: Eq. 23
    applied to each pair in turn, the posterior becoming the next prior.

    Parameters
    ----------
    preference : array_like, shape (13, 13)
        The pair table ``W`` of :func:`pair_preference`.
    primitive_indices : sequence of int, length n_parts
        Primitive (row of ``W``) of each part, top → bottom.
    prior : array_like, shape (n_parts,)
        E.g. :func:`part_prior` (the vertical-bottom bias lives there).

    Returns
    -------
    ndarray, shape (n_parts,)
        ``P(Q = part_i | all pairs)``, summing to 1.

    Raises
    ------
    ValueError
        ``prior`` does not have one entry per part, or :func:`bayes_update` refuses the
        product (negative, non-finite or all-zero).
    """
    w = np.asarray(preference, dtype=np.float64)
    idx = np.asarray(primitive_indices, dtype=np.intp)
    prior = np.asarray(prior, dtype=np.float64)
    if prior.shape != idx.shape:
        raise ValueError(f"prior has shape {prior.shape}, expected ({idx.size},)")
    sub = w[np.ix_(idx, idx)].copy()
    np.fill_diagonal(sub, 1.0)  # a part is not compared with itself
    return bayes_update(prior, sub.prod(axis=1))


@dataclass(frozen=True)
class DualStage:
    """One comparison of the dual combination: parts ``first`` vs ``second`` (indices).

    Attributes
    ----------
    first, second : int
        Indices of the two parts compared (top → bottom order): the previous winner and
        the challenger.
    p_first, p_second : float
        Their posteriors ``P(part | c_first,second)`` of Eq. 23; they sum to 1.
    """

    first: int
    second: int
    p_first: float
    p_second: float

    @property
    def winner(self) -> int:
        """Index of the part with the larger posterior; ``first`` on a tie."""
        return self.first if self.p_first >= self.p_second else self.second


@dataclass(frozen=True)
class DualResult:
    """Outcome of :func:`dual_combination`: the winning part index and each stage.

    Attributes
    ----------
    winner : int
        Index of the winning part (top → bottom order).
    stages : tuple of DualStage, length n_parts - 1
        The comparisons in the order made (empty for one part).
    """

    winner: int
    stages: tuple[DualStage, ...]


def dual_combination(
    preference: ArrayLike, primitive_indices: Sequence[int], prior: ArrayLike
) -> DualResult:
    """The paper's dual-combination comparison (Section 4.3) with Eq. 23 at each stage.

    Part 1 is compared with part 2 (``P(i | c_12) ∝ W[q_i, q_j] P(i)``), then the winner
    with part 3. With one part it wins unopposed.

    Parameters
    ----------
    preference : array_like, shape (13, 13)
        The pair table ``W`` of :func:`pair_preference`.
    primitive_indices : sequence of int, length n_parts
        Primitive (row of ``W``) of each part, top → bottom.
    prior : array_like, shape (n_parts,)
        E.g. :func:`part_prior`; each stage uses the two parts' entries (renormalised).

    Returns
    -------
    DualResult
        The winner and every stage's two posteriors.

    Raises
    ------
    ValueError
        ``prior`` does not have one entry per part, or a stage's :func:`bayes_update`
        refuses its numbers.
    """
    w = np.asarray(preference, dtype=np.float64)
    idx = list(primitive_indices)
    prior = np.asarray(prior, dtype=np.float64)
    if prior.shape != (len(idx),):
        raise ValueError(f"prior has shape {prior.shape}, expected ({len(idx)},)")
    winner, stages = 0, []
    for challenger in range(1, len(idx)):
        a, b = winner, challenger
        post = bayes_update(prior[[a, b]], [w[idx[a], idx[b]], w[idx[b], idx[a]]])  # Eq. 23
        stage = DualStage(a, b, float(post[0]), float(post[1]))
        stages.append(stage)
        winner = stage.winner
    return DualResult(winner, tuple(stages))


# --------------------------------------------------------------------------- task (4.4)


def task_likelihood(counts: ArrayLike, task_index: int) -> tuple[FloatArray, FloatArray]:
    """Likelihood ``P(T | q)`` and prior ``P(q)`` from region-chosen counts (Eqs. 27-28).

    Parameters
    ----------
    counts : array_like, shape (n_tasks, n_states)
        How often each state (a part of a known object, or a primitive) was the region
        chosen in each task.
    task_index : int
        Row of the task.

    Returns
    -------
    likelihood : ndarray, shape (n_states,)
        ``(n(T, q) + 1) / (n(q) + n_tasks)`` (Eq. 29 over the tasks).
    prior : ndarray, shape (n_states,)
        ``(n(q) + 1) / (N + n_states)``, the learned frequency of the state being chosen.

    Raises
    ------
    ValueError
        ``counts`` is not 2-d, ``task_index`` is not one of its rows, or a count is
        negative or not finite.
    """
    counts = np.asarray(counts, dtype=np.float64)
    if counts.ndim != 2 or not 0 <= task_index < counts.shape[0]:
        raise ValueError(f"counts must be (n_tasks, n_states) with task row {task_index}")
    likelihood = rule_of_succession(counts, axis=0)[task_index]
    prior = rule_of_succession(counts.sum(axis=0))
    return likelihood, prior


def part_posterior_task(likelihood: ArrayLike, prior: ArrayLike) -> FloatArray:
    """Eq. 28: ``P(Q = q_i | T) = P(T | q_i) P(q_i) / sum_j P(T | q_j) P(q_j)``.

    Parameters
    ----------
    likelihood : array_like, shape (n_states,)
        ``P(T | q)`` of :func:`task_likelihood`.
    prior : array_like, shape (n_states,)
        ``P(q)``: the learned one of :func:`task_likelihood`, or uniform (Section 4.1; see
        the module notes on why the learned one is the default).

    Returns
    -------
    ndarray, shape (n_states,)
        ``P(Q = q | T)``, summing to 1.

    Raises
    ------
    ValueError
        As :func:`bayes_update`.
    """
    return bayes_update(prior, likelihood)


# --------------------------------------------------------------------------- grasps (4.5)


def grasp_posterior(
    grasp_given_primitive: ArrayLike,
    primitive_indices: Sequence[int],
    prior: ArrayLike | None = None,
) -> FloatArray:
    """Eq. 30: grasp types given one or a sequence of primitives.

    ``P(G | q_1 … q_n) ∝ prod_s P(q_s | G) · P(G)``, one Bayes step per primitive (the
    posterior becomes the next prior). The likelihood is the Fig. 19 table read along the
    grasp axis (see the module notes).

    Parameters
    ----------
    grasp_given_primitive : array_like, shape (13, 33)
        Row ``q``: ``P(G | Q = q)``, the rule-of-succession table of Eq. 29.
    primitive_indices : sequence of int
        The primitives observed (rows), in order.
    prior : array_like, shape (33,), optional
        ``P(G)``; uniform when omitted.

    Returns
    -------
    ndarray, shape (33,)
        ``P(G | q_1 … q_n)``, summing to 1.

    Raises
    ------
    ValueError
        ``primitive_indices`` is empty, or :func:`bayes_update` refuses the numbers.
    """
    table = np.asarray(grasp_given_primitive, dtype=np.float64)
    if prior is None:
        prior = np.full(table.shape[1], 1.0 / table.shape[1])
    if len(primitive_indices) == 0:
        raise ValueError("grasp_posterior needs at least one primitive")
    if len(primitive_indices) <= _SHORT_SEQUENCE:
        # Same posterior as the step-by-step update, in one product: every entry of a
        # smoothed table is >= 1 / (N + 33), so a short product cannot underflow.
        return bayes_update(prior, table[list(primitive_indices)].prod(axis=0))
    return sequential_update(prior, (table[i] for i in primitive_indices))


def primitive_posterior(
    grasp_given_primitive: ArrayLike,
    grasp_indices: Sequence[int],
    prior: ArrayLike | None = None,
) -> FloatArray:
    """Eq. 31: primitives given one or a sequence of grasp types, uniform ``P(Q)``.

    ``P(Q | g_1 … g_n) ∝ prod_s P(g_s | Q) · P(Q)`` with the columns of the Fig. 19 table.

    Parameters
    ----------
    grasp_given_primitive : array_like, shape (13, 33)
        Row ``q``: ``P(G | Q = q)``, the rule-of-succession table of Eq. 29.
    grasp_indices : sequence of int
        The grasp types observed (columns, ``Grasp.index``), in order.
    prior : array_like, shape (13,), optional
        ``P(Q)``; uniform when omitted.

    Returns
    -------
    ndarray, shape (13,)
        ``P(Q | g_1 … g_n)``, summing to 1.

    Raises
    ------
    ValueError
        ``grasp_indices`` is empty, or :func:`bayes_update` refuses the numbers.
    """
    table = np.asarray(grasp_given_primitive, dtype=np.float64)
    if prior is None:
        prior = np.full(table.shape[0], 1.0 / table.shape[0])
    if len(grasp_indices) == 0:
        raise ValueError("primitive_posterior needs at least one grasp type")
    return sequential_update(prior, (table[:, g] for g in grasp_indices))


# --------------------------------------------------------------------------- objects (4.6)


def object_posterior(
    component_tables: ArrayLike,
    region_indices: Sequence[int],
    primitive_indices: Sequence[int],
    prior: ArrayLike | None = None,
) -> FloatArray:
    """Eq. 32: ``P(O | Q, s) = beta · P(Q, s | O) P(O)`` for the ordered parts.

    Parameters
    ----------
    component_tables : array_like, shape (n_objects, 4, 13)
        ``[o, r, q] = P(Q = q | O = o, region r)`` (Fig. 20 per object; regions in the
        order of :data:`kb.vocabulary.REGIONS`), each ``[o, r]`` summing to 1.
    region_indices, primitive_indices : sequence of int, same length
        The observed parts top → bottom: their region and primitive.
    prior : array_like, shape (n_objects,), optional
        ``P(O)``; uniform when omitted.

    Returns
    -------
    ndarray, shape (n_objects,)
        ``P(O | Q, s)``, summing to 1.

    Raises
    ------
    ValueError
        ``component_tables`` is not ``(n_objects, 4, n_primitives)``, the index sequences
        differ in length or are empty, or :func:`bayes_update` refuses the numbers (an
        observation no known object explains).
    """
    tables = np.asarray(component_tables, dtype=np.float64)
    if tables.ndim != 3 or tables.shape[1] != len(REGIONS):
        raise ValueError(f"component_tables must be (n_objects, {len(REGIONS)}, n_primitives),"
                         f" got {tables.shape}")
    if len(region_indices) != len(primitive_indices) or not region_indices:
        raise ValueError("region_indices and primitive_indices must be equal, non-empty")
    if prior is None:
        prior = np.full(tables.shape[0], 1.0 / tables.shape[0])
    # The likelihood of the whole sequence is one product over its parts (Eq. 32).
    likelihood = tables[:, list(region_indices), list(primitive_indices)].prod(axis=1)
    return bayes_update(prior, likelihood)
