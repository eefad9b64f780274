"""Object segmentation into top / middle / bottom parts (core paper Section 3.1).

Two methods, both on a cloud already in the object-centred frame:

* :func:`segment_major_axis` — the major-axis analysis of Eqs. 1–8 (Algorithm 1): the
  extreme points of each axis, the axis whose extreme points lie farthest apart, and the
  size-dependent boundaries of Eq. 6.
* :func:`segment_gmm` — Gaussian-mixture clustering fitted by EM (Eqs. 9–17, Algorithm 2)
  with scikit-learn, clusters ordered along the major axis and named like the regions.

Both return a :class:`Segmentation` (regions ordered top → bottom, point indices per
region, the major axis and its length).

Which end is ``top``: the positive end of the major axis (Eqs. 3–4), which for a standing
object is up. A lying object's major axis is horizontal, and its positive end is whichever
end the object's yaw puts there; :func:`wider_end` names such an object's ends by shape
instead (its clearly wider end is ``bottom``, like a standing object's base), so that the
model a knowledge base was learned from and the same object on the table, turned any way,
agree on which end is which. :func:`~decomposition.decompose` applies it
(:meth:`Segmentation.reverse`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from graspkb.kb import constants as C

__all__ = [
    "Segmentation",
    "check_points",
    "major_axis",
    "segment_gmm",
    "segment_major_axis",
    "wider_end",
]

logger = logging.getLogger(__name__)

_AXIS_NAMES = ("x", "y", "z")
# Eq. 2 breaks ties toward z, then x, then y (see MAJOR_AXIS_TIE_TOL in kb/constants.py).
_TIE_ORDER = (2, 0, 1)


@dataclass(frozen=True)
class Segmentation:
    """The parts of one cloud.

    Attributes
    ----------
    regions : tuple of str
        Region names ordered top → bottom along the major axis: ``("top", "middle",
        "bottom")``, ``("top", "bottom")`` or ``("whole",)``.
    indices : tuple of ndarray of int
        Indices into the segmented cloud, one array per region (same order).
    major_axis : int
        0, 1 or 2: the axis (of the frame the cloud is in) chosen by Eq. 1–2.
    length : float
        Coordinate range ``|a_max - a_min|`` along the major axis (m), the size of Eq. 6.
    magnitudes : ndarray, shape (3,)
        ``||e_x||, ||e_y||, ||e_z||`` of Eq. 1: distance between the extreme points (m).
    bounds : tuple of float
        ``(a_min + B_b, a_max - B_t)``: the coordinates of Eqs. 3–5 (m); for GMM the
        cluster means along the major axis.
    method : str
        ``"major-axis"`` or ``"gmm"``.
    graspable : ndarray of int
        For ``whole``: the points around the centroid (central band of the major axis,
        half the length wide — the B_m of Eq. 7); otherwise all points.
    reversed : bool
        ``top`` is the major axis' negative end (a lying object named by its wider end,
        :meth:`reverse`); False: its positive end, as in Eqs. 3–4.
    """

    regions: tuple[str, ...]
    indices: tuple[NDArray[np.intp], ...]
    major_axis: int
    length: float
    magnitudes: NDArray[np.float64]
    bounds: tuple[float, ...]
    method: str
    graspable: NDArray[np.intp] = field(repr=False)
    reversed: bool = False

    def reverse(self) -> Segmentation:
        """The same parts with ``top`` and ``bottom`` swapped (``reversed`` toggled): for a
        lying object whose wider end is on the major axis' positive side (see
        :func:`wider_end`). GMM ``bounds`` stay ordered top → bottom."""
        if len(self.regions) == 1:
            return self
        bounds = self.bounds[::-1] if self.method == "gmm" else self.bounds
        return replace(self, indices=self.indices[::-1], bounds=bounds,
                       reversed=not self.reversed)

    def region(self, name: str) -> NDArray[np.intp]:
        """Indices of one region; ``ValueError`` listing the regions present."""
        if name not in self.regions:
            raise ValueError(f"no region {name!r} in this segmentation; regions: "
                             f"{', '.join(self.regions)}")
        return self.indices[self.regions.index(name)]

    def labels(self, n: int | None = None) -> NDArray[np.int8]:
        """Per-point position in :attr:`regions` (0 = top), -1 for unlabelled points."""
        if n is None:
            n = int(sum(len(i) for i in self.indices))
        out = np.full(n, -1, dtype=np.int8)
        for k, idx in enumerate(self.indices):
            out[idx] = k
        return out


def check_points(points: object, name: str = "points", min_points: int = 1) -> NDArray:
    """Return ``points`` as a float64 (n, 3) array or raise a one-line ``ValueError``."""
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3), got {arr.shape}")
    if arr.shape[0] < min_points:
        raise ValueError(f"{name} needs at least {min_points} points, got {arr.shape[0]}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or inf; drop them first "
                         "(decomposition.cleaning.remove_nonfinite)")
    return arr


def major_axis(points: NDArray[np.float64]) -> tuple[int, NDArray[np.float64],
                                                      NDArray[np.intp], NDArray[np.intp]]:
    """The major axis of Eqs. 1–2.

    For each axis the points with the minimum and the maximum coordinate are found
    (Algorithm 1, step 2) and ``||e_a|| = ||P_max - P_min||`` (Eq. 1) is the Euclidean
    distance between those two POINTS, not the coordinate range: a thin diagonal rod
    can have a larger extreme-point distance along an axis with a smaller range.

    Parameters
    ----------
    points : ndarray, shape (n, 3)
        Points in metres.

    Returns
    -------
    axis : int
        Index of the axis of largest magnitude (Eq. 2; ties → z, then x, then y).
    magnitudes : ndarray, shape (3,)
        ``||e_x||, ||e_y||, ||e_z||`` (m).
    i_min, i_max : ndarray of int, shape (3,)
        Index of the extreme points per axis.
    """
    # Per-column argmin/argmax on strided views: one pass each, no (n, 3) temporaries.
    i_min = np.array([points[:, k].argmin() for k in range(3)])
    i_max = np.array([points[:, k].argmax() for k in range(3)])
    diff = points[i_max] - points[i_min]  # row k: e_max - e_min of axis k
    magnitudes = np.sqrt(np.einsum("ij,ij->i", diff, diff))  # Eq. 1
    best = magnitudes.max()
    axis = next(k for k in _TIE_ORDER if magnitudes[k] >= best - C.MAJOR_AXIS_TIE_TOL)
    return axis, magnitudes, i_min, i_max


def wider_end(points_obj: NDArray[np.float64], axis: int, up: NDArray[np.float64]) -> int:
    """Which end of the major axis a lying object's wider end is on: +1, -1, or 0.

    The paper's regions are named along the major axis with top up. For a lying object
    the axis is horizontal, and the end on its positive side depends on the object's yaw:
    a hammer learned from its model and queried on the table would name its head ``top``
    in one and ``bottom`` in the other. This names the ends by shape instead: the object
    lies when its extent along ``up`` is at most :data:`~kb.constants.LYING_MAX_HEIGHT_RATIO`
    of its length; its long horizontal direction is the principal axis of the points
    projected on the horizontal plane; each end's width is the lateral spread (2nd to
    98th percentile, across that direction in the horizontal plane) of the quarter of
    the length at that end. When one end is at least
    :data:`~kb.constants.END_WIDTH_RATIO` times as wide as the other, the result is the
    sign of that end along ``axis``; otherwise (a standing object, ends alike, or an axis
    across the long direction) 0.

    Parameters
    ----------
    points_obj : ndarray, shape (n, 3)
        Cloud in the object frame (m).
    axis : int
        The segmentation's major axis (0, 1 or 2).
    up : ndarray, shape (3,)
        The world's up in the object frame (unit).
    """
    pts = points_obj[::max(1, len(points_obj) // C.END_WIDTH_MAX_POINTS)]
    up = np.asarray(up, dtype=np.float64)
    heights = pts @ up
    length = float(pts[:, axis].max() - pts[:, axis].min())
    if length <= 0.0 or float(heights.max() - heights.min()) > (
            C.LYING_MAX_HEIGHT_RATIO * length):
        return 0
    flat = pts - heights[:, None] * up
    flat -= flat.mean(axis=0)
    _, vectors = np.linalg.eigh(flat.T @ flat)
    u, v = vectors[:, 2], vectors[:, 1]  # long horizontal direction; across it (both ⟂ up)
    along_axis = float(u[axis])
    if abs(along_axis) < 0.5:  # the major axis more than 60 deg from the long direction
        return 0
    s, t = flat @ u, flat @ v
    quarter = (float(s.max()) - float(s.min())) / 4.0

    def width(sel: NDArray[np.bool_]) -> float:
        ends = t[sel]
        k = int(0.02 * (len(ends) - 1))  # 2nd and 98th percentiles, without interpolation
        lo_hi = np.partition(ends, (k, len(ends) - 1 - k))
        return float(lo_hi[len(ends) - 1 - k] - lo_hi[k])

    w_plus, w_minus = width(s >= s.max() - quarter), width(s <= s.min() + quarter)
    if max(w_plus, w_minus) <= 0.0:  # a line of points: no end is wider
        return 0
    if w_plus >= C.END_WIDTH_RATIO * w_minus:
        wide = 1.0
    elif w_minus >= C.END_WIDTH_RATIO * w_plus:
        wide = -1.0
    else:
        return 0
    return 1 if wide * along_axis > 0 else -1


def segment_major_axis(
    points_obj: NDArray[np.float64],
    *,
    three_parts_min_length: float = C.SEGMENT_THREE_PARTS_MIN_LENGTH,
    two_parts_min_length: float = C.SEGMENT_TWO_PARTS_MIN_LENGTH,
) -> Segmentation:
    """Segment a cloud by major-axis analysis (core Eqs. 1–8, Algorithm 1).

    Let ``L = |a_max - a_min|`` be the coordinate range along the major axis (Eq. 6 is
    written with the coordinates a_max, a_min that Eqs. 3–5 compare against; Eq. 1's
    extreme-point distance only selects the axis). Then (Eq. 6–8)

    * ``L >= 0.07 m``: B_t = B_b = L/4 — top ``P^a >= a_max - L/4`` (Eq. 3), bottom
      ``P^a <= a_min + L/4`` (Eq. 4), middle between (Eq. 5, the half of Eq. 7);
    * ``0.05 <= L < 0.07 m``: B_t = B_b = L/2 — top and bottom halves; a point exactly on
      the mid-plane satisfies both Eq. 3 and Eq. 4 and is given to the top;
    * ``L < 0.05 m``: one part ``whole``; its graspable region is the points around the
      centroid, defined here as the band ``|P^a - c^a| <= L/4`` (half the length wide,
      the middle boundary B_m of Eq. 7) around the centroid c.

    Parameters
    ----------
    points_obj : ndarray, shape (n, 3)
        Cloud in the object frame (m).
    three_parts_min_length, two_parts_min_length : float
        The 7 cm and 5 cm thresholds of Eq. 6 (m).

    Returns
    -------
    Segmentation
    """
    points = check_points(points_obj, "points_obj")
    axis, magnitudes, i_min, i_max = major_axis(points)
    col = points[:, axis]
    a_min = float(col[i_min[axis]])
    a_max = float(col[i_max[axis]])
    length = abs(a_max - a_min)
    everything = np.arange(len(points))

    if length >= three_parts_min_length:
        b = length / 4.0  # Eq. 6, first case; Eq. 8: B_b = B_t
        upper, lower = a_max - b, a_min + b
        top = col >= upper  # Eq. 3
        bottom = col <= lower  # Eq. 4
        middle = ~(top | bottom)  # Eq. 5
        indices = (np.flatnonzero(top), np.flatnonzero(middle), np.flatnonzero(bottom))
        regions: tuple[str, ...] = ("top", "middle", "bottom")
        bounds: tuple[float, ...] = (lower, upper)
        graspable = everything
    elif length >= two_parts_min_length:
        b = length / 2.0  # Eq. 6, second case
        upper = a_max - b
        top = col >= upper
        indices = (np.flatnonzero(top), np.flatnonzero(~top))
        regions = ("top", "bottom")
        bounds = (upper, upper)
        graspable = everything
    else:
        regions = ("whole",)
        indices = (everything,)
        centre = float(col.mean())
        half_band = C.WHOLE_GRASPABLE_FRACTION * length / 2.0
        graspable = np.flatnonzero(np.abs(col - centre) <= half_band)
        bounds = (a_min, a_max)
    return Segmentation(regions, indices, axis, length, magnitudes, bounds,
                        "major-axis", graspable)


_GMM_NAMES = {1: ("whole",), 2: ("top", "bottom"), 3: ("top", "middle", "bottom")}


def segment_gmm(
    points_obj: NDArray[np.float64],
    k: int | str = C.GMM_K_MAX,
    *,
    tol: float = C.GMM_TOL,
    max_iter: int = C.GMM_MAX_ITER,
    max_points: int | None = C.GMM_MAX_FIT_POINTS,
    random_state: int | None = 0,
) -> Segmentation:
    """Segment a cloud into Gaussian-mixture clusters (core Eqs. 9–17, Algorithm 2).

    EM with k-means initialisation and convergence threshold δ (``tol``, on the mean
    log-likelihood of Eqs. 11/17), by scikit-learn's ``GaussianMixture`` with full
    covariances. The clusters are ordered by their mean along the major axis (Eq. 1–2)
    and named top / middle / bottom (two clusters: top / bottom; one: whole).

    Parameters
    ----------
    points_obj : ndarray, shape (n, 3)
        Cloud in the object frame (m).
    k : int or "bic"
        Number of clusters, 1..k_max (= 3, core Section 3.1.2); ``"bic"`` fits k = 1..3
        and keeps the lowest Bayesian information criterion (the MDL penalty the paper
        names for choosing k).
    tol : float
        EM convergence threshold δ.
    max_iter : int
        EM iteration limit.
    max_points : int or None
        Fit on a seeded subsample of at most this many points (all points are then
        labelled by the fitted mixture); ``None`` fits on all.
    random_state : int or None
        Seed for the subsample and the k-means initialisation.

    Returns
    -------
    Segmentation
        ``bounds`` holds the cluster means along the major axis, top → bottom.
    """
    points = check_points(points_obj, "points_obj")
    n = len(points)
    if isinstance(k, str):
        if k != "bic":
            raise ValueError(f"k must be an integer 1..{C.GMM_K_MAX} or 'bic', got {k!r}")
        candidates = list(range(1, C.GMM_K_MAX + 1))
    else:
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
            raise ValueError(f"k must be an integer 1..{C.GMM_K_MAX} or 'bic', got {k!r}")
        if not 1 <= k <= C.GMM_K_MAX:
            raise ValueError(f"k must be in 1..{C.GMM_K_MAX} (k_max of core Section 3.1.2), "
                             f"got {k}")
        if k > n:
            raise ValueError(f"k = {k} clusters need at least {k} points, got {n}; "
                             "use a smaller k")
        candidates = [int(k)]
    if tol <= 0:
        raise ValueError(f"tol must be positive, got {tol}")

    from sklearn.mixture import GaussianMixture
    from threadpoolctl import threadpool_limits

    rng = np.random.default_rng(random_state)
    fit_points = points
    if max_points is not None and n > max_points:
        fit_points = points[rng.choice(n, size=max_points, replace=False)]
    seed = int(rng.integers(2**31 - 1))
    if len(np.unique(fit_points, axis=0)) < max(candidates):
        raise ValueError(f"the cloud has fewer distinct points than k = {max(candidates)} "
                         "clusters; use a smaller k")

    # One thread: the fit is small, and OpenMP/BLAS thread pools oversubscribed on a busy
    # machine made the same fit ten times slower (1.5 s instead of 0.15 s).
    with threadpool_limits(limits=1):
        best = _fit_best_gmm(GaussianMixture, fit_points, candidates, tol, max_iter, seed)
        labels = best.predict(points)
    axis, magnitudes, i_min, i_max = major_axis(points)
    length = float(points[i_max[axis], axis] - points[i_min[axis], axis])
    # Drop clusters that received no point of the full cloud, then order top -> bottom.
    present = [j for j in range(best.n_components) if np.any(labels == j)]
    order = sorted(present, key=lambda j: -best.means_[j, axis])
    regions = _GMM_NAMES[len(order)]
    indices = tuple(np.flatnonzero(labels == j) for j in order)
    bounds = tuple(float(best.means_[j, axis]) for j in order)
    return Segmentation(regions, indices, axis, length, magnitudes, bounds, "gmm",
                        np.arange(n))


def _fit_best_gmm(gmm_cls: type, fit_points: NDArray, candidates: list[int], tol: float,
                  max_iter: int, seed: int) -> object:
    """Fit a mixture per candidate k; keep the lowest BIC (or the only one)."""
    best, best_bic = None, np.inf
    for kk in candidates:
        if kk > len(fit_points):
            continue
        gmm = gmm_cls(n_components=kk, covariance_type="full", tol=tol, max_iter=max_iter,
                      init_params="kmeans", reg_covar=1e-9, random_state=seed)
        gmm.fit(fit_points)
        if not gmm.converged_:
            logger.warning("GMM with k=%d did not converge in %d EM iterations", kk, max_iter)
        bic = gmm.bic(fit_points) if len(candidates) > 1 else 0.0
        if bic < best_bic:
            best, best_bic = gmm, bic
    assert best is not None
    return best
