"""Fitting superquadrics to points (core Eq. 19): :func:`fit_superquadric` for one set,
:func:`fit_superquadrics` for the parts of an object in one batch.

The keywords are gathered into one :class:`.options.FitOptions`; the stages of
:mod:`.stages` run on every set at once, each stage one batched Levenberg–Marquardt
(:mod:`.solver`) with the analytic Jacobian of :mod:`.residuals`. Exponent bounds follow
the core paper (convex e < 2: [0.1, 1.9]; concave up to 4.0 on request) or a shape prior
(priors paper Eq. 4); optionally a support plane (the table under an object) bounds the
solid from below through its closed-form support function.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from typing import Any

from numpy.typing import ArrayLike

from graspkb.kb import constants as C

from .options import FitOptions
from .shape import Superquadric
from .stages import leader_stage, prepare_part, radial_stage, results, search_stage, trim_stage

__all__ = ["fit_point_sets", "fit_superquadric", "fit_superquadrics"]


@functools.lru_cache(maxsize=1)
def _thread_controller() -> Any:
    from threadpoolctl import ThreadpoolController

    # Built once: discovering the loaded BLAS/OpenMP libraries costs ~1 ms, limiting
    # through a known controller ~20 us.
    return ThreadpoolController()


def _single_threaded(func: Any) -> Any:
    """Run with one BLAS/OpenMP thread: the fit's matrices are tiny (11 × ≤ 1000), and
    on a busy machine a multi-threaded BLAS made them several times slower."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with _thread_controller().limit(limits=1):
            return func(*args, **kwargs)

    return wrapper


@_single_threaded
def fit_point_sets(sets: Sequence[ArrayLike], names: Sequence[str],
                options: FitOptions) -> list[Superquadric]:
    """The fit of :func:`fit_superquadrics` with its settings already gathered.

    Parameters
    ----------
    sets : sequence of array_like, each shape (n_i, 3)
        The point sets (m), n_i ≥ 11.
    names : sequence of str
        What error messages call each set.
    options : FitOptions

    Returns
    -------
    list of Superquadric
        One per set, in order.
    """
    t_start = time.perf_counter()
    parts = [prepare_part(p, name, options) for p, name in zip(sets, names, strict=True)]
    search_stage(parts, options)
    leader_stage(parts, options)
    trim_stage(parts, options)
    if options.refine == "radial":
        radial_stage(parts, options)
    else:
        for part in parts:
            part.points_in = part.fit_pts
    return results(parts, time.perf_counter() - t_start)


def fit_superquadric(
    points: ArrayLike,
    prior: str | None = None,
    concave: bool = False,
    max_points: int | None = None,
    loss: str = "linear",
    random_state: int | None = 0,
    *,
    f_scale: float = 0.1,
    max_nfev: int = C.SQ_MAX_NFEV,
    n_probe: int = C.SQ_PROBE_NFEV,
    n_refine: int = C.SQ_REFINE_STARTS,
    trim_rounds: int = C.SQ_TRIM_ROUNDS,
    extent_penalty: bool = True,
    outlier_filter: bool | None = None,
    extent_margin: float | None = None,
    refine: str | None = "radial",
    refine_points: int = C.SQ_REFINE_POINTS,
    support: tuple[ArrayLike, float] | None = None,
) -> Superquadric:
    """Fit a superquadric to points by core Eq. 19.

    (The 17 parameters are :class:`.options.FitOptions`' fields, spelled out so that a
    call reads ``fit_superquadric(points, prior="box")`` and a misspelt keyword is a
    ``TypeError``; they are gathered into one ``FitOptions`` at once.)

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Points of one part (m), n ≥ 11 (``kb.constants.SQ_MIN_POINTS`` is what
        :func:`decompose` asks for).
    prior : {None, "cylinder", "box", "sphere"}
        Shape prior of the priors paper Eq. 4: the exponents are bounded to the class
        prototype ((0.1, 1.0), (0.1, 0.1), (1.0, 1.0)) minus/plus the deltas of
        ``kb.constants.SQ_PRIOR_DELTA_LOWER/UPPER``.
    concave : bool
        Allow exponents up to 4.0 (the concave classes); default [0.1, 1.9].
    max_points : int or None
        Fit on a seeded subsample of at most this many points; ``None`` = 300, or 50
        with a prior (priors paper Section VI: 50 suffice with a prior).
    loss : {"linear", "soft_l1", "huber", "cauchy"}
        Loss of the residuals (scipy's definitions); the robust ones down-weight
        outliers, with ``f_scale`` in units of F^e1 − 1 (0.1 ≈ a point 5 % of the size
        off the surface).
    random_state : int or None
        Seed of the subsample.
    f_scale : float
        Robust-loss scale (see ``loss``).
    max_nfev : int
        Iteration cap of the multi-start search (each iteration evaluates every
        running start once).
    n_probe, n_refine : int
        After ``n_probe`` iterations only the ``n_refine`` lowest starts go on; after
        ``n_probe + SQ_CHALLENGER_NFEV`` only the lowest.
    trim_rounds : int
        Outlier-trimming refits (robust losses only).
    extent_penalty : bool
        Bound each scale by the points' reach along its axis (see
        :class:`.residuals.ResidualBatch`); keeps fits of open slices (segmented parts,
        single views) from growing.
    extent_margin : float or None
        Allowed overshoot of that bound (default ``kb.constants.SQ_EXTENT_MARGIN``, 10 %).
    outlier_filter : bool or None
        Drop sparse clutter by the k-NN rule first; None = on for robust losses.
    refine : {"radial", None}
        After the Eq. 19 fit, refine on the radial distance to the surface (same bounds,
        loss and extent bound). Eq. 19's F^e1 − 1 grows quadratically with the distance
        outside, so noisy clouds bias it; the radial residual is linear in the distance
        (benchmark, noisy clouds: median IoU 0.961 → 0.976). ``None`` returns the plain
        Eq. 19 optimum of the paper.
    refine_points : int
        Points (seeded subsample) the radial refinement uses, at least ``max_points``.
    support : (array_like (3,), float) or None
        A support plane (normal, offset): the solid is kept in the half-space
        normal · p >= offset by a penalty on its lowest point along the normal (weight
        ``kb.constants.SQ_SUPPORT_WEIGHT``; see :class:`.residuals.ResidualBatch`).
        :func:`decompose` passes the table top under an object standing on it, whose
        bottom no view sees.

    Returns
    -------
    Superquadric
        With ``diagnostics``: ``cost`` (Eq. 19 at the result, m³), ``iterations``
        (start-evaluations of the residuals and Jacobian, summed over starts),
        ``rms`` (RMS radial distance, m), ``time`` (s), ``n_points``, ``restarts``
        (starts tried), ``trimmed``, ``status`` (1 cost change below tolerance, 2 step
        below tolerance, 3 exact fit, 0 iteration cap).

    Notes
    -----
    Starts (core §3.2): e1 = e2 = 1, the centroid, scales and axes from the inertia
    (covariance) matrix. Because the superquadric's z axis is special (e1 acts along it),
    each of the three principal axes is tried as z, and without a prior two more exponent
    starts — boxy (0.3, 0.3) and pointy-profile (1.5, 0.3) — reach basins the ellipsoid
    start misses (7 starts: the e = (1, 1) ellipsoid is the same for every z choice, so
    it is tried once). All starts run together in one batched Levenberg–Marquardt
    (:func:`.solver.levenberg_marquardt`) on a seeded subsample of ``SQ_SEARCH_POINTS`` of the
    fit points; losers are dropped on the schedule of ``n_probe`` / ``n_refine``, and the
    search ends early once the leading start passes through the points (RMS radial
    distance < 0.1 % of its size). The leader continues on all fit points when the plain
    Eq. 19 result is asked for (``refine=None``) or before trimming; with
    ``loss != "linear"``, points farther than median + 3 MAD (radial distance) are
    trimmed and the fit repeated; finally the radial refinement (``refine``) of the
    leader and the ``SQ_RADIAL_CANDIDATES - 1`` runners-up in one batch, the lowest
    radial cost winning, with an extent bound that has no margin along axes where the
    data is as wide at its reach as the shape (open cuts of segmented slices, flat
    faces; see :func:`.stages.open_margins`).
    Eq. 18 of the core paper prints the inside-outside function without the y exponent;
    the standard form of DESIGN.md is used (module docstring).
    """
    return fit_point_sets([points], ["points"], FitOptions(
        prior, concave, max_points, loss, random_state, f_scale, max_nfev, n_probe, n_refine,
        trim_rounds, extent_penalty, outlier_filter, extent_margin, refine, refine_points,
        support))[0]


def fit_superquadrics(
    point_sets: Sequence[ArrayLike],
    prior: str | None = None,
    concave: bool = False,
    max_points: int | None = None,
    loss: str = "linear",
    random_state: int | None = 0,
    *,
    f_scale: float = 0.1,
    max_nfev: int = C.SQ_MAX_NFEV,
    n_probe: int = C.SQ_PROBE_NFEV,
    n_refine: int = C.SQ_REFINE_STARTS,
    trim_rounds: int = C.SQ_TRIM_ROUNDS,
    extent_penalty: bool = True,
    outlier_filter: bool | None = None,
    extent_margin: float | None = None,
    refine: str | None = "radial",
    refine_points: int = C.SQ_REFINE_POINTS,
    support: tuple[ArrayLike, float] | None = None,
) -> list[Superquadric]:
    """Fit one superquadric to each of several point sets (the parts of an object) at once.

    (The keywords are :func:`fit_superquadric`'s, gathered into one
    :class:`.options.FitOptions`.)

    Each result is that of :func:`fit_superquadric` on its set with the same arguments
    (same seeded subsamples, starts, start dropping, stopping and radial refinement, up
    to rounding in the sums); the sets' starts are solved together in each stage's
    batched Levenberg–Marquardt, so a stage costs one solver's numpy overhead per
    iteration for all sets instead of one per set. Ragged sets are padded to a common
    size with a 0/1 row mask (padded rows add nothing to the cost, the Jacobian or the
    stopping tests).

    Parameters
    ----------
    point_sets : sequence of array_like, each shape (n_i, 3)
        Points of each part (m), n_i ≥ 11.
    prior, concave, max_points, loss, random_state, f_scale, max_nfev, n_probe, n_refine,
    trim_rounds, extent_penalty, outlier_filter, extent_margin, refine, refine_points, support
        As :func:`fit_superquadric`, for every set (``random_state`` seeds each set's
        subsamples alike, as a separate call would).

    Returns
    -------
    list of Superquadric
        One per set, in order; ``diagnostics["time"]`` is the time of the whole batch.
    """
    sets = list(point_sets)
    if not sets:
        raise ValueError("point_sets must hold at least one (n, 3) array of points, got none")
    return fit_point_sets(sets, [f"point_sets[{i}]" for i in range(len(sets))], FitOptions(
        prior, concave, max_points, loss, random_state, f_scale, max_nfev, n_probe, n_refine,
        trim_rounds, extent_penalty, outlier_filter, extent_margin, refine, refine_points,
        support))

