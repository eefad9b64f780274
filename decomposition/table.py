"""The table under an object: RANSAC plane segmentation, the check that a plane is a table
(not a face of the object), its removal, and the frame that levels a scan on it.

:func:`segment_plane` finds the dominant plane; :func:`remove_table` keeps what lies
above it; :func:`table_problem` says why a plane is not the table under the object;
:func:`find_table` is the search :func:`~decomposition.cleaning.clean_cloud` runs (a
horizontal plane first in a world-frame cloud, rejected planes left out of the next
search); :func:`table_frame` is the rigid transform into DESIGN.md's table frame (z up,
the table at z = 0).

Units are metres; tolerances are in :mod:`kb.constants` (decomposition section).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb.constants import (
    COLLINEAR_RTOL,
    PLANE_DISTANCE_THRESHOLD,
    PLANE_MIN_POINTS,
    PLANE_RANSAC_ITERATIONS,
    PLANE_RANSAC_SCORE_POINTS,
    ROBOT_VIEW_DIRECTION,
    TABLE_CLEAR_MIN_FRACTION,
    TABLE_FOOTPRINT_MARGIN,
    TABLE_FOOTPRINT_QUANTILE,
    TABLE_MAX_BELOW_FRACTION,
    TABLE_MAX_NOISE,
    TABLE_MAX_TILT,
    TABLE_MIN_SIDES,
    TABLE_NOISE_SIGMAS,
    TABLE_PLANE_ATTEMPTS,
    TABLE_SIDE_MIN_FRACTION,
    TABLE_STRAY_FACTOR,
)
from graspkb.kb.validation import check_points, check_positive, check_positive_int

__all__ = [
    "find_table",
    "remove_table",
    "segment_plane",
    "signed_distance",
    "table_frame",
    "table_problem",
]

Points = NDArray[np.float64]
Mask = NDArray[np.bool_]

# RANSAC stops early once this probability of having drawn one all-inlier sample is reached
# (Fischler & Bolles 1981, the adaptive iteration count).
_RANSAC_CONFIDENCE = 0.999
# Hypotheses are drawn and scored in batches of this many (one matrix product each; 16 x 3
# x 4096 stays under OpenBLAS's threading threshold). Adaptive RANSAC on a tabletop scene
# usually stops after the first batch.
_RANSAC_BATCH = 16
# Least-squares refits of the RANSAC plane on its inliers, on at most this many of them
# (an even subset: the plane error from 20 000 points of 1 mm noise is ~1e-5 m).
_PLANE_REFITS = 3
_PLANE_REFIT_POINTS = 20000
# The table check's footprint quantiles are taken on an even subset of at most this many of
# the points above the plane.
_TABLE_FOOTPRINT_POINTS = 20000


# --------------------------------------------------------------------------- planes


def _centroid_scatter(points: Points) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centroid (3,) and scatter matrix (3, 3) of the centred points. Column sums: numpy's
    axis-0 reduction over (n, 3) is several times slower."""
    centroid = np.array([points[:, j].sum() for j in range(3)]) / len(points)
    centered = points - centroid
    return centroid, centered.T @ centered


def signed_distance(points: Points, plane: NDArray[np.float64]) -> NDArray[np.float64]:
    """Signed distance a x + b y + c z + d of each point to a plane.

    Written out rather than ``points @ n``: OpenBLAS threads an (n, 3) product, and on a
    shared machine waiting for the second thread costs more than the product.

    Parameters
    ----------
    points : ndarray, shape (n, 3)
        Points (m).
    plane : ndarray, shape (4,)
        (a, b, c, d), unit normal (a, b, c), d in m.

    Returns
    -------
    ndarray, shape (n,)
        Distances (m), positive on the normal's side.
    """
    a, b, c, d = plane
    out = points[:, 0] * a
    out += points[:, 1] * b
    out += points[:, 2] * c
    out += d
    return out


def _spread(points: Points) -> NDArray[np.float64]:
    """Principal standard deviations (3,), ascending (0 for a degenerate direction)."""
    values = np.linalg.eigvalsh(_centroid_scatter(points)[1] / len(points))
    return np.sqrt(np.clip(values, 0.0, None)) + np.array([0.0, 0.0, np.finfo(float).tiny])


def _plane_fit(points: Points) -> NDArray[np.float64]:
    """Least-squares plane through points (total least squares: the normal is the
    direction of least variance), as (a, b, c, d) with unit (a, b, c)."""
    centroid, scatter = _centroid_scatter(points)
    _, vectors = np.linalg.eigh(scatter)
    normal = vectors[:, 0]
    return np.append(normal, -normal @ centroid)


def _orient(plane: NDArray[np.float64], direction: NDArray[np.float64] | None) -> NDArray[
        np.float64]:
    """Flip the plane so its normal points along ``direction`` (or, without one, so the
    normal's largest component is positive: deterministic)."""
    normal = plane[:3]
    ref = normal[np.argmax(np.abs(normal))] if direction is None else normal @ direction
    return -plane if ref < 0 else plane


def segment_plane(
    points: ArrayLike,
    threshold: float = PLANE_DISTANCE_THRESHOLD,
    *,
    max_iterations: int = PLANE_RANSAC_ITERATIONS,
    score_points: int = PLANE_RANSAC_SCORE_POINTS,
    axis: ArrayLike | None = None,
    max_angle: float | None = None,
    random_state: int | None = 0,
) -> tuple[NDArray[np.float64], Mask]:
    """Find the dominant plane with RANSAC and refine it by least squares on its inliers.

    Hypotheses (planes through three random points) are drawn in batches and scored on a
    random subset of ``score_points`` points in one matrix product; the best is refit
    (total least squares) on all its inliers, ``_PLANE_REFITS`` times.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Metres, finite, not all collinear.
    threshold : float
        Inlier distance to the plane, metres.
    max_iterations : int
        Upper bound on hypotheses; drawing stops earlier once one all-inlier sample has
        been drawn with probability 0.999 (adaptive RANSAC).
    score_points : int
        Size of the scoring subset.
    axis : array_like, shape (3,), optional
        With ``max_angle``: only planes whose normal is within ``max_angle`` of ``axis``
        (either sign) are accepted. Also orients the returned normal along ``axis``.
    max_angle : float, optional
        Radians.
    random_state : int or None
        Seed.

    Returns
    -------
    plane : ndarray, shape (4,)
        ``(a, b, c, d)`` with unit normal ``(a, b, c)``: ``a x + b y + c z + d = 0``.
        The normal points along ``axis`` if given, else its largest component is positive.
    inliers : ndarray of bool, shape (n,)
        Points within ``threshold`` of the plane.

    Raises
    ------
    ValueError
        Fewer than 3 points, collinear points, bad parameters, or no plane with 3 inliers.
    """
    pts = check_points(points, min_points=PLANE_MIN_POINTS, what="a plane fit")
    threshold = check_positive(threshold, "threshold", " (inlier distance in metres)")
    max_iterations = check_positive_int(max_iterations, "max_iterations")
    score_points = check_positive_int(score_points, "score_points")
    direction, cos_limit = _normal_cone(axis, max_angle)

    rng = np.random.default_rng(random_state)
    n = len(pts)
    # Scoring subset drawn with replacement (a repeat only weighs a point twice).
    sample = pts if n <= score_points else pts[rng.integers(0, n, score_points)]

    # Collinear (or coincident) points have no unique plane: the 2nd principal spread is 0.
    # A subset that spans a plane proves the whole cloud does; only check all otherwise.
    spread = _spread(sample)
    if spread[1] <= COLLINEAR_RTOL * spread[2] and len(sample) < n:
        spread = _spread(pts)
    if spread[1] <= COLLINEAR_RTOL * spread[2]:
        raise ValueError(f"the {len(pts)} points are collinear or coincident, so no plane "
                         "fits them; pass a cloud that spans two directions")
    degenerate = (spread[2] * 1e-6) ** 2  # |cross| below this: collinear triple
    best_count, best_plane = _ransac(sample, threshold, max_iterations, direction, cos_limit,
                                     degenerate, rng)
    if best_plane is None or best_count < 3:
        hint = (" within max_angle of axis" if cos_limit > -1.0 else "")
        raise ValueError(f"no plane{hint} with at least 3 inliers within threshold="
                         f"{threshold:g} m; increase threshold or max_iterations")
    plane, inliers = _refine_plane(pts, best_plane, threshold, direction, cos_limit)
    return _orient(plane, direction), inliers


def _normal_cone(axis: ArrayLike | None, max_angle: float | None
                 ) -> tuple[NDArray[np.float64] | None, float]:
    """:func:`segment_plane`'s ``axis`` as a unit vector (or None) and the cosine of
    ``max_angle`` (-1: no limit)."""
    direction = None
    cos_limit = -1.0
    if axis is not None:
        direction = np.asarray(axis, dtype=np.float64)
        norm = np.linalg.norm(direction) if direction.shape == (3,) else 0.0
        if not norm > 0:
            raise ValueError(f"axis must be a non-zero 3-vector, got {axis!r}")
        direction = direction / norm
        if max_angle is not None:
            if not 0 <= float(max_angle) <= np.pi / 2:
                raise ValueError(f"max_angle must be in [0, pi/2] radians, got {max_angle!r}")
            cos_limit = float(np.cos(max_angle))
    elif max_angle is not None:
        raise ValueError("max_angle needs axis (the direction the normal is compared with)")
    return direction, cos_limit


def _ransac(sample: Points, threshold: float, max_iterations: int,
            direction: NDArray[np.float64] | None, cos_limit: float, degenerate: float,
            rng: np.random.Generator) -> tuple[int, NDArray[np.float64] | None]:
    """Adaptive RANSAC on the scoring sample (m, 3): the best plane through three of its
    points and its inlier count, hypotheses drawn and scored in batches; triples whose
    cross product is shorter than ``degenerate`` (collinear) or whose normal is outside
    the cone of ``direction`` are skipped."""
    m = len(sample)
    best_count, best_plane = 0, None
    drawn, needed = 0, max_iterations
    while drawn < min(needed, max_iterations):
        batch = min(_RANSAC_BATCH, max_iterations - drawn)
        drawn += batch
        tri = sample[rng.integers(0, m, size=(batch, 3))]  # (h, 3, 3)
        normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        norms = np.linalg.norm(normals, axis=1)
        ok = norms > degenerate
        normals[ok] /= norms[ok, None]
        if direction is not None and cos_limit > -1.0:
            ok &= np.abs(normals @ direction) >= cos_limit
        if not ok.any():
            continue
        normals = normals[ok]
        offsets = -np.einsum("ij,ij->i", normals, tri[ok, 0])
        distance = sample @ normals.T  # (m, h)
        distance += offsets
        np.abs(distance, out=distance)
        counts = np.add.reduce(distance <= threshold, axis=0, dtype=np.int64)
        top = int(np.argmax(counts))
        if counts[top] > best_count:
            best_count = int(counts[top])
            best_plane = np.append(normals[top], offsets[top])
            w = best_count / m
            if w >= 1.0:
                needed = 0
            else:
                needed = int(np.ceil(np.log(1 - _RANSAC_CONFIDENCE)
                                     / np.log(max(1 - w**3, 1e-12))))
    return best_count, best_plane


def _refine_plane(pts: Points, plane: NDArray[np.float64], threshold: float,
                  direction: NDArray[np.float64] | None, cos_limit: float
                  ) -> tuple[NDArray[np.float64], Mask]:
    """Refit a RANSAC plane by least squares on its inliers among all points, at most
    ``_PLANE_REFITS`` times (kept inside the normal cone); the plane and its inliers."""
    inliers = np.abs(signed_distance(pts, plane)) <= threshold
    for _ in range(_PLANE_REFITS):
        if np.count_nonzero(inliers) < 3:
            break
        index = np.flatnonzero(inliers)
        if len(index) > _PLANE_REFIT_POINTS:  # an even subset is as good for 3 numbers
            index = index[::-(-len(index) // _PLANE_REFIT_POINTS)]
        refit = _plane_fit(pts[index])
        if direction is not None and cos_limit > -1.0 and abs(refit[:3] @ direction) < cos_limit:
            break  # keep the constrained RANSAC plane
        new_inliers = np.abs(signed_distance(pts, refit)) <= threshold
        if np.count_nonzero(new_inliers) < 3:
            break
        plane = refit
        if np.array_equal(new_inliers, inliers):
            break
        inliers = new_inliers
    return plane, inliers


def remove_table(
    points: ArrayLike,
    threshold: float = PLANE_DISTANCE_THRESHOLD,
    *,
    up: ArrayLike | None = None,
    max_tilt: float | None = None,
    min_height: float | None = None,
    random_state: int | None = 0,
    **ransac: Any,
) -> tuple[Mask, NDArray[np.float64]]:
    """Find the support plane with RANSAC and keep the points above it, on the object side.

    The core paper (Section 5.1) removes the table top with RANSAC before decomposition;
    this also drops whatever lies below the table (legs, floor).

    Parameters
    ----------
    points : array_like, shape (n, 3)
    threshold : float
        Inlier half-width of the table band, metres.
    up : array_like, shape (3,), optional
        The object side. Without it, the side of the plane holding more of the points off
        the plane (the object, in a tabletop scene).
    max_tilt : float, optional
        Radians: accept only planes whose normal is within this angle of ``up``.
    min_height : float, optional
        Metres above the plane a point must be to be kept; ``threshold`` by default.
    random_state : int or None
    **ransac
        Passed to :func:`segment_plane` (``max_iterations``, ``score_points``).

    Returns
    -------
    keep : ndarray of bool, shape (n,)
        Points strictly more than ``min_height`` above the plane.
    plane : ndarray, shape (4,)
        The table plane, its unit normal pointing to the object side.
    """
    pts = check_points(points, min_points=3, what="table removal")
    if max_tilt is not None and up is None:
        raise ValueError("max_tilt needs up (the direction the table normal is compared with)")
    plane, inliers = segment_plane(pts, threshold, axis=up, max_angle=max_tilt,
                                   random_state=random_state, **ransac)
    height = signed_distance(pts, plane)
    if up is None:
        above = np.count_nonzero(height[~inliers] > 0)
        below = np.count_nonzero(height[~inliers] < 0)
        if below > above:
            plane, height = -plane, -height
    min_height = threshold if min_height is None else float(min_height)
    if not np.isfinite(min_height) or min_height < 0:
        raise ValueError(f"min_height must be >= 0 metres, got {min_height!r}")
    return height > min_height, plane


def _noise_margin(height: NDArray[np.float64], threshold: float) -> float:
    """How far off a plane a point must be to be clearly off it, metres: ``threshold``, or
    ``TABLE_NOISE_SIGMAS`` sigma of the plane's Gaussian noise when that is wider.

    A table has nothing under it, so its points below the plane are its noise alone: sigma
    is the one whose normal distribution puts as many points between ``-threshold`` and
    ``-W`` (``W = TABLE_NOISE_SIGMAS * TABLE_MAX_NOISE``) as observed for each point
    between ``-threshold`` and the plane (inverted on a grid). Below the plane, more than
    noise of ``TABLE_MAX_NOISE`` puts there is material (a cut through the object), not
    noise; and the margin must leave above it at least ``TABLE_CLEAR_MIN_FRACTION`` of the
    points above the band that are not noise (the noise above is as much as below): else
    the object lies within it (a slice near the top of a lying object) and the band is the
    margin.

    Parameters
    ----------
    height : ndarray, shape (n,)
        Signed distances to the plane, metres, positive on the object side.
    threshold : float
        The inlier half-width, metres.
    """
    window = TABLE_NOISE_SIGMAS * TABLE_MAX_NOISE
    if window <= threshold:
        return threshold
    n_band = int(np.count_nonzero((height >= -threshold) & (height < 0.0)))
    n_tail = int(np.count_nonzero((height >= -window) & (height < -threshold)))
    if n_tail == 0 or n_band == 0:
        return threshold
    sigma = np.linspace(TABLE_MAX_NOISE, threshold / 8.0, 256)  # decreasing: ratio falls
    cdf = np.vectorize(math.erf)
    band = cdf(threshold / sigma / math.sqrt(2.0))  # 2 Phi - 1 at the band edge
    tail = cdf(window / sigma / math.sqrt(2.0)) - band
    ratio = n_tail / n_band
    if ratio > tail[0] / band[0]:
        return threshold  # wider than sensor noise: material below the plane
    sig = float(np.interp(ratio, (tail / band)[::-1], sigma[::-1]))
    margin = max(threshold, TABLE_NOISE_SIGMAS * sig)
    n_object = int(np.count_nonzero(height > threshold)) - n_tail
    if np.count_nonzero(height > margin) < TABLE_CLEAR_MIN_FRACTION * n_object:
        return threshold
    return margin


def _footprint(pts: Points, plane: NDArray[np.float64], above: Mask
               ) -> list[tuple[NDArray[np.float64], float, float]]:
    """The object's footprint on a plane: per in-plane axis, every point's coordinate and
    the ``(lo, hi)`` range of the points ``above`` it, between the
    ``TABLE_FOOTPRINT_QUANTILE`` quantiles (so that the few points of a large table's noise
    beyond the margin do not stretch it over the table), grown by
    ``TABLE_FOOTPRINT_MARGIN``."""
    normal = plane[:3] / np.linalg.norm(plane[:3])
    u = np.cross(normal, np.eye(3)[int(np.argmin(np.abs(normal)))])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    step = max(1, int(np.count_nonzero(above)) // _TABLE_FOOTPRINT_POINTS)
    out = []
    for axis in (u, v):
        coord = signed_distance(pts, np.append(axis, 0.0))  # column ops, no BLAS threads
        sample = coord[above][::step]
        lo = float(np.quantile(sample, TABLE_FOOTPRINT_QUANTILE)) - TABLE_FOOTPRINT_MARGIN
        hi = float(np.quantile(sample, 1.0 - TABLE_FOOTPRINT_QUANTILE)) + \
            TABLE_FOOTPRINT_MARGIN
        out.append((coord, lo, hi))
    return out


def _object_side(height: NDArray[np.float64], threshold: float, margin: float,
                 inside: Mask | None) -> Mask:
    """The points a table removal keeps, from :func:`_table_check`'s heights, noise margin
    and footprint: beyond ``threshold`` above the plane, and, when the table's noise is
    wider than that (:func:`_noise_margin`), outside the object's footprint only those
    beyond ``TABLE_STRAY_FACTOR`` times the noise margin (the noise all over the table is
    not the object; the object's own points near the table, inside the footprint, are
    kept)."""
    keep = height > threshold
    if margin > threshold:
        beyond = height > TABLE_STRAY_FACTOR * margin
        keep &= beyond if inside is None else (inside | beyond)
    return keep


def table_problem(points: ArrayLike, plane: ArrayLike,
                  threshold: float = PLANE_DISTANCE_THRESHOLD) -> str:
    """Why a plane is not the table under the object, or ``""`` when it may be.

    A table top has nothing just under it, and it surrounds what stands on it. "Above" and
    "below" mean clearly off the plane: beyond ``threshold``, or, when the points below the
    plane are Gaussian noise of at most ``TABLE_MAX_NOISE``, beyond ``TABLE_NOISE_SIGMAS``
    times it (:func:`_noise_margin`), so that a noisy table's points just outside the band,
    on both sides of it and all over it, count as neither. Checked (thresholds in
    :mod:`kb.constants`, with what they were measured on):

    - of the points within the object's height of the plane (the highest point above it),
      more lie above it (on the normal's side) than below it (the rule :func:`remove_table`
      orients a plane by when it is not told where up is; a floor farther down does not
      count);
    - of the points below the plane, under the object's footprint (the box, in the plane,
      of the points above it between the ``TABLE_FOOTPRINT_QUANTILE`` quantiles, grown by
      ``TABLE_FOOTPRINT_MARGIN``) and within its height, at most
      ``TABLE_MAX_BELOW_FRACTION`` of the number above (a floor or table legs lie farther
      down);
    - its inliers reach beyond that footprint on at least ``TABLE_MIN_SIDES`` of its four
      sides, each with at least ``TABLE_SIDE_MIN_FRACTION`` of the inliers.

    A face of the object (what RANSAC finds in a cloud whose table is already removed, or
    cropped too tightly) fails one of them.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Metres, finite.
    plane : array_like, shape (4,)
        ``(a, b, c, d)``, unit normal pointing to the object side (as :func:`remove_table`
        returns it).
    threshold : float
        The inlier half-width of the plane, metres.

    Returns
    -------
    str
        A short reason ("its points lie in the object's footprint", …) or ``""``.
    """
    pts = check_points(points, min_points=1, what="the table check")
    return _table_check(pts, np.asarray(plane, dtype=np.float64), threshold)[0]


def _table_check(pts: Points, pl: NDArray[np.float64], threshold: float,
                 height: NDArray[np.float64] | None = None
                 ) -> tuple[str, NDArray[np.float64], float, Mask | None]:
    """:func:`table_problem`'s reason, with what the table's removal then uses: the points'
    heights above the plane (``height`` when the caller has them), the noise margin and the
    object's footprint (a mask of the points inside it; None when nothing stands on the
    plane)."""
    if height is None:
        height = signed_distance(pts, pl)
    inliers = np.abs(height) <= threshold
    clear = _noise_margin(height, threshold)
    above = height > clear
    n_above = int(np.count_nonzero(above))
    # Below counts within the object's height only (a floor lies farther down); with nothing
    # above, every point below (the plane is the object's top).
    reach = float(height[above].max()) if n_above else np.inf
    under = (height < -clear) & (height >= -reach)
    n_under = int(np.count_nonzero(under))
    if n_under > n_above:
        return (f"more of the points off it lie below it than above ({n_under} against "
                f"{n_above}): the object's top, not a table under it", height, clear, None)
    if n_above == 0:
        return "", height, clear, None  # only a plane: the caller says nothing stands on it
    n_inliers = int(np.count_nonzero(inliers))
    need = max(1.0, TABLE_SIDE_MIN_FRACTION * n_inliers)
    inside = np.ones(len(pts), dtype=bool)
    sides = 0
    for coord, lo, hi in _footprint(pts, pl, above):
        inside &= (coord >= lo) & (coord <= hi)
        in_coord = coord[inliers]
        sides += int(np.count_nonzero(in_coord < lo) >= need)
        sides += int(np.count_nonzero(in_coord > hi) >= need)
    n_below = int(np.count_nonzero(under & inside))
    if n_below > TABLE_MAX_BELOW_FRACTION * n_above:
        return (f"points lie on both sides of it under the object ({n_above} above, "
                f"{n_below} below): it cuts through the object", height, clear, inside)
    if sides < TABLE_MIN_SIDES:
        return (f"its points do not surround the object (they reach beyond its footprint on "
                f"{sides} of 4 sides, a table on at least {TABLE_MIN_SIDES}): a face of the "
                "object", height, clear, inside)
    return "", height, clear, inside


def find_table(pts: Points, threshold: float, level: bool, random_state: int | None
               ) -> tuple[Mask | None, NDArray[np.float64] | None, str]:
    """The table plane of :func:`~decomposition.cleaning.clean_cloud`: ``(keep, plane,
    "")``, or, when none of the first ``TABLE_PLANE_ATTEMPTS`` planes is a table, ``(None,
    the first plane or None, why the first is not)``.

    A world-frame cloud (``level`` False; DESIGN.md: z up) has a horizontal table: a plane
    within ``TABLE_MAX_TILT`` of +z is searched first (oriented up), then, when RANSAC's
    triples find none (a table that is a small share of the points), the dominant plane,
    which is then rejected unless horizontal. A sensor-frame cloud may have its table in any
    direction; its plane is oriented to the side holding more of the points. A rejected
    plane's inliers are left out of the next search (the object's face or top that
    outnumbers a tightly cropped table), with their noise margin (that of
    :func:`table_problem`: a noisy face's points off the band would make the next planes),
    but :func:`table_problem` runs on all the points.

    Parameters
    ----------
    pts : ndarray, shape (n, 3)
        The cloud (m), finite.
    threshold : float
        The planes' inlier half-width (m).
    level : bool
        The cloud is in a sensor frame (any table direction), not the world frame.
    random_state : int or None
        Seed of the RANSAC draws.

    Returns
    -------
    keep : ndarray of bool, shape (n,), or None
        The points above the table (None: no table).
    plane : ndarray, shape (4,), or None
        The table plane (unit normal to the object side, offset m), or the first plane
        found when it is not a table (None: no plane at all).
    problem : str
        Why the first plane is not a table; "" when ``plane`` is the table.
    """
    up = np.array([0.0, 0.0, 1.0])
    remaining = np.ones(len(pts), dtype=bool)
    first_plane, first_problem = None, ""
    for attempt in range(TABLE_PLANE_ATTEMPTS):
        if np.count_nonzero(remaining) < PLANE_MIN_POINTS:
            break
        sub = pts[remaining]
        plane = None
        try:
            if not level:
                try:
                    plane, _ = segment_plane(sub, threshold, axis=up, max_angle=TABLE_MAX_TILT,
                                             random_state=random_state)
                except ValueError as exc:
                    if not str(exc).startswith("no plane within max_angle"):
                        raise
            if plane is None:
                plane, _ = segment_plane(sub, threshold, random_state=random_state)
        except ValueError:
            if attempt == 0:
                raise  # too few or collinear points: the caller's error, as before
            break  # the rest holds no plane: the first one's reason stands
        height = signed_distance(pts, plane)
        tilt = float(np.degrees(np.arccos(min(1.0, abs(float(plane[2]))))))
        if not level and tilt > np.degrees(TABLE_MAX_TILT):
            problem = (f"no plane within {np.degrees(TABLE_MAX_TILT):.0f} deg of horizontal: "
                       f"the dominant one is {tilt:.0f} deg from it")
            margin = _noise_margin(height, threshold)
        else:
            if (plane[:3] @ up < 0) if not level else (
                    np.count_nonzero(height < -threshold) > np.count_nonzero(height > threshold)):
                plane, height = -plane, -height
            problem, height, margin, inside = _table_check(pts, plane, threshold, height)
            if not problem:
                return _object_side(height, threshold, margin, inside), plane, ""
        if first_plane is None:
            first_plane, first_problem = plane, problem
        remaining &= np.abs(height) > margin
    return None, first_plane, first_problem


# --------------------------------------------------------------------------- levelling


def table_frame(plane: ArrayLike, points: ArrayLike,
                sensor: ArrayLike = (0.0, 0.0, 0.0)) -> NDArray[np.float64]:
    """The world frame graspkb works in, from a table plane found in another frame.

    DESIGN.md's world frame has z up and the table top at z = 0. A depth camera's cloud
    has z along the view instead; this is the rigid transform that levels it:

    - +z is the plane's normal on the object side (as :func:`remove_table` orients it)
      and the plane is z = 0;
    - the origin is the sensor's foot on the table (the sensor sits at (0, 0, h));
    - +x is the direction from the sensor to the points' centroid, on the table: the robot
      looks along ``ROBOT_VIEW_DIRECTION`` = +x, as the query assumes. A sensor straight
      above the points keeps the input's x axis (or y) on the table instead.

    Parameters
    ----------
    plane : array_like, shape (4,)
        (a, b, c, d) of ``a x + b y + c z + d = 0`` in the input frame, unit normal
        pointing to the object side.
    points : array_like, shape (n, 3)
        The object's points in the input frame (their centroid sets the view).
    sensor : array_like, shape (3,)
        The sensor's origin in the input frame (a camera frame's is its origin).

    Returns
    -------
    world_T_input : ndarray, shape (4, 4)
        Maps input coordinates to the table frame: ``p_world = R p_in + t``.
    """
    pl = np.asarray(plane, dtype=np.float64)
    if pl.shape != (4,) or not np.isfinite(pl).all() or not np.linalg.norm(pl[:3]) > 0:
        raise ValueError(f"plane must be 4 finite numbers (a, b, c, d) with a normal, got "
                         f"{plane!r}")
    norm = float(np.linalg.norm(pl[:3]))
    z, d = pl[:3] / norm, pl[3] / norm
    origin = np.asarray(sensor, dtype=np.float64)
    if origin.shape != (3,) or not np.isfinite(origin).all():
        raise ValueError(f"sensor must be a finite 3-vector, got {sensor!r}")
    pts = check_points(points, min_points=1, what="table_frame")
    foot = origin - (z @ origin + d) * z  # the sensor's orthogonal projection on the plane
    x = None
    for direction in (pts.mean(axis=0) - origin, np.eye(3)[0], np.eye(3)[1]):
        along = direction - (direction @ z) * z
        if np.linalg.norm(along) > 1e-6 * max(1.0, float(np.linalg.norm(direction))):
            x = along / np.linalg.norm(along)
            break
    assert x is not None  # the input's x and y cannot both be along z
    view = np.asarray(ROBOT_VIEW_DIRECTION, dtype=np.float64)
    # input -> (x, y, z) on the table, then a yaw putting x on the robot's view direction
    R = np.vstack([x, np.cross(z, x), z])
    c, s = view[0], view[1]
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ R
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = -R @ foot
    return T

