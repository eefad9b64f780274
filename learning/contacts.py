"""Contact points to object parts: the region the human chose (core Section 4.4).

The object model (a mesh or cloud in the object's own frame, ``models/<object>.<ext>``) is
decomposed once (:func:`decomposition.decompose`) and its points are binned into an
occupancy grid whose voxels carry the part label of the points they hold (majority).
For every stable-grasp frame the fingertips in contact (force above the threshold) are
moved into the object frame with the logged object pose (``object_T_tracker``); each
finger's contact is its mean object-frame position over the frames it touches, and it
falls on the part of the nearest occupied voxel. The part with most contact frames wins:
the region chosen. A contact farther than ``max_distance`` from every voxel is not on the
object and is ignored.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants
from graspkb.kb.vocabulary import PRIMITIVE_IDS

__all__ = ["MODEL_EXTENSIONS", "OccupancyGrid", "ObjectParts", "find_model",
           "occupancy_grid", "load_object_parts", "assign_contacts", "majority_part"]

logger = logging.getLogger(__name__)

MODEL_EXTENSIONS: tuple[str, ...] = (".obj", ".ply", ".stl", ".off", ".glb", ".pcd", ".npy",
                                     ".npz", ".xyz")


@dataclass(frozen=True)
class OccupancyGrid:
    """Occupied voxels of an object with the part label of each.

    Attributes
    ----------
    voxel : float
        Edge length (m).
    centres : ndarray, shape (m, 3)
        Centres of the occupied voxels, object frame of the decomposition (m).
    labels : ndarray of int, shape (m,)
        Index of the part (into ``ObjectModel.parts``) most points of the voxel belong to.
    """

    voxel: float
    centres: NDArray[np.float64]
    labels: NDArray[np.intp]
    _tree: object = field(default=None, repr=False, compare=False)

    def nearest(self, points: ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """Part label of the nearest occupied voxel and the distance to its centre."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        distance, index = self._tree.query(points)  # type: ignore[attr-defined]
        return self.labels[index], distance


def occupancy_grid(points: ArrayLike, labels: ArrayLike,
                   voxel: float = constants.CONTACT_VOXEL_SIZE) -> OccupancyGrid:
    """Voxelise labelled points; each occupied voxel takes its points' majority label.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Metres.
    labels : array_like of int, shape (n,)
        Part index per point (non-negative).
    voxel : float
        Edge length (m).
    """
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=np.float64)
    labels = np.asarray(labels, dtype=np.intp)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise ValueError(f"points must have shape (n, 3) with n > 0, got {points.shape}")
    if labels.shape != (len(points),) or np.any(labels < 0):
        raise ValueError("labels must be one non-negative part index per point")
    if voxel <= 0:
        raise ValueError(f"voxel must be positive, got {voxel}")
    cells = np.floor(points / voxel).astype(np.int64)
    cell_ids, inverse = np.unique(cells, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    n_labels = int(labels.max()) + 1
    votes = np.zeros((len(cell_ids), n_labels), dtype=np.int64)
    np.add.at(votes, (inverse, labels), 1)
    centres = (cell_ids + 0.5) * voxel
    voxel_labels = votes.argmax(axis=1)
    return OccupancyGrid(voxel, centres, voxel_labels, cKDTree(centres))


@dataclass(frozen=True)
class ObjectParts:
    """A decomposed object model ready for contact assignment.

    Attributes
    ----------
    name : str
    model : decomposition.ObjectModel
    grid : OccupancyGrid
        In the decomposition's object frame.
    object_T_model : ndarray, shape (4, 4)
        Maps the model file's coordinates (the logged object frame) into the
        decomposition's object frame.
    regions : tuple of str
        Region of each part.
    primitives : tuple of str or None
        Primitive of each part; all equal to the object name when it is a primitive id
        (the single-primitive objects of core Section 4.5).
    """

    name: str
    model: object
    grid: OccupancyGrid
    object_T_model: NDArray[np.float64]
    regions: tuple[str, ...]
    primitives: tuple[str | None, ...]


def find_model(models_dir: str | Path, name: str) -> Path:
    """The model file of ``name`` in ``models_dir`` (first of :data:`MODEL_EXTENSIONS`).

    Raises
    ------
    FileNotFoundError
        No file for that object; the message names the folder and the extensions tried.
    """
    models_dir = Path(models_dir)
    if not models_dir.is_dir():
        raise FileNotFoundError(f"models folder {models_dir} not found; pass --models DIR "
                                "holding <object>.obj (or .ply, .stl, …)")
    for ext in MODEL_EXTENSIONS:
        path = models_dir / f"{name}{ext}"
        if path.is_file():
            return path
    raise FileNotFoundError(f"no model for object {name!r} in {models_dir} (tried "
                            f"{', '.join(MODEL_EXTENSIONS)})")


def load_object_parts(models_dir: str | Path, name: str,
                      voxel: float = constants.CONTACT_VOXEL_SIZE,
                      random_state: int | None = 0) -> ObjectParts:
    """Load, decompose (once) and voxelise the model of object ``name``."""
    from graspkb.decomposition import decompose, load_cloud

    from .wrist import invert_poses

    path = find_model(models_dir, name)
    points, _ = load_cloud(path)
    model = decompose(points, random_state=random_state)
    labels = np.full(len(model.points), -1, dtype=np.intp)
    for i, part in enumerate(model.parts):
        labels[np.asarray(part.indices, dtype=np.intp)] = i
    keep = labels >= 0
    grid = occupancy_grid(model.points[keep], labels[keep], voxel)
    regions = tuple(p.region for p in model.parts)
    if name in PRIMITIVE_IDS:
        primitives: tuple[str | None, ...] = (name,) * len(model.parts)
    else:
        primitives = tuple(p.primitive for p in model.parts)
    logger.info("%s: %d parts %s", name, len(regions), ", ".join(
        f"{r}={q}" for r, q in zip(regions, primitives, strict=True)))
    return ObjectParts(name, model, grid, invert_poses(np.asarray(model.input_T_object)),
                       regions, primitives)


def assign_contacts(parts: ObjectParts, points_model: ArrayLike,
                    max_distance: float = constants.CONTACT_MAX_DISTANCE,
                    ) -> NDArray[np.intp]:
    """Part index of each contact point, -1 when it is off the object.

    Parameters
    ----------
    points_model : array_like, shape (k, 3)
        Contact points in the model file's frame (the logged object frame), metres.
    """
    pts = np.asarray(points_model, dtype=np.float64).reshape(-1, 3)
    t = parts.object_T_model
    local = pts @ t[:3, :3].T + t[:3, 3]
    label, distance = parts.grid.nearest(local)
    return np.where(distance <= max_distance, label, -1)


def majority_part(groups: ArrayLike, part: ArrayLike, weights: ArrayLike,
                  n_groups: int) -> NDArray[np.intp]:
    """Per group (trial), the part with the largest total weight; -1 without contacts.

    Ties go to the lower part index (the part nearer the top).
    """
    groups = np.asarray(groups, dtype=np.intp)
    part = np.asarray(part, dtype=np.intp)
    weights = np.asarray(weights, dtype=np.float64)
    ok = part >= 0
    n_parts = int(part.max()) + 1 if ok.any() else 1
    votes = np.zeros((n_groups, n_parts))
    np.add.at(votes, (groups[ok], part[ok]), weights[ok])
    winner = votes.argmax(axis=1)
    return np.where(votes.max(axis=1) > 0, winner, -1)
