"""Point-cloud cleaning: arrays in, arrays out.

Every filter returns a boolean ``keep`` mask of shape ``(n,)`` so that the caller can index
points, colours and any other per-point array alike (``points[keep]``, ``colors[keep]``);
:func:`voxel_downsample`, which creates new points, returns ``(points, colors)`` with
``colors`` carried along (or None). :func:`clean_cloud` chains the usual steps (crop,
voxel, table, outliers) and reports what each removed; the table plane and the levelling
frame are :mod:`decomposition.table`'s.

Units are metres. Tolerances and defaults are in :mod:`kb.constants` (decomposition
section) and gathered in :class:`CleaningOptions`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb.constants import (
    OUTLIER_K,
    OUTLIER_STD_RATIO,
    PLANE_DISTANCE_THRESHOLD,
    RADIUS_OUTLIER_MIN_NEIGHBORS,
    RADIUS_OUTLIER_RADIUS,
    SATURATION_RADIUS,
    SATURATION_THRESHOLD,
    VOXEL_MIN_POINTS,
    VOXEL_SIZE,
)
from graspkb.kb.validation import check_points, check_positive, check_positive_int

from .table import find_table, table_frame

__all__ = [
    "CleaningOptions",
    "CleaningStep",
    "CleanResult",
    "clean_cloud",
    "crop_box",
    "remove_nonfinite",
    "remove_radius_outliers",
    "remove_statistical_outliers",
    "saturation_filter",
    "voxel_downsample",
]

logger = logging.getLogger(__name__)

Points = NDArray[np.float64]
Mask = NDArray[np.bool_]
Colors = NDArray[np.uint8]

# Voxel grids up to this many cells per point (plus 2**20) are counted densely.
_DENSE_VOXEL_FACTOR = 16


# --------------------------------------------------------------------------- validation


def _as_colors(colors: ArrayLike, n: int) -> NDArray[Any]:
    cols = np.asarray(colors)
    if cols.shape != (n, 3):
        raise ValueError(f"colors must have shape ({n}, 3) like points, got {cols.shape}")
    if cols.dtype != np.uint8:
        cols = cols.astype(np.float64)
        if not np.isfinite(cols).all() or cols.min() < 0 or cols.max() > 255:
            raise ValueError("colors must be RGB values in 0-255")
    return cols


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
    pts = check_points(points, finite=False)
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
    pts = check_points(points, min_points=1, what="voxel_downsample")
    voxel = check_positive(voxel, "voxel", " (edge in metres, e.g. 0.003)")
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

    k = check_positive_int(k, "k")
    std_ratio = check_positive(std_ratio, "std_ratio")
    pts = check_points(points, min_points=k + 1,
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

    radius = check_positive(radius, "radius", " in metres")
    min_neighbors = check_positive_int(min_neighbors, "min_neighbors")
    pts = check_points(points, min_points=1, what="radius outlier removal")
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
    pts = check_points(points)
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

    pts = check_points(points, min_points=1, what="saturation_filter")
    cols = _as_colors(colors, len(pts))
    radius = check_positive(radius, "radius", " in metres")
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



# --------------------------------------------------------------------------- pipeline


@dataclass(frozen=True)
class CleaningOptions:
    """Defaults of :func:`clean_cloud` (each from :mod:`kb.constants`).

    Attributes
    ----------
    voxel : float
        Voxel edge (m), ``VOXEL_SIZE``.
    plane_threshold : float
        Table-plane inlier half-width (m), ``PLANE_DISTANCE_THRESHOLD``.
    outlier_k : int
        Neighbours of the statistical outlier removal, ``OUTLIER_K``.
    outlier_std_ratio : float
        Its standard-deviation multiple, ``OUTLIER_STD_RATIO``.
    random_state : int or None
        Seed of the table's RANSAC.
    """

    voxel: float = VOXEL_SIZE  # m
    plane_threshold: float = PLANE_DISTANCE_THRESHOLD  # m
    outlier_k: int = OUTLIER_K
    outlier_std_ratio: float = OUTLIER_STD_RATIO
    random_state: int | None = 0


@dataclass(frozen=True)
class CleaningStep:
    """What one cleaning step did.

    Attributes
    ----------
    name : str
        The step ("non-finite", "crop", "voxel", "table", "outliers", "level").
    n_before, n_after : int
        Point counts before and after it.
    detail : str
        Its setting or finding ("0.003 m", the table plane), for the report.
    """

    name: str
    n_before: int
    n_after: int
    detail: str = ""

    @property
    def removed(self) -> int:
        """How many points the step removed (``n_before - n_after``)."""
        return self.n_before - self.n_after


@dataclass(frozen=True)
class CleanResult:
    """Output of :func:`clean_cloud`.

    Attributes
    ----------
    points : ndarray, shape (m, 3)
        The cleaned points (m): the input frame, or the table frame with ``level``.
    colors : ndarray of uint8, shape (m, 3), or None
        Their colours.
    steps : tuple of CleaningStep
        What each step did, in order.
    plane : ndarray, shape (4,), or None
        The table plane in the input frame (unit normal up, offset m); None without one.
    world_T_input : ndarray, shape (4, 4), or None
        The levelling transform (``level`` only).
    """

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

    (Nine parameters: the cloud, one keyword per optional step as the CLI's flags are,
    and :class:`CleaningOptions` for the steps' settings.)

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
    pts = check_points(points, min_points=1, finite=False)
    cols = None if colors is None else np.asarray(colors)
    if cols is not None and cols.shape != pts.shape:
        raise ValueError(f"colors must have shape {pts.shape} like points, got {cols.shape}")
    cloud = _Cloud(pts, cols)
    cloud.apply("non-finite", remove_nonfinite(pts),
                fix="the cloud holds no valid measurement")
    if crop is not None:
        cloud.apply("crop", crop_box(cloud.pts, crop), f"bounds {np.asarray(crop).tolist()}",
                    "check the crop bounds (metres, xmin,xmax,ymin,ymax,zmin,zmax)")
    if voxel is not None:
        _voxel_step(cloud, voxel)
    plane = _table_step(cloud, options, level) if table else None
    if outliers:
        cloud.apply("outliers", remove_statistical_outliers(cloud.pts, options.outlier_k,
                                                            options.outlier_std_ratio),
                    f"k={options.outlier_k}, std_ratio={options.outlier_std_ratio:g}")
    world_T_input = None
    if level:
        assert plane is not None
        world_T_input = _level_step(cloud, plane, sensor)
    cols = cloud.cols
    return CleanResult(cloud.pts, None if cols is None else np.asarray(cols, dtype=np.uint8),
                       tuple(cloud.steps), plane, world_T_input)


class _Cloud:
    """The points and colours between :func:`clean_cloud`'s steps, and what each did."""

    def __init__(self, pts: Points, cols: NDArray[Any] | None) -> None:
        self.pts, self.cols = pts, cols
        self.steps: list[CleaningStep] = []

    def apply(self, name: str, keep: Mask, detail: str = "", fix: str = "") -> None:
        """Keep the points of mask ``keep``; ``fix`` ends the error when none are left."""
        kept = int(np.count_nonzero(keep))
        self.steps.append(CleaningStep(name, len(self.pts), kept, detail))
        if kept == 0:
            raise ValueError(f"clean: the {name} step removed every point; {fix}")
        if kept == len(self.pts):
            return
        index = np.flatnonzero(keep)  # integer take: faster than boolean row indexing
        self.pts = self.pts[index]
        self.cols = None if self.cols is None else self.cols[index]


def _voxel_step(cloud: _Cloud, voxel: float) -> None:
    """Voxel down-sampling; refuses a voxel that leaves too few points for a query."""
    pts = cloud.pts
    n_before = len(pts)
    across = max(float(np.ptp(pts[:, j])) for j in range(3))
    cloud.pts, cloud.cols = voxel_downsample(pts, voxel, cloud.cols)
    cloud.steps.append(CleaningStep("voxel", n_before, len(cloud.pts), f"{voxel:g} m"))
    if len(cloud.pts) < min(VOXEL_MIN_POINTS, n_before):
        raise ValueError(f"clean: the voxel step ({voxel:g} m) left {len(cloud.pts)} of "
                         f"{n_before} points, fewer than {VOXEL_MIN_POINTS}, for a cloud "
                         f"{across:.3g} m across; use a voxel well below the object's "
                         f"size (e.g. {VOXEL_SIZE:g} m)")


def _table_step(cloud: _Cloud, options: CleaningOptions, level: bool
                ) -> NDArray[np.float64] | None:
    """Table removal; the plane, or None (warned of) when no plane is a table. With
    ``level`` the table is required."""
    keep, plane, problem = find_table(cloud.pts, options.plane_threshold, level,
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
        n = len(cloud.pts)
        cloud.steps.append(CleaningStep("table", n, n, "no table plane found"))
        return None
    a, b, c, d = plane
    cloud.apply("table", keep, f"plane {a:.3f}x {b:+.3f}y {c:+.3f}z {d:+.4f} = 0",
                "nothing lies above the dominant plane (is the cloud only a table?)")
    return plane


def _level_step(cloud: _Cloud, plane: NDArray[np.float64], sensor: ArrayLike
                ) -> NDArray[np.float64]:
    """Move the cloud into the table frame; returns world_T_input (4, 4)."""
    world_T_input = table_frame(plane, cloud.pts, sensor)
    cloud.pts = cloud.pts @ world_T_input[:3, :3].T + world_T_input[:3, 3]
    tilt = float(np.degrees(np.arccos(np.clip(plane[2], -1.0, 1.0))))
    height = float(world_T_input[2, :3] @ np.asarray(sensor, dtype=np.float64)
                   + world_T_input[2, 3])
    n = len(cloud.pts)
    cloud.steps.append(CleaningStep("level", n, n,
                                    f"table normal {tilt:.1f} deg from the input z; sensor "
                                    f"{height:.3f} m above the table"))
    if height <= 0.0:  # a sensor sees the table from the object's side
        logger.warning("level: the sensor lies %.3f m below the plane taken for the "
                       "table, so that plane is probably a wall or the floor; crop the "
                       "scan to the table and its objects first", -height)
    return world_T_input
