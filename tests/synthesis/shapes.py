"""Hand-built object models for the synthesis tests (shared helpers, no tests): the
superquadrics of a can, a box and a two-part object, and the ObjectModel a query takes."""

from __future__ import annotations

import numpy as np

from graspkb.decomposition.model import ObjectModel, Part
from graspkb.decomposition.segmentation import Segmentation
from graspkb.decomposition.superquadric import Superquadric


def make_model(parts: list[tuple[str, Superquadric]], world_centre, vertical=True,
               n=200) -> ObjectModel:
    """An ObjectModel from superquadrics given in the object frame (origin world_centre)."""
    pts, idx, out_parts, start = [], [], [], 0
    for k, (region, sq) in enumerate(parts):
        p = sq.sample_surface(n, seed=k)
        pts.append(p)
        ind = np.arange(start, start + n)
        idx.append(ind)
        start += n
        out_parts.append(Part(region, ind, sq, sq.primitive, True, None))
    points = np.vstack(pts)
    T = np.eye(4)
    T[:3, 3] = world_centre
    seg = Segmentation(tuple(r for r, _ in parts), tuple(idx), 2, 0.2, np.zeros(3),
                       (0.0,), "major-axis", np.arange(start))
    return ObjectModel(tuple(out_parts), points, T, vertical, 2, "axis", "major-axis", {},
                       seg)


def cylinder(r, half_h, centre):
    """An upright cylinder-like superquadric: radius r, half-height half_h (m)."""
    return Superquadric(np.array([r, r, half_h]), (0.1, 1.0), np.asarray(centre, float))


def box(a, centre, rotation=None):
    """A box-like superquadric of half-sizes a (m)."""
    return Superquadric(np.asarray(a, float), (0.1, 0.1), np.asarray(centre, float),
                        np.eye(3) if rotation is None else rotation)


def two_part_object():
    """Standing: a cylinder (r 3 cm, 10 cm tall) on a box (6 x 4 x 10 cm); centroid 10 cm up."""
    return make_model([("top", cylinder(0.03, 0.05, [0, 0, 0.05])),
                       ("bottom", box([0.03, 0.02, 0.05], [0, 0, -0.05]))], [0, 0, 0.1])
