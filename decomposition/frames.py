"""The object's own frame and shape from one view: the object-centred frame
(:func:`to_object_frame`) and the symmetric completion about the principal plane that
faces the camera (:func:`mirror_complete`). Units are metres."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb.constants import COLLINEAR_RTOL
from graspkb.kb.validation import check_points

__all__ = ["mirror_complete", "to_object_frame"]

Points = NDArray[np.float64]
Colors = NDArray[np.uint8]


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
    pts = check_points(points, min_points=1 if axes == "world" else 3,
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
    pts = check_points(points, min_points=3, what="mirror_complete")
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

