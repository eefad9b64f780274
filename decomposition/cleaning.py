"""Point-cloud cleaning: arrays in, arrays out.

Every filter returns a boolean ``keep`` mask of shape ``(n,)`` so that the caller can index
points, colours and any other per-point array alike (``points[keep]``, ``colors[keep]``);
the functions that create new points (:func:`voxel_downsample`, :func:`mirror_complete`)
return ``(points, colors)`` with ``colors`` carried along (or None). :func:`clean_cloud`
chains the usual steps (crop, voxel, table, outliers) and reports what each removed.

Units are metres. Tolerances and defaults are in :mod:`kb.constants` (decomposition
section) and gathered in :class:`CleaningOptions`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb.constants import (
    COLLINEAR_RTOL,
    OUTLIER_K,
    OUTLIER_STD_RATIO,
    PLANE_DISTANCE_THRESHOLD,
    PLANE_MIN_POINTS,
    PLANE_RANSAC_ITERATIONS,
    PLANE_RANSAC_SCORE_POINTS,
    RADIUS_OUTLIER_MIN_NEIGHBORS,
    RADIUS_OUTLIER_RADIUS,
    ROBOT_VIEW_DIRECTION,
    SATURATION_RADIUS,
    SATURATION_THRESHOLD,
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
    VOXEL_MIN_POINTS,
    VOXEL_SIZE,
)

__all__ = [
    "CleaningOptions",
    "CleaningStep",
    "CleanResult",
    "clean_cloud",
    "crop_box",
    "mirror_complete",
    "remove_nonfinite",
    "remove_radius_outliers",
    "remove_statistical_outliers",
    "remove_table",
    "saturation_filter",
    "segment_plane",
    "table_frame",
    "table_problem",
    "to_object_frame",
    "voxel_downsample",
]

logger = logging.getLogger(__name__)

Points = NDArray[np.float64]
Mask = NDArray[np.bool_]
Colors = NDArray[np.uint8]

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
# Voxel grids up to this many cells per point (plus 2**20) are counted densely.
_DENSE_VOXEL_FACTOR = 16


# --------------------------------------------------------------------------- validation


def _as_points(points: ArrayLike, *, min_points: int = 1, finite: bool = True,
               what: str = "this operation") -> Points:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got {pts.shape}")
    if len(pts) < min_points:
        noun = "point" if min_points == 1 else "points"
        raise ValueError(f"{what} needs at least {min_points} {noun}, got {len(pts)}")
    if finite and not np.isfinite(pts).all():
        raise ValueError("points contain NaN or inf; drop them first with remove_nonfinite")
    return pts


def _as_colors(colors: ArrayLike, n: int) -> NDArray[Any]:
    cols = np.asarray(colors)
    if cols.shape != (n, 3):
        raise ValueError(f"colors must have shape ({n}, 3) like points, got {cols.shape}")
    if cols.dtype != np.uint8:
        cols = cols.astype(np.float64)
        if not np.isfinite(cols).all() or cols.min() < 0 or cols.max() > 255:
            raise ValueError("colors must be RGB values in 0-255")
    return cols


def _positive(value: float, name: str, hint: str = "") -> float:
    v = float(value)
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be a positive number{hint}, got {value!r}")
    return v


def _positive_int(value: int, name: str) -> int:
    if isinstance(value, (bool, np.bool_)) or int(value) != value or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


# --------------------------------------------------------------------------- filters


def remove_nonfinite(points: ArrayLike) -> Mask:
    """Mask of the points whose three coordinates are finite.

    Parameters
    ----------
    points : array_like, shape (n, 3)

    Returns
    -------
    keep : ndarray of bool, shape (n,)
    """
    pts = _as_points(points, min_points=0, finite=False)
    if np.isfinite(pts).all():  # one fast pass; the row-wise test is several times slower
        return np.ones(len(pts), dtype=bool)
    return np.isfinite(pts).all(axis=1)


def voxel_downsample(
    points: ArrayLike, voxel: float, colors: ArrayLike | None = None
) -> tuple[Points, Colors | None]:
    """Replace the points of each cubic voxel by their centroid.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Metres.
    voxel : float
        Voxel edge in metres; the grid starts at the cloud's minimum corner.
    colors : array_like, shape (n, 3), optional
        RGB 0-255; each voxel gets the rounded mean colour of its points.

    Returns
    -------
    points : ndarray, shape (m, 3), float64
        One centroid per occupied voxel (ordered by voxel: z, then y, then x, except for
        grids too large for one integer key).
    colors : ndarray, shape (m, 3), uint8, or None
    """
    pts = _as_points(points, what="voxel_downsample")
    voxel = _positive(voxel, "voxel", " (edge in metres, e.g. 0.003)")
    cols = None if colors is None else _as_colors(colors, len(pts))
    # Column-wise min: numpy's axis-0 reduction over (n, 3) is several times slower.
    lo = np.array([pts[:, j].min() for j in range(3)])
    hi = np.array([pts[:, j].max() for j in range(3)])
    # The same float operations as for the points, so dims - 1 is exactly the largest cell.
    top = np.floor((hi - lo) * (1.0 / voxel))
    if top.max() >= 2.0**52:
        raise ValueError(f"voxel={voxel:g} m is too small for a cloud {np.max(hi - lo):g} m "
                         "across; use a larger voxel or check the units (--scale)")
    dims = top.astype(np.int64) + 1
    scaled = pts - lo
    scaled *= 1.0 / voxel
    cells = scaled.astype(np.int64)  # truncation = floor, the values are >= 0
    grid = float(np.prod(dims.astype(np.float64)))
    if grid < 2.0**62:
        key = cells[:, 0] + dims[0] * (cells[:, 1] + dims[1] * cells[:, 2])
        if grid <= _DENSE_VOXEL_FACTOR * len(pts) + 2**20:
            # Dense grid: counting sort by bincount, O(n + grid), no sorting.
            occupied = np.bincount(key, minlength=int(grid))
            cells_used = np.flatnonzero(occupied != 0)  # faster on bool than on int
            cell_of_key = np.empty(len(occupied), dtype=np.int64)
            cell_of_key[cells_used] = np.arange(len(cells_used))
            inverse = cell_of_key[key]
            counts = occupied[cells_used]
        else:
            _, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    else:  # a huge extent for the voxel: fall back to unique rows
        _, inverse, counts = np.unique(cells, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    m = len(counts)
    out = np.empty((m, 3), dtype=np.float64)
    for j in range(3):
        out[:, j] = np.bincount(inverse, weights=pts[:, j], minlength=m)
    out /= counts[:, None]
    out_colors = None
    if cols is not None:
        mean = np.empty((m, 3), dtype=np.float64)
        for j in range(3):
            mean[:, j] = np.bincount(inverse, weights=cols[:, j], minlength=m)
        mean /= counts[:, None]
        out_colors = np.rint(mean).astype(np.uint8)  # a mean of 0-255 values stays in range
    return out, out_colors


def remove_statistical_outliers(
    points: ArrayLike, k: int = OUTLIER_K, std_ratio: float = OUTLIER_STD_RATIO
) -> Mask:
    """Mask of the points whose mean distance to their k nearest neighbours is not an
    outlier: ``d_i <= mean(d) + std_ratio * std(d)`` (the PCL StatisticalOutlierRemoval
    rule).

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Needs ``n > k``.
    k : int
        Number of neighbours (the point itself excluded).
    std_ratio : float
        Multiple of the standard deviation of the mean distances beyond which a point goes.

    Returns
    -------
    keep : ndarray of bool, shape (n,)
    """
    from scipy.spatial import cKDTree

    k = _positive_int(k, "k")
    std_ratio = _positive(std_ratio, "std_ratio")
    pts = _as_points(points, min_points=k + 1,
                     what=f"statistical outlier removal with k={k}")
    dist, _ = cKDTree(pts).query(pts, k=k + 1)
    mean_dist = dist[:, 1:].mean(axis=1)  # column 0 is the point itself (distance 0)
    limit = mean_dist.mean() + std_ratio * mean_dist.std()
    return mean_dist <= limit


def remove_radius_outliers(
    points: ArrayLike,
    radius: float = RADIUS_OUTLIER_RADIUS,
    min_neighbors: int = RADIUS_OUTLIER_MIN_NEIGHBORS,
) -> Mask:
    """Mask of the points with at least ``min_neighbors`` other points within ``radius``.

    Parameters
    ----------
    points : array_like, shape (n, 3)
    radius : float
        Metres.
    min_neighbors : int

    Returns
    -------
    keep : ndarray of bool, shape (n,)
    """
    from scipy.spatial import cKDTree

    radius = _positive(radius, "radius", " in metres")
    min_neighbors = _positive_int(min_neighbors, "min_neighbors")
    pts = _as_points(points, what="radius outlier removal")
    counts = cKDTree(pts).query_ball_point(pts, radius, return_length=True)
    return (np.asarray(counts) - 1) >= min_neighbors


def crop_box(points: ArrayLike, bounds: ArrayLike) -> Mask:
    """Mask of the points inside an axis-aligned box (boundary included): the coarse
    filter of the handover paper (002, Section 6.1.2).

    Parameters
    ----------
    points : array_like, shape (n, 3)
    bounds : array_like, shape (6,)
        ``(xmin, xmax, ymin, ymax, zmin, zmax)`` in metres.

    Returns
    -------
    keep : ndarray of bool, shape (n,)
    """
    pts = _as_points(points, min_points=0)
    b = np.asarray(bounds, dtype=np.float64)
    if b.shape != (6,):
        raise ValueError(f"bounds must be (xmin, xmax, ymin, ymax, zmin, zmax), got shape "
                         f"{b.shape}")
    lo, hi = b[0::2], b[1::2]
    if np.isnan(b).any() or (lo > hi).any():
        raise ValueError(f"bounds must have each min <= max, got {b.tolist()}")
    return np.all((pts >= lo) & (pts <= hi), axis=1)


def saturation_filter(
    points: ArrayLike,
    colors: ArrayLike,
    radius: float = SATURATION_RADIUS,
    threshold: float = SATURATION_THRESHOLD,
) -> Mask:
    """Mask of the points whose neighbourhood is saturated (coloured): the hand filter of
    the handover paper (002, Eq. 6.2), which drops a grey robot hand.

    For point i, with the L points l (i included) within ``radius`` of it::

        S_i = (1/L) * sum_l (|R_l - G_l| + |R_l - B_l| + |B_l - G_l|) / 3     # Eq. 6.2

    and the point is kept when ``S_i > threshold`` (µ).

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Metres.
    colors : array_like, shape (n, 3)
        RGB on 0-255 (µ is on this scale; the paper uses RGB coding, r = 0.001 m, µ = 25).
    radius : float
        Neighbourhood radius r in metres.
    threshold : float
        µ, on 0-255.

    Returns
    -------
    keep : ndarray of bool, shape (n,)
    """
    from scipy.spatial import cKDTree

    pts = _as_points(points, what="saturation_filter")
    cols = _as_colors(colors, len(pts))
    radius = _positive(radius, "radius", " in metres")
    threshold = float(threshold)
    if not np.isfinite(threshold) or threshold < 0:
        raise ValueError(f"threshold must be >= 0 on the 0-255 RGB scale, got {threshold!r}")
    r, g, b = cols.astype(np.float64).T
    saturation = (np.abs(r - g) + np.abs(r - b) + np.abs(b - g)) / 3.0
    pairs = cKDTree(pts).query_pairs(radius, output_type="ndarray")
    n = len(pts)
    i, j = pairs[:, 0], pairs[:, 1]
    total = (saturation + np.bincount(i, weights=saturation[j], minlength=n)
             + np.bincount(j, weights=saturation[i], minlength=n))
    count = 1.0 + np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    return total / count > threshold


# --------------------------------------------------------------------------- planes


def _centroid_scatter(points: Points) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centroid (3,) and scatter matrix (3, 3) of the centred points. Column sums: numpy's
    axis-0 reduction over (n, 3) is several times slower."""
    centroid = np.array([points[:, j].sum() for j in range(3)]) / len(points)
    centered = points - centroid
    return centroid, centered.T @ centered


def _signed_distance(points: Points, plane: NDArray[np.float64]) -> NDArray[np.float64]:
    """a x + b y + c z + d for each point, (n,). Written out rather than ``points @ n``:
    OpenBLAS threads an (n, 3) product, and on a shared machine waiting for the second
    thread costs more than the product."""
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
    pts = _as_points(points, min_points=PLANE_MIN_POINTS, what="a plane fit")
    threshold = _positive(threshold, "threshold", " (inlier distance in metres)")
    max_iterations = _positive_int(max_iterations, "max_iterations")
    score_points = _positive_int(score_points, "score_points")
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

    rng = np.random.default_rng(random_state)
    n = len(pts)
    # Scoring subset drawn with replacement (a repeat only weighs a point twice).
    sample = pts if n <= score_points else pts[rng.integers(0, n, score_points)]
    m = len(sample)

    # Collinear (or coincident) points have no unique plane: the 2nd principal spread is 0.
    # A subset that spans a plane proves the whole cloud does; only check all otherwise.
    spread = _spread(sample)
    if spread[1] <= COLLINEAR_RTOL * spread[2] and m < n:
        spread = _spread(pts)
    if spread[1] <= COLLINEAR_RTOL * spread[2]:
        raise ValueError(f"the {len(pts)} points are collinear or coincident, so no plane "
                         "fits them; pass a cloud that spans two directions")
    degenerate = (spread[2] * 1e-6) ** 2  # |cross| below this: collinear triple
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
    if best_plane is None or best_count < 3:
        hint = (" within max_angle of axis" if cos_limit > -1.0 else "")
        raise ValueError(f"no plane{hint} with at least 3 inliers within threshold="
                         f"{threshold:g} m; increase threshold or max_iterations")

    plane = best_plane
    inliers = np.abs(_signed_distance(pts, plane)) <= threshold
    for _ in range(_PLANE_REFITS):
        if np.count_nonzero(inliers) < 3:
            break
        index = np.flatnonzero(inliers)
        if len(index) > _PLANE_REFIT_POINTS:  # an even subset is as good for 3 numbers
            index = index[::-(-len(index) // _PLANE_REFIT_POINTS)]
        refit = _plane_fit(pts[index])
        if direction is not None and cos_limit > -1.0 and abs(refit[:3] @ direction) < cos_limit:
            break  # keep the constrained RANSAC plane
        new_inliers = np.abs(_signed_distance(pts, refit)) <= threshold
        if np.count_nonzero(new_inliers) < 3:
            break
        plane = refit
        if np.array_equal(new_inliers, inliers):
            break
        inliers = new_inliers
    plane = _orient(plane, direction)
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
    pts = _as_points(points, min_points=3, what="table removal")
    if max_tilt is not None and up is None:
        raise ValueError("max_tilt needs up (the direction the table normal is compared with)")
    plane, inliers = segment_plane(pts, threshold, axis=up, max_angle=max_tilt,
                                   random_state=random_state, **ransac)
    height = _signed_distance(pts, plane)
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
        coord = _signed_distance(pts, np.append(axis, 0.0))  # column ops, no BLAS threads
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
    pts = _as_points(points, what="the table check")
    return _table_check(pts, np.asarray(plane, dtype=np.float64), threshold)[0]


def _table_check(pts: Points, pl: NDArray[np.float64], threshold: float,
                 height: NDArray[np.float64] | None = None
                 ) -> tuple[str, NDArray[np.float64], float, Mask | None]:
    """:func:`table_problem`'s reason, with what the table's removal then uses: the points'
    heights above the plane (``height`` when the caller has them), the noise margin and the
    object's footprint (a mask of the points inside it; None when nothing stands on the
    plane)."""
    if height is None:
        height = _signed_distance(pts, pl)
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


def _find_table(pts: Points, threshold: float, level: bool, random_state: int | None
                ) -> tuple[Mask | None, NDArray[np.float64] | None, str]:
    """The table plane of :func:`clean_cloud`: ``(keep, plane, "")``, or, when none of the
    first ``TABLE_PLANE_ATTEMPTS`` planes is a table, ``(None, the first plane or None, why
    the first is not)``.

    A world-frame cloud (``level`` False; DESIGN.md: z up) has a horizontal table: a plane
    within ``TABLE_MAX_TILT`` of +z is searched first (oriented up), then, when RANSAC's
    triples find none (a table that is a small share of the points), the dominant plane,
    which is then rejected unless horizontal. A sensor-frame cloud may have its table in any
    direction; its plane is oriented to the side holding more of the points. A rejected
    plane's inliers are left out of the next search (the object's face or top that
    outnumbers a tightly cropped table), with their noise margin (that of
    :func:`table_problem`: a noisy face's points off the band would make the next planes),
    but :func:`table_problem` runs on all the points.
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
        height = _signed_distance(pts, plane)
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


# --------------------------------------------------------------------------- frames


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
    pts = _as_points(points, what="table_frame")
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


def to_object_frame(
    points: ArrayLike, axes: str = "world"
) -> tuple[Points, NDArray[np.float64]]:
    """Move a cloud to the object-centred frame: origin at the centroid.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        In the input (world) frame, metres.
    axes : {"world", "pca"}
        ``"world"``: axes parallel to the input frame's. ``"pca"``: principal axes, major
        first (largest variance), right-handed; each of the first two axes is signed so
        that its largest component is positive (deterministic), the third is their cross
        product.

    Returns
    -------
    points_obj : ndarray, shape (n, 3)
        The points in the object frame.
    input_T_object : ndarray, shape (4, 4)
        Maps object-frame coordinates to the input frame: ``p_in = R p_obj + c``.
    """
    if axes not in ("world", "pca"):
        raise ValueError(f"axes must be 'world' or 'pca', got {axes!r}")
    pts = _as_points(points, min_points=1 if axes == "world" else 3,
                     what=f"to_object_frame(axes={axes!r})")
    # Column means as one BLAS product (mean(axis=0) reduces along the short rows,
    # ~20 times slower on a 20 000-point cloud).
    centroid = np.ones(len(pts)) @ pts / len(pts)
    centered = pts - centroid
    rotation = np.eye(3)
    if axes == "pca":
        _, vectors = np.linalg.eigh(centered.T @ centered)
        vectors = vectors[:, ::-1]  # major first
        for j in range(2):
            column = vectors[:, j]
            if column[np.argmax(np.abs(column))] < 0:
                vectors[:, j] = -column
        vectors[:, 2] = np.cross(vectors[:, 0], vectors[:, 1])
        rotation = vectors
    input_T_object = np.eye(4)
    input_T_object[:3, :3] = rotation
    input_T_object[:3, 3] = centroid
    return (centered @ rotation if axes == "pca" else centered), input_T_object


def mirror_complete(
    points: ArrayLike, camera_position: ArrayLike, colors: ArrayLike | None = None
) -> tuple[Points, Colors | None]:
    """Complete a single-view cloud by mirroring it about its principal plane facing the
    camera (the PCA-based symmetric completion the core paper relies on, Section 5.1).

    The plane passes through the centroid of the visible points and contains their major
    principal axis (so the completion keeps the object's length along the axis that
    segmentation splits); of the two planes that contain it, the one whose normal (a minor
    principal axis) is closest to the viewing direction is used, i.e. the plane that faces
    the camera. Each point p is reflected to ``p - 2 ((p - c) . n) n``.

    Because a sensor sees the near surface only, the visible centroid lies somewhat in
    front of the true symmetry plane, so the completed object comes out somewhat shallower
    along the view direction than the real one (for a cylinder of radius R seen from the
    side, the visible centroid is about 0.64 R in front of the axis).

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The visible points, metres (n >= 3, not collinear).
    camera_position : array_like, shape (3,)
        The sensor origin in the same frame.
    colors : array_like, shape (n, 3), optional
        Carried to the mirrored points.

    Returns
    -------
    points : ndarray, shape (2n, 3)
        The input points followed by their mirror images.
    colors : ndarray, shape (2n, 3), uint8, or None
    """
    pts = _as_points(points, min_points=3, what="mirror_complete")
    camera = np.asarray(camera_position, dtype=np.float64)
    if camera.shape != (3,) or not np.isfinite(camera).all():
        raise ValueError(f"camera_position must be a finite 3-vector, got {camera_position!r}")
    centroid = pts.mean(axis=0)
    view = centroid - camera
    if not np.linalg.norm(view) > 0:
        raise ValueError("camera_position coincides with the cloud centroid; pass the sensor "
                         "origin")
    centered = pts - centroid
    values, vectors = np.linalg.eigh(centered.T @ centered)
    if np.sqrt(max(values[1], 0.0)) <= COLLINEAR_RTOL * np.sqrt(max(values[2], 1e-300)):
        raise ValueError("the points are collinear; no principal plane to mirror about")
    minor = vectors[:, :2]  # the two axes other than the major one
    normal = minor[:, int(np.argmax(np.abs(minor.T @ view)))]
    mirrored = pts - 2.0 * np.outer(centered @ normal, normal)
    out_colors = None
    if colors is not None:
        cols = np.asarray(colors)
        if cols.shape != pts.shape:
            raise ValueError(f"colors must have shape {pts.shape} like points, got "
                             f"{cols.shape}")
        cols = np.clip(np.rint(cols), 0, 255).astype(np.uint8)
        out_colors = np.vstack([cols, cols])
    return np.vstack([pts, mirrored]), out_colors


# --------------------------------------------------------------------------- pipeline


@dataclass(frozen=True)
class CleaningOptions:
    """Defaults of :func:`clean_cloud` (each from :mod:`kb.constants`)."""

    voxel: float = VOXEL_SIZE  # m
    plane_threshold: float = PLANE_DISTANCE_THRESHOLD  # m
    outlier_k: int = OUTLIER_K
    outlier_std_ratio: float = OUTLIER_STD_RATIO
    random_state: int | None = 0


@dataclass(frozen=True)
class CleaningStep:
    """What one cleaning step did: ``name``, point counts before and after, detail."""

    name: str
    n_before: int
    n_after: int
    detail: str = ""

    @property
    def removed(self) -> int:
        return self.n_before - self.n_after


@dataclass(frozen=True)
class CleanResult:
    """Output of :func:`clean_cloud`."""

    points: Points
    colors: Colors | None
    steps: tuple[CleaningStep, ...]
    plane: NDArray[np.float64] | None = field(default=None)
    world_T_input: NDArray[np.float64] | None = field(default=None)  # set by ``level``


def clean_cloud(
    points: ArrayLike,
    colors: ArrayLike | None = None,
    *,
    crop: ArrayLike | None = None,
    voxel: float | None = None,
    table: bool = False,
    outliers: bool = False,
    level: bool = False,
    sensor: ArrayLike = (0.0, 0.0, 0.0),
    options: CleaningOptions = CleaningOptions(),  # noqa: B008 (frozen, immutable)
) -> CleanResult:
    """Apply, in order: non-finite removal, box crop, voxel down-sampling, table removal,
    statistical outlier removal (each optional but the first).

    Parameters
    ----------
    points : array_like, shape (n, 3)
    colors : array_like, shape (n, 3), optional
    crop : array_like, shape (6,), optional
        ``(xmin, xmax, ymin, ymax, zmin, zmax)``.
    voxel : float, optional
        Voxel edge, metres.
    table : bool
        Remove the table plane and what lies below it. Without ``level`` the cloud is in
        the world frame, so only a plane within ``TABLE_MAX_TILT`` of horizontal is taken;
        a plane that :func:`table_problem` rejects (no table: already removed) is warned of
        and the points are kept (``plane`` is None).
    outliers : bool
        Statistical outlier removal with ``options.outlier_k``, ``options.outlier_std_ratio``.
    level : bool
        Move the result into the table frame of :func:`table_frame` (z up, the table at
        z = 0, the sensor above the origin looking along +x): what a camera-frame cloud
        needs before a query. Needs ``table``; the transform is ``world_T_input``.
    sensor : array_like, shape (3,)
        The sensor origin in the input frame, for ``level`` (a camera frame's: 0, 0, 0).
    options : CleaningOptions

    Returns
    -------
    CleanResult

    Raises
    ------
    ValueError
        A step leaves no points, the voxel step fewer than ``VOXEL_MIN_POINTS``, or, with
        ``level``, the dominant plane is not a table under the object (the message names
        the step and what to change).
    """
    if level and not table:
        raise ValueError("level needs table: the table plane defines the frame (pass "
                         "table=True; graspkb clean --level does)")
    pts = _as_points(points, finite=False)
    cols = None if colors is None else np.asarray(colors)
    if cols is not None and cols.shape != pts.shape:
        raise ValueError(f"colors must have shape {pts.shape} like points, got {cols.shape}")
    steps: list[CleaningStep] = []
    plane = None

    def apply(name: str, keep: Mask, detail: str = "", fix: str = "") -> None:
        nonlocal pts, cols
        kept = int(np.count_nonzero(keep))
        steps.append(CleaningStep(name, len(pts), kept, detail))
        if kept == 0:
            raise ValueError(f"clean: the {name} step removed every point; {fix}")
        if kept == len(pts):
            return
        index = np.flatnonzero(keep)  # integer take: faster than boolean row indexing
        pts = pts[index]
        cols = None if cols is None else cols[index]

    apply("non-finite", remove_nonfinite(pts), fix="the cloud holds no valid measurement")
    if crop is not None:
        apply("crop", crop_box(pts, crop), f"bounds {np.asarray(crop).tolist()}",
              "check the crop bounds (metres, xmin,xmax,ymin,ymax,zmin,zmax)")
    if voxel is not None:
        n_before = len(pts)
        across = max(float(np.ptp(pts[:, j])) for j in range(3))
        pts, cols = voxel_downsample(pts, voxel, cols)
        steps.append(CleaningStep("voxel", n_before, len(pts), f"{voxel:g} m"))
        if len(pts) < min(VOXEL_MIN_POINTS, n_before):
            raise ValueError(f"clean: the voxel step ({voxel:g} m) left {len(pts)} of "
                             f"{n_before} points, fewer than {VOXEL_MIN_POINTS}, for a cloud "
                             f"{across:.3g} m across; use a voxel well below the object's "
                             f"size (e.g. {VOXEL_SIZE:g} m)")
    if table:
        keep, plane, problem = _find_table(pts, options.plane_threshold, level,
                                           options.random_state)
        if problem and level:
            a, b, c, d = plane
            raise ValueError(f"clean --level: no table plane found; the dominant plane "
                             f"{a:.3f}x {b:+.3f}y {c:+.3f}z {d:+.4f} = 0 is not a table under "
                             f"the object: {problem}; "
                             "--level needs a scan that shows the table around the object "
                             "(crop less tightly); a cloud already in the world frame needs none")
        if problem:
            logger.warning("table: no table plane found (%s); the points are kept (a "
                           "world-frame cloud's table is horizontal, z up; a camera-frame "
                           "scan needs --level)", problem)
            steps.append(CleaningStep("table", len(pts), len(pts), "no table plane found"))
            plane = None
        else:
            a, b, c, d = plane
            apply("table", keep, f"plane {a:.3f}x {b:+.3f}y {c:+.3f}z {d:+.4f} = 0",
                  "nothing lies above the dominant plane (is the cloud only a table?)")
    if outliers:
        apply("outliers", remove_statistical_outliers(pts, options.outlier_k,
                                                      options.outlier_std_ratio),
              f"k={options.outlier_k}, std_ratio={options.outlier_std_ratio:g}")
    world_T_input = None
    if level:
        assert plane is not None
        world_T_input = table_frame(plane, pts, sensor)
        pts = pts @ world_T_input[:3, :3].T + world_T_input[:3, 3]
        tilt = float(np.degrees(np.arccos(np.clip(plane[2], -1.0, 1.0))))
        height = float(world_T_input[2, :3] @ np.asarray(sensor, dtype=np.float64)
                       + world_T_input[2, 3])
        steps.append(CleaningStep("level", len(pts), len(pts),
                                  f"table normal {tilt:.1f} deg from the input z; sensor "
                                  f"{height:.3f} m above the table"))
        if height <= 0.0:  # a sensor sees the table from the object's side
            logger.warning("level: the sensor lies %.3f m below the plane taken for the "
                           "table, so that plane is probably a wall or the floor; crop the "
                           "scan to the table and its objects first", -height)
    return CleanResult(pts, None if cols is None else np.asarray(cols, dtype=np.uint8),
                       tuple(steps), plane, world_T_input)
