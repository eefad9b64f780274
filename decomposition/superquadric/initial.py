"""Where a superquadric fit starts: exponent bounds (shape priors), the starts from the
inertia of the points, and the check that the points have a volume at all."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from graspkb.kb import constants as C

__all__ = ["PRIORS", "check_degenerate", "column_means", "eps_bounds", "initial_starts"]

PRIORS: tuple[str, ...] = tuple(C.SQ_PRIOR_EPS)
# Exponent starts without a prior: the paper's ellipsoid, a boxy one and a pointy-profile,
# square-section one (each a basin the others miss on some shapes).
_REGIMES: tuple[tuple[float, float], ...] = ((1.0, 1.0), (0.3, 0.3), (1.5, 0.3))


def eps_bounds(prior: str | None, concave: bool) -> tuple[NDArray, NDArray]:
    """The exponents' box: the global range or a shape prior's (priors paper Eq. 4).

    Parameters
    ----------
    prior : {None, "cylinder", "box", "sphere"}
        The shape prior (one of :data:`PRIORS`), or None.
    concave : bool
        The global range up to 4.0 (``EPS_CONCAVE_BOUNDS``), else [0.1, 1.9].

    Returns
    -------
    lower, upper : ndarray, shape (2,)
        Bounds on (e1, e2), ``upper > lower``.
    """
    lo_all, hi_all = C.EPS_CONCAVE_BOUNDS if concave else C.EPS_CONVEX_BOUNDS
    if prior is None:
        return np.array([lo_all, lo_all]), np.array([hi_all, hi_all])
    # Priors paper Eq. 4: (λ4, λ5)_shape -/+ (Δ_l, Δ_u), kept inside the global range.
    centre = np.array(C.SQ_PRIOR_EPS[prior])
    lo = np.maximum(centre - np.array(C.SQ_PRIOR_DELTA_LOWER[prior]), lo_all)
    hi = np.minimum(centre + np.array(C.SQ_PRIOR_DELTA_UPPER[prior]), hi_all)
    # A fixed exponent (Δ_l = Δ_u = 0) still needs an open interval for the solver.
    hi = np.maximum(hi, lo + 1e-6)
    return lo, hi


def initial_starts(points: NDArray, prior: str | None, lo_e: NDArray, hi_e: NDArray
                   ) -> list[tuple[NDArray, NDArray, NDArray]]:
    """The fit's starts: core §3.2 (ellipsoid, centroid, inertia axes) with each
    principal axis in turn as the superquadric z, in two exponent regimes.

    Parameters
    ----------
    points : ndarray, shape (n, 3)
        The points to fit (m).
    prior : str or None
        The shape prior: its prototype exponents are the only regime.
    lo_e, hi_e : ndarray, shape (2,)
        The exponent bounds (:func:`eps_bounds`) the starts are clipped into.

    Returns
    -------
    list of (ndarray (3, 3), ndarray (3,), ndarray (2,))
        Per start: the rotation R0, the scales (m) and the exponents.
    """
    centred = points - column_means(points)
    # The inertia axes: eigenvectors of the scatter matrix (those of np.cov, whose own
    # column means and checks cost more than the fit's setup otherwise does).
    ev, vecs = np.linalg.eigh(centred.T @ centred)
    # Scales from the spread along the inertia axes: sqrt(3 var) is exact for the surface
    # of an ellipsoid (var = a^2/3 for points spread over the surface); the variance
    # along eigenvector j is its eigenvalue / n.
    spread = np.sqrt(3.0 * np.maximum(ev / len(points), 1e-12))
    if prior is not None:
        regimes = [np.array(C.SQ_PRIOR_EPS[prior], dtype=float)]
    else:
        regimes = [np.array(e, dtype=float) for e in _REGIMES]
    clipped = [np.minimum(np.maximum(eps, lo_e), hi_e) for eps in regimes]
    handed = np.linalg.det(vecs)
    starts = []
    # z = each axis in turn, (x, y) the other two in order: permutations of parity +, −, +.
    for z_axis, parity in ((2, 1.0), (1, -1.0), (0, 1.0)):
        perm = [k for k in range(3) if k != z_axis] + [z_axis]
        r0 = vecs[:, perm]
        if parity * handed < 0:  # right-handed: flip the first axis
            r0[:, 0] = -r0[:, 0]
        for eps, eps0 in zip(regimes, clipped, strict=True):
            # With e1 = e2 the start is the same shape whichever axis is z: try it once.
            # (Without a prior only for the ellipsoid: the boxy start's three versions
            # lead to different basins often enough to keep.)
            if z_axis != 2 and eps[0] == eps[1] and (prior is not None or eps[0] == 1.0):
                continue
            starts.append((r0, spread[perm], eps0))
    return starts


def column_means(points: NDArray) -> NDArray:
    """Column means of points as one BLAS product (``mean(axis=0)`` reduces along the
    short rows, ~20 times slower on 20 000 points).

    Parameters
    ----------
    points : ndarray, shape (n, 3)
        Points (m).

    Returns
    -------
    ndarray, shape (3,)
        Their centroid (m).
    """
    return np.ones(len(points)) @ points / len(points)


def _scatter(points: NDArray) -> NDArray:
    """Scatter matrix Σ (p − p̄)(p − p̄)ᵀ (3, 3) of (n, 3) points, centred and multiplied
    as contiguous (3, n) rows (broadcasting over the rows of 3 and the (3, n) × (n, 3)
    product of the transposed view are each ~3 times slower on 20 000 points)."""
    # a new C-ordered (3, n) array whatever the layout of `points`: np.ascontiguousarray
    # of the transpose of a Fortran-ordered cloud is a view, and centring it in place
    # moved the caller's cloud
    rows = np.subtract(points.T, column_means(points)[:, None], order="C")
    return np.einsum("in,jn->ij", rows, rows)


def check_degenerate(points: NDArray, rtol: float = 1e-6) -> None:
    """Raise ``ValueError`` for clouds with no volume: identical, collinear or planar.

    Judged from the singular values of the centred cloud relative to the largest: the
    square roots of the eigenvalues of its 3 × 3 scatter matrix (a (3, n) product and a
    3 × 3 eigen-solve instead of an SVD of the whole (n, 3) cloud).

    Parameters
    ----------
    points : ndarray, shape (n, 3)
        Points (m), finite.
    rtol : float
        A singular value at most ``rtol`` times the largest counts as zero.

    Raises
    ------
    ValueError
        All points identical, collinear or planar (the message says which).
    """
    ev = np.linalg.eigvalsh(_scatter(points))[::-1]
    sv = np.sqrt(np.maximum(ev, 0.0))
    if sv[0] <= 1e-12:
        raise ValueError("all points are identical; a superquadric needs a 3-D spread of "
                         "points")
    if sv[1] <= rtol * sv[0]:
        raise ValueError("the points are collinear; a superquadric needs a 3-D spread of "
                         "points")
    if sv[2] <= rtol * sv[0]:
        raise ValueError("the points are planar; a superquadric needs a 3-D spread of points "
                         "(check the cloud is not a single face or a table plane)")
