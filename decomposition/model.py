"""Object decomposition: segment a cloud into parts and fit a superquadric to each
(core paper Section 3: segmentation, shape approximation, the 13 primitives)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C

from .segmentation import (
    Segmentation,
    check_points,
    major_axis,
    segment_gmm,
    segment_major_axis,
    wider_end,
)
from .superquadric import PRIORS, Superquadric, check_degenerate, fit_superquadrics

__all__ = ["METHODS", "FRAMES", "ObjectModel", "Part", "decompose"]

logger = logging.getLogger(__name__)

METHODS: tuple[str, ...] = ("major-axis", "gmm")
FRAMES: tuple[str, ...] = ("axis", "pca")


def _readonly_int(a: ArrayLike) -> NDArray[np.intp]:
    arr = np.array(a, dtype=np.intp)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class Part:
    """One segment of an object.

    Attributes
    ----------
    region : str
        ``"top"``, ``"middle"``, ``"bottom"`` or ``"whole"``.
    indices : ndarray of int
        Indices of the part's points in :attr:`ObjectModel.points`.
    superquadric : Superquadric or None
        The fitted shape, in the OBJECT frame; None when not fitted.
    primitive : str or None
        Its primitive id (one of the 13) or None.
    fitted : bool
        Whether a superquadric was fitted.
    reason : str or None
        Why not, when not fitted.
    graspable : ndarray of int
        The indices the part offers for grasping: all of them, except for a small object
        (``whole``), whose graspable region is the points around the centroid (core
        Section 3.1.1; the central band of the major axis, half its length wide).
    margin : float or None
        Distance to the runner-up primitive (see :func:`decomposition.classify_primitive`).
    """

    region: str
    indices: NDArray[np.intp]
    superquadric: Superquadric | None = None
    primitive: str | None = None
    fitted: bool = False
    reason: str | None = None
    graspable: NDArray[np.intp] = field(default=None, repr=False)  # type: ignore[assignment]
    margin: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "indices", _readonly_int(self.indices))
        graspable = self.indices if self.graspable is None else self.graspable
        object.__setattr__(self, "graspable", _readonly_int(graspable))

    @property
    def n_points(self) -> int:
        return len(self.indices)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "region": self.region,
            "points": self.n_points,
            "graspable_points": len(self.graspable),
            "fitted": self.fitted,
            "reason": self.reason,
            "primitive": self.primitive,
            "margin": self.margin,
        }
        out["superquadric"] = None if self.superquadric is None else self.superquadric.to_dict()
        return out


@dataclass(frozen=True, eq=False)
class ObjectModel:
    """A decomposed object.

    Attributes
    ----------
    parts : tuple of Part
        Ordered top → bottom along the major axis.
    points : ndarray, shape (n, 3)
        The cloud in the OBJECT frame (origin at the centroid; axes world-aligned for
        ``frame="axis"``, principal axes for ``frame="pca"``), metres.
    input_T_object : ndarray, shape (4, 4)
        Maps object-frame coordinates to the input cloud's (world) frame.
    vertical : bool
        The major axis is along world z (``frame="axis"``: the major axis is z;
        ``"pca"``: within ``kb.constants.VERTICAL_MAX_ANGLE`` of it).
    major_axis : int
        0, 1 or 2, in the object frame.
    frame : str
        ``"axis"`` or ``"pca"``.
    method : str
        ``"major-axis"`` or ``"gmm"``.
    timings : dict of str to float
        Seconds per stage: ``frame``, ``segmentation``, ``fit``, ``total``.
    segmentation : Segmentation
        The raw segmentation (length, boundaries, Eq. 1 magnitudes).
    table_z : float or None
        The table top (world z, m) the parts were kept above (``decompose(table=True)``
        on a cloud standing on it), or None.
    """

    parts: tuple[Part, ...]
    points: NDArray[np.float64]
    input_T_object: NDArray[np.float64]
    vertical: bool
    major_axis: int
    frame: str
    method: str
    timings: dict[str, float]
    segmentation: Segmentation = field(repr=False)
    table_z: float | None = None

    def part(self, region: str) -> Part:
        """The part of a region; ``ValueError`` listing the regions present."""
        for p in self.parts:
            if p.region == region:
                return p
        raise ValueError(f"no {region!r} part; parts: {', '.join(self.regions)}")

    @property
    def regions(self) -> tuple[str, ...]:
        return tuple(p.region for p in self.parts)

    @property
    def primitives(self) -> tuple[str | None, ...]:
        """Primitive ids top → bottom (None for an unfitted part)."""
        return tuple(p.primitive for p in self.parts)

    @property
    def world_points(self) -> NDArray[np.float64]:
        """The cloud back in the input frame."""
        r, t = self.input_T_object[:3, :3], self.input_T_object[:3, 3]
        return self.points @ r.T + t

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (parts with the 15 numbers, rotation, primitive, margin)."""
        return {
            "method": self.method,
            "frame": self.frame,
            "vertical": self.vertical,
            "major_axis": "xyz"[self.major_axis],
            "length": self.segmentation.length,
            "n_points": len(self.points),
            "input_T_object": self.input_T_object.tolist(),
            "timings": dict(self.timings),
            "table_z": self.table_z,
            "parts": [p.to_dict() for p in self.parts],
        }


def _vertical_frame(points_obj: NDArray, input_T_object: NDArray, axis: int,
                    frame: str) -> tuple[NDArray, NDArray, bool]:
    """In a PCA frame, make the major axis point up (top = up) and decide `vertical`."""
    rotation = input_T_object[:3, :3]
    up = rotation[2, axis]  # world-z component of the major axis
    if up < 0:
        # Flip the major axis and one other (a proper rotation by pi) so top is up.
        flip = np.ones(3)
        flip[[axis, (axis + 1) % 3]] = -1.0
        points_obj = points_obj * flip
        input_T_object = input_T_object.copy()
        input_T_object[:3, :3] = rotation * flip
        up = -up
    return points_obj, input_T_object, bool(up >= np.cos(C.VERTICAL_MAX_ANGLE))


def _table_z(pts: NDArray) -> float | None:
    """The table top under a world-frame cloud, min(0, lowest z), or None when the cloud
    does not stand on z = 0 (:func:`~decomposition.io.lowest_point_on_table`)."""
    from .io import lowest_point_on_table

    low = float(pts[:, 2].min())
    return min(0.0, low) if lowest_point_on_table(low) else None


def decompose(
    points: ArrayLike,
    method: str = "major-axis",
    frame: str = "axis",
    prior: str | None = None,
    concave: bool = False,
    min_part_points: int = C.SQ_MIN_POINTS,
    random_state: int | None = 0,
    *,
    k: int | str = C.GMM_K_MAX,
    loss: str = "linear",
    max_points: int | None = None,
    table: bool = True,
) -> ObjectModel:
    """Decompose an object cloud into parts with superquadrics (core Section 3).

    The regions are named top → bottom along the major axis, top up; a lying object with
    one clearly wider end has that end as its bottom, whatever its yaw
    (:func:`~decomposition.segmentation.wider_end`).

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The object's cloud in the world frame (z up), metres, already cleaned (no table).
    method : {"major-axis", "gmm"}
        Segmentation: Eqs. 1–8 / Algorithm 1, or Gaussian-mixture clusters (Algorithm 2).
    frame : {"axis", "pca"}
        Object-frame axes: world-aligned (paper-exact) or principal axes (for objects
        lying rotated). The origin is the centroid either way.
    prior : {None, "none", "cylinder", "box", "sphere"}
        Shape prior for every part's fit (priors paper Eq. 4).
    concave : bool
        Allow exponents up to 4.0 (needed for the concave primitive classes).
    min_part_points : int
        A part with fewer points is kept but not fitted (``fitted=False`` with a reason).
    random_state : int or None
        Seed for the GMM and the fit subsamples.
    k : int or "bic"
        GMM clusters (``method="gmm"`` only).
    loss, max_points
        Passed to :func:`fit_superquadrics` (all parts are fitted in one batch).
    table : bool
        Keep every part above the table top z = 0 (``support`` of
        :func:`fit_superquadrics`) when the cloud stands on it, its lowest point within
        ``FRAME_WARNING_DEPTH`` below and ``FRAME_WARNING_HEIGHT`` above z = 0 (then at
        ``min(0, lowest z)``). A view never sees an object's bottom, and a fit of what it
        sees can otherwise reach centimetres into the table. False: no support plane.

    Returns
    -------
    ObjectModel
    """
    from .cleaning import to_object_frame

    t_total = time.perf_counter()
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; use one of: {', '.join(METHODS)}")
    if frame not in FRAMES:
        raise ValueError(f"unknown frame {frame!r}; use one of: {', '.join(FRAMES)}")
    if prior == "none":
        prior = None
    if prior is not None and prior not in PRIORS:
        raise ValueError(f"unknown prior {prior!r}; use one of: none, {', '.join(PRIORS)}")
    if min_part_points < 11:
        raise ValueError(f"min_part_points must be at least 11 (a superquadric has 11 "
                         f"parameters), got {min_part_points}")
    pts = check_points(points, "points", min_points=4)
    check_degenerate(pts)

    table_z = _table_z(pts) if table else None
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    points_obj, input_T_object = to_object_frame(pts, axes="world" if frame == "axis"
                                                 else "pca")
    timings["frame"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    if frame == "pca":
        # Orient first so that the segmentation's top is up (Eq. 1 magnitudes, hence the
        # major axis, do not change under the flip).
        axis = major_axis(points_obj)[0]
        points_obj, input_T_object, vertical = _vertical_frame(points_obj, input_T_object,
                                                               axis, frame)
    if method == "major-axis":
        seg = segment_major_axis(points_obj)
    else:
        seg = segment_gmm(points_obj, k=k, random_state=random_state)
    if frame == "axis":
        vertical = seg.major_axis == 2
    if not vertical and wider_end(points_obj, seg.major_axis,
                                  np.asarray(input_T_object)[2, :3]) > 0:
        seg = seg.reverse()  # a lying object's wider end is its bottom (wider_end)
    timings["segmentation"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    parts: list[Part | None] = []
    to_fit: list[tuple[int, str, NDArray, NDArray]] = []  # (slot, region, idx, graspable)
    for region, idx in zip(seg.regions, seg.indices, strict=True):
        graspable = seg.graspable if region == "whole" else idx
        reason = None
        if len(idx) < min_part_points:
            reason = (f"{len(idx)} points, fewer than the {min_part_points} a superquadric "
                      "fit needs")
        else:
            try:
                check_degenerate(points_obj[idx])
            except ValueError as exc:  # a degenerate slice (e.g. one flat layer of points)
                reason = str(exc)
        if reason is not None:
            parts.append(Part(region, idx, reason=reason, graspable=graspable))
            logger.info("%s part not fitted: %s", region, reason)
            continue
        to_fit.append((len(parts), region, idx, graspable))
        parts.append(None)
    if to_fit:
        # All parts in one batched fit: each solver iteration's numpy overhead is paid
        # once for the object instead of once per part.
        # The table as the parts' support plane, n · p >= c in the object frame: n is the
        # world z axis there, c the table's height above the object origin.
        world_t = np.asarray(input_T_object)
        support = (None if table_z is None
                   else (world_t[2, :3].copy(), table_z - float(world_t[2, 3])))
        options = {"prior": prior, "concave": concave, "max_points": max_points,
                   "loss": loss, "random_state": random_state, "support": support}
        try:
            fits: list[Superquadric | ValueError] = list(fit_superquadrics(
                [points_obj[idx] for _, _, idx, _ in to_fit], **options))
        except ValueError:
            # A part the robust path's outlier filter left degenerate: find it, fit the
            # others one by one.
            fits = []
            for _, _, idx, _ in to_fit:
                try:
                    fits.append(fit_superquadrics([points_obj[idx]], **options)[0])
                except ValueError as exc:
                    fits.append(exc)
        for (slot, region, idx, graspable), sq in zip(to_fit, fits, strict=True):
            if isinstance(sq, ValueError):
                parts[slot] = Part(region, idx, reason=str(sq), graspable=graspable)
                logger.info("%s part not fitted: %s", region, sq)
                continue
            parts[slot] = Part(region, idx, sq, sq.primitive, True, None, graspable,
                               sq.primitive_margin)
    timings["fit"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_total
    points_obj = np.array(points_obj)
    points_obj.flags.writeable = False
    input_T_object = np.array(input_T_object)
    input_T_object.flags.writeable = False
    return ObjectModel(tuple(parts), points_obj, input_T_object, vertical, seg.major_axis,
                       frame, method, timings, seg, table_z)
