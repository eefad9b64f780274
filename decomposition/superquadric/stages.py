"""The stages of a superquadric fit (:func:`.fitting.fit_superquadrics`), each one batch.

Every point set (part) is a :class:`PartFit` carried from stage to stage; a stage builds one
:class:`Problem` per set, stacks them into one :class:`.residuals.ResidualBatch` and runs
the batched Levenberg–Marquardt of :mod:`.solver` on all of them at once:

1. :func:`search_stage`: the multi-start search on a seeded subsample;
2. :func:`leader_stage`: the leader continues on all fit points (plain Eq. 19 result, or
   before trimming);
3. :func:`trim_stage`: outlier trimming and refits (robust losses);
4. :func:`radial_stage`: the radial refinement of the leader and its runners-up;

and :func:`results` turns the final states into :class:`.shape.Superquadric` objects with
their diagnostics.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.kb.validation import check_points

from ..cleaning import remove_statistical_outliers
from .initial import check_degenerate, column_means, initial_starts
from .options import FitOptions
from .residuals import ResidualBatch
from .shape import Superquadric
from .solver import LMResult, levenberg_marquardt

__all__ = [
    "PartFit",
    "Problem",
    "leader_stage",
    "open_margins",
    "prepare_part",
    "radial_stage",
    "results",
    "search_stage",
    "stack_problems",
    "trim_stage",
]


@dataclass
class Problem:
    """One set's stage problem: its points, starts and bounds (see :func:`stack_problems`).

    Attributes
    ----------
    points : ndarray, shape (n, 3)
        The points of the stage (m).
    x0 : ndarray, shape (k, 8)
        The starts (a (m), e, t (m)), clipped into the bounds.
    rot0 : ndarray, shape (k, 3, 3)
        Their rotations.
    s0 : ndarray, shape (k,)
        Residual units.
    weight : float
        Extent-row weight.
    lb, ub : ndarray, shape (8,)
        Bounds on x.
    margin : float or ndarray, shape (k, 3)
        Extent margin, or one per start and axis.
    support_weight : float
        Support-row weight (0: no support plane).
    """

    points: NDArray
    x0: NDArray
    rot0: NDArray
    s0: NDArray
    weight: float
    lb: NDArray
    ub: NDArray
    margin: float | NDArray = 0.0
    support_weight: float = 0.0


def stack_problems(problems: list[Problem], radial: bool, dtype: type = np.float64,
                   support: NDArray | None = None
                   ) -> tuple[ResidualBatch, NDArray, NDArray, NDArray, NDArray, NDArray]:
    """One batch of every problem's s starts in all.

    Sets of fewer points than the largest are padded with copies of their first point
    (so the extent rows' maxima and their arg-maxima are those of the set) and masked.

    Parameters
    ----------
    problems : list of Problem
        One per set.
    radial : bool
        Radial residuals instead of Eq. 19's.
    dtype : type
        Precision of the per-point work (``ResidualBatch.dtype``).
    support : ndarray, shape (4,), optional
        The support plane of every set (unit normal, offset in m).

    Returns
    -------
    batch : ResidualBatch
    x0 : ndarray, shape (s, 8)
    rot0 : ndarray, shape (s, 3, 3)
    lb, ub : ndarray, shape (s, 8)
    groups : ndarray of int, shape (s,)
        The set of each start.
    """
    counts = np.array([len(p.x0) for p in problems])
    groups = np.repeat(np.arange(len(problems)), counts)
    x0 = np.concatenate([p.x0 for p in problems])
    rot0 = np.concatenate([p.rot0 for p in problems])
    s0 = np.concatenate([p.s0 for p in problems])
    lb = np.repeat(np.stack([p.lb for p in problems]), counts, axis=0)
    ub = np.repeat(np.stack([p.ub for p in problems]), counts, axis=0)
    margin = np.concatenate([np.broadcast_to(p.margin, (len(p.x0), 3)) for p in problems])
    if len(problems) == 1:
        p = problems[0]
        batch = ResidualBatch(np.ascontiguousarray(p.points.T), s0, p.weight, margin, radial,
                               dtype=dtype, support=support, support_weight=p.support_weight)
        return batch, x0, rot0, lb, ub, groups
    n = max(len(p.points) for p in problems)
    points_t = np.empty((len(x0), 3, n), dtype=dtype)
    mask = np.ones((len(x0), n))
    for p, first in zip(problems, np.cumsum(counts) - counts, strict=True):
        block = slice(first, first + len(p.x0))
        points_t[block, :, :len(p.points)] = p.points.T
        points_t[block, :, len(p.points):] = p.points[0, :, None]
        mask[block, len(p.points):] = 0.0
    weight = np.repeat([p.weight for p in problems], counts)[:, None]
    support_weight = np.repeat([p.support_weight for p in problems], counts)[:, None]
    batch = ResidualBatch(points_t, s0, weight, margin, radial,
                          None if mask.all() else mask, dtype, support, support_weight)
    return batch, x0, rot0, lb, ub, groups


@dataclass
class PartFit:
    """The state of one set's fit between the stages.

    Attributes
    ----------
    all_pts : ndarray, shape (n, 3)
        The set's points (m), after the outlier filter.
    rng : numpy.random.Generator
        The set's subsample generator (seeded by ``random_state``).
    fit_pts : ndarray, shape (m, 3)
        The subsample the Eq. 19 stages fit (m <= ``max_points``).
    extent : float
        The largest coordinate range of ``fit_pts`` (m): the unit of the bounds.
    weight, support_weight : float
        Extent-row and support-row weights (0: off).
    starts : list
        :func:`.initial.initial_starts` of ``fit_pts``.
    search_pts : ndarray, shape (k, 3)
        The multi-start search's subsample.
    two_phase : bool
        The leader continues on ``fit_pts`` after the search (:func:`leader_stage`).
    n_search : int
        The search's iteration cap.
    x, rot : ndarray, shapes (8,) and (3, 3)
        The current state: a (m), e, t (m), and the rotation.
    status, evaluations : int
        The solver's status of the last stage; candidate-evaluations of all stages.
    runners_x, runners_rot : ndarray, shapes (r, 8) and (r, 3, 3)
        The search's runners-up the radial stage also refines.
    kept : ndarray, shape (p, 3)
        The points left by trimming.
    trimmed : int
        How many points trimming dropped.
    points_in : ndarray, shape (q, 3)
        The points of the last stage (the cost of the diagnostics is taken on them).
    """

    all_pts: NDArray
    rng: np.random.Generator
    fit_pts: NDArray
    extent: float
    weight: float
    support_weight: float = 0.0
    starts: list = field(default_factory=list)
    search_pts: NDArray | None = None
    two_phase: bool = False
    n_search: int = 0
    x: NDArray | None = None
    rot: NDArray | None = None
    status: int = 0
    evaluations: int = 0
    runners_x: NDArray | None = None
    runners_rot: NDArray | None = None
    kept: NDArray | None = None
    trimmed: int = 0
    points_in: NDArray | None = None

    def update(self, res: LMResult, k: int | np.integer) -> None:
        """Take candidate ``k`` of a solver result as the current state.

        Parameters
        ----------
        res : LMResult
            A stage's solver result.
        k : int
            The candidate's position in it.
        """
        self.x, self.rot, self.status = res.x[k], res.rot[k], int(res.status[k])


def prepare_part(points: ArrayLike, name: str, opts: FitOptions) -> PartFit:
    """Check one set, filter its outliers and draw its subsamples and starts.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The set's points (m), n ≥ 11.
    name : str
        What error messages call it (``"points"``, ``"point_sets[1]"``).
    opts : FitOptions

    Returns
    -------
    PartFit
    """
    pts = check_points(points, name, min_points=11)
    try:
        check_degenerate(pts)
    except ValueError as exc:
        if name == "points":
            raise
        raise ValueError(f"{name}: {exc}") from None
    if opts.outlier_filter and len(pts) > 4 * C.SQ_OUTLIER_K:
        # Sparse points far from any surface (uniform clutter, sensor flying pixels)
        # are removed by the k-NN rule of decomposition.cleaning before the robust fit.
        keep = remove_statistical_outliers(pts, C.SQ_OUTLIER_K, C.SQ_OUTLIER_STD_RATIO)
        if np.count_nonzero(keep) >= 11:
            pts = pts[keep]
    rng = np.random.default_rng(opts.random_state)
    fit_pts = subsample(pts, opts.max_points, rng)
    extent = float(np.ptp(fit_pts, axis=0).max())
    weight = (C.SQ_EXTENT_WEIGHT * np.sqrt(len(fit_pts)) / extent if opts.extent_penalty
              else 0.0)
    part = PartFit(pts, rng, fit_pts, extent, weight, kept=pts)
    if opts.plane is not None:
        part.support_weight = C.SQ_SUPPORT_WEIGHT * np.sqrt(len(fit_pts)) / extent
    part.starts = initial_starts(fit_pts, opts.prior, opts.eps_lower, opts.eps_upper)
    # The multi-start search runs on a smaller seeded subsample (which basin, not the
    # last digit); the leader then continues on all fit points (for the plain Eq. 19
    # result; the radial refinement, on more points still, does that job otherwise).
    part.search_pts = subsample(fit_pts, C.SQ_SEARCH_POINTS, rng)
    part.two_phase = (len(part.search_pts) < len(fit_pts)
                      and (opts.refine is None or opts.loss != "linear"))
    # Once only the leader is left, the search stops if another stage polishes it.
    finished_later = part.two_phase or opts.refine is not None
    part.n_search = (min(opts.n_probe + C.SQ_CHALLENGER_NFEV, opts.max_nfev) if finished_later
                     else opts.max_nfev)
    return part


def _problem(part: PartFit, points: NDArray, starts: tuple[NDArray, NDArray, NDArray, NDArray],
             opts: FitOptions, radial: bool = False) -> Problem:
    """The problem on ``points`` from ``starts``: (k, 3) scales (m), (k, 2) exponents,
    (k, 3) centres (m), (k, 3, 3) rotations."""
    scale0, eps0, t0, rot0 = starts
    a_lo, a_hi = max(1e-6, 1e-3 * part.extent), 2.0 * part.extent
    scale0 = np.clip(scale0, a_lo, a_hi)
    # Residual unit: sqrt(a1 a2 a3) of the start (Eq. 19) or its mean scale (radial).
    s0 = scale0.mean(axis=1) if radial else np.sqrt(np.prod(scale0, axis=1))
    ext = float(np.ptp(points, axis=0).max())
    centre = column_means(points)
    lb = np.concatenate([[a_lo] * 3, opts.eps_lower, centre - ext])
    ub = np.concatenate([[a_hi] * 3, opts.eps_upper, centre + ext])
    x0 = np.clip(np.concatenate([scale0, eps0, t0], axis=1), lb, ub)
    return Problem(points, x0, rot0, s0, part.weight * ext / part.extent, lb, ub,
                   opts.extent_margin, part.support_weight * ext / part.extent)


def _restart(part: PartFit, points: NDArray, opts: FitOptions) -> Problem:
    """The problem on ``points`` from the part's current state."""
    x = part.x
    return _problem(part, points, (x[None, :3], x[None, 3:5], x[None, 5:8], part.rot[None]),
                    opts)


def _solve(parts: list[PartFit], problems: list[Problem], budgets: list[int],
           opts: FitOptions, radial: bool = False, **solver: Any
           ) -> tuple[LMResult, ResidualBatch, NDArray]:
    """One batched solve of the sets' problems; counts each set's evaluations."""
    dtype = np.float32 if C.SQ_FLOAT32 else np.float64
    batch, x0, rot0, lb, ub, groups = stack_problems(problems, radial, dtype, opts.plane)
    res = levenberg_marquardt(batch, x0, rot0, lb, ub, budgets, groups=groups, **solver)
    for part, evaluations in zip(parts, res.evaluations, strict=True):
        part.evaluations += int(evaluations)
    return res, batch, groups


def search_stage(parts: list[PartFit], opts: FitOptions) -> None:
    """Stage 1: the multi-start search of every set; sets each part's leader and the
    runners-up the radial stage also refines.

    Parameters
    ----------
    parts : list of PartFit
        Updated in place.
    opts : FitOptions
    """
    problems = [_problem(p, p.search_pts, (np.stack([s[1] for s in p.starts]),
                                           np.stack([s[2] for s in p.starts]),
                                           np.tile(column_means(p.search_pts),
                                                   (len(p.starts), 1)),
                                           np.stack([s[0] for s in p.starts])), opts)
                for p in parts]
    res, batch, groups = _solve(parts, problems, [p.n_search for p in parts], opts,
                                schedule=opts.schedule, exact_rms=C.SQ_EXACT_RMS,
                                **opts.robust)
    for g, part in enumerate(parts):
        alive = np.flatnonzero((groups == g) & (res.status >= 0))
        ranked = alive[np.argsort(res.cost[alive] * batch.s0[alive] ** 2)]
        k = ranked[0]
        part.update(res, k)
        # The runners-up the radial stage also refines (in the same batch): a search
        # stopped at its budget can rank the right basin second (a short, wide open slice).
        runners = (ranked[1:C.SQ_RADIAL_CANDIDATES]
                   if opts.refine is not None and opts.loss == "linear" and res.status[k] != 3
                   else ranked[:0])
        part.runners_x, part.runners_rot = res.x[runners], res.rot[runners]


def leader_stage(parts: list[PartFit], opts: FitOptions) -> None:
    """Stage 2: the leader of each ``two_phase`` part continues on all its fit points.

    Parameters
    ----------
    parts : list of PartFit
        Updated in place.
    opts : FitOptions
    """
    two = [p for p in parts if p.two_phase]
    if not two:
        return
    res, _, _ = _solve(two, [_restart(p, p.fit_pts, opts) for p in two],
                       [max(opts.max_nfev - p.n_search, 1) for p in two], opts,
                       exact_rms=C.SQ_EXACT_RMS, **opts.robust)
    for g, part in enumerate(two):
        part.update(res, g)


def _trim(part: PartFit, opts: FitOptions) -> bool:
    """Drop the part's points beyond median + 3 MAD of the radial distance; False when
    that removes too few (or leaves too few) to refit."""
    sq = Superquadric(part.x[:3], (part.x[3], part.x[4]), part.x[5:8], part.rot)
    dist = sq.radial_distance(part.all_pts)
    med = float(np.median(dist))
    mad = 1.4826 * float(np.median(np.abs(dist - med)))
    tau = med + 3.0 * max(mad, C.SQ_TRIM_MIN_SPREAD * float(np.mean(sq.scale)))
    inliers = dist <= tau
    if np.count_nonzero(~inliers) <= C.SQ_TRIM_MIN_FRACTION * len(part.all_pts):
        return False
    if np.count_nonzero(inliers) < 11:
        return False
    part.trimmed = int(np.count_nonzero(~inliers))
    part.kept = part.all_pts[inliers]
    part.fit_pts = subsample(part.kept, opts.max_points, part.rng)
    return True


def trim_stage(parts: list[PartFit], opts: FitOptions) -> None:
    """Stage 3, robust losses only: outlier rejection.

    Points whose radial distance is beyond median + 3 robust standard deviations (MAD) of
    the current fit are dropped and the fit repeated from it, while that removes a
    noticeable share of the points (clean clouds stop at once), at most
    ``opts.trim_rounds`` times.

    Parameters
    ----------
    parts : list of PartFit
        Updated in place.
    opts : FitOptions
    """
    trimming = parts if opts.loss != "linear" else []
    for _ in range(opts.trim_rounds):
        refit = [part for part in trimming if _trim(part, opts)]
        if not refit:
            break
        res, _, _ = _solve(refit, [_restart(p, p.fit_pts, opts) for p in refit],
                           [opts.max_nfev] * len(refit), opts, **opts.robust)
        for g, part in enumerate(refit):
            part.update(res, g)
        trimming = refit


def radial_stage(parts: list[PartFit], opts: FitOptions) -> None:
    """Stage 4: the radial refinement of each part's leader and runners-up in one batch,
    the lowest radial cost winning (``refine="radial"``).

    More points here than in the multi-start search: with noise, the radial stage's
    accuracy is limited by the sample size (benchmark, noisy clouds: 300 -> 1000 points
    lifts the median IoU 0.979 -> 0.988 for ~5 % more time a fit).

    Parameters
    ----------
    parts : list of PartFit
        Updated in place (``points_in`` too).
    opts : FitOptions
    """
    problems = []
    for part in parts:
        part.points_in = subsample(part.kept, max(opts.max_points, opts.refine_points),
                                   part.rng)
        xs = np.vstack([part.x[None], part.runners_x])
        rots = np.concatenate([part.rot[None], part.runners_rot])
        problem = _problem(part, part.points_in, (xs[:, :3], xs[:, 3:5], xs[:, 5:8], rots),
                           opts, radial=True)
        problem.margin = open_margins(part.points_in, xs, rots, opts.extent_margin)
        problems.append(problem)
    res, batch, groups = _solve(parts, problems,
                                [min(opts.max_nfev, C.SQ_REFINE_NFEV)] * len(parts), opts,
                                radial=True, loss=opts.loss, f_scale=opts.f_scale / 2.0,
                                schedule=((C.SQ_RADIAL_RACE_NFEV, 1),),
                                exact_rms=C.SQ_REFINE_EXACT_RMS)
    for g, part in enumerate(parts):
        members = np.flatnonzero(groups == g)
        part.update(res, members[np.argmin(res.cost[members] * batch.s0[members] ** 2)])


def results(parts: list[PartFit], elapsed: float) -> list[Superquadric]:
    """The parts' final states as superquadrics with their diagnostics.

    Parameters
    ----------
    parts : list of PartFit
        After the last stage (``points_in`` set).
    elapsed : float
        The fit's wall time (s), every part's ``diagnostics["time"]``.

    Returns
    -------
    list of Superquadric
        One per part, in order.
    """
    # Eq. 19 at the returned parameters (m^3), on the points of each set's last stage:
    # every set in one (padded, masked) evaluation.
    n_max = max(len(part.points_in) for part in parts)
    points_t = np.empty((len(parts), 3, n_max))
    mask = np.zeros((len(parts), n_max))
    for i, part in enumerate(parts):
        m = len(part.points_in)
        points_t[i, :, :m] = part.points_in.T
        points_t[i, :, m:] = part.points_in[0, :, None]
        mask[i, :m] = 1.0
    eq19 = ResidualBatch(points_t, np.ones(len(parts)), mask=mask)
    r = eq19.evaluate(np.stack([part.x for part in parts]),
                      np.stack([part.rot for part in parts]), jac=False)[0]
    costs = np.einsum("ij,ij->i", r, r)
    out = []
    for part, cost in zip(parts, costs, strict=True):
        diagnostics: dict[str, Any] = {}  # filled below (one validated Superquadric a part)
        sq = Superquadric(part.x[:3], (part.x[3], part.x[4]), part.x[5:8], part.rot,
                          diagnostics)
        rms = float(np.sqrt(np.mean(sq.radial_distance(part.fit_pts) ** 2)))
        diagnostics.update({
            "cost": float(cost),
            "iterations": part.evaluations,
            "rms": rms,
            "time": elapsed,
            "n_points": len(part.fit_pts),
            "restarts": len(part.starts),
            "trimmed": part.trimmed,
            "status": part.status,
            "points_centroid": column_means(part.all_pts).tolist(),
        })
        out.append(sq)
    return out


def open_margins(points: NDArray, x: NDArray, rot: NDArray, margin: float) -> NDArray:
    """Extent-bound margin per candidate and local axis: μ (1 − w_k), w_k the width of
    the data at its reach along axis k.

    The margin lets a scale pass the points' reach where a sampled surface misses its
    true extreme: the tip of a rounded or pointy end, whose cross-section shrinks to a
    point (w → 0, margin μ). Where the data is as wide at its reach as the shape is —
    a flat face, or the open cut of a segmented slice, whose rim lies on the side at
    the cut — the reach is the extent itself (w → 1, margin 0): a slice of a cylinder
    would otherwise grow past its cut by the margin, because the rounded edges of
    e1 ≥ 0.1 fit the rim better when they lie beyond it. w_k is the largest normalised
    cross-section radius, sqrt(Σ_j≠k (l_j / a_j)²) capped at 1, of the points within
    ``SQ_REACH_BAND`` of the reach (the superquadric's own cross-section there is
    ~0.3 for an ellipsoid, ~1 for a box or cylinder).

    Parameters
    ----------
    points : ndarray, shape (n, 3)
        The data (m).
    x : ndarray, shape (k, ≥ 8)
        The candidates' states (a (m), e, t (m)).
    rot : ndarray, shape (k, 3, 3)
        Their rotations.
    margin : float
        μ, the largest margin (fraction of the reach).

    Returns
    -------
    ndarray, shape (k, 3)
        The margin per candidate and local axis.
    """
    # Local coordinates (k, 3, n), reductions along the points (contiguous).
    local = np.matmul(rot.transpose(0, 2, 1), points.T - x[:, 5:8, None])
    rel = np.abs(local) / x[:, :3, None]
    near = rel >= (1.0 - C.SQ_REACH_BAND) * rel.max(axis=2, keepdims=True)  # per axis k
    sq = rel * rel
    others = sq[:, [1, 0, 0]] + sq[:, [2, 2, 1]]                      # Σ_j≠k (l_j / a_j)²
    width = np.sqrt(np.where(near, others, 0.0).max(axis=2))
    return margin * (1.0 - np.minimum(width, 1.0))


def subsample(points: NDArray, n: int, rng: np.random.Generator) -> NDArray:
    """A subsample without replacement.

    Parameters
    ----------
    points : ndarray, shape (m, 3)
        Points (m).
    n : int
        The most to keep.
    rng : numpy.random.Generator
        Draws the subsample (not advanced when ``m <= n``).

    Returns
    -------
    ndarray, shape (min(m, n), 3)
        ``points`` itself when ``m <= n``, else ``n`` of them.
    """
    if len(points) <= n:
        return points
    return points[rng.choice(len(points), size=n, replace=False)]
