"""Naming a superquadric as one of the 13 primitives (DESIGN.md, "The 13 primitives")."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from graspkb.kb import constants as C
from graspkb.kb.vocabulary import PRIMITIVES, Primitive

__all__ = ["classify_primitive", "scale_pattern"]

# Prototype exponent groups: primitives sharing one prototype (box/cuboid/cube at
# (0.1, 0.1), ellipsoid/sphere at (1, 1)) are told apart by their scales only.
_GROUPS: dict[tuple[float, float], tuple[Primitive, ...]] = {}
for _p in PRIMITIVES:
    _GROUPS.setdefault(_p.eps, ())
    _GROUPS[_p.eps] = (*_GROUPS[_p.eps], _p)
_PROTOTYPES = np.array(list(_GROUPS), dtype=np.float64)  # (n_groups, 2)
_GROUP_MEMBERS = list(_GROUPS.values())


def scale_pattern(scale: ArrayLike, ratio: float = C.SCALE_ALIKE_RATIO) -> str:
    """``"all_alike"``, ``"two_alike"`` or ``"all_differ"`` for scales (a1, a2, a3).

    Two scales are alike when the larger over the smaller is at most ``ratio`` (1.2).
    All alike: max/min of the three ≤ ratio. Two alike: not all alike, but at least one
    pair alike (the relation is not transitive: 1.0, 1.15, 1.3 is "two alike").
    """
    a = np.sort(np.asarray(scale, dtype=np.float64))
    if a.shape != (3,) or not np.all(a > 0) or not np.isfinite(a).all():
        raise ValueError(f"scale must be three positive numbers, got {np.asarray(scale)!r}")
    if a[2] <= ratio * a[0]:
        return "all_alike"
    if a[1] <= ratio * a[0] or a[2] <= ratio * a[1]:
        return "two_alike"
    return "all_differ"


def _accepts(rule: str, pattern: str) -> bool:
    if rule == "any":
        return True
    if rule == "not_all_alike":
        return pattern != "all_alike"
    return rule == pattern


def classify_primitive(scale: ArrayLike, eps: ArrayLike) -> tuple[str, float]:
    """Name a superquadric by its exponents and scales.

    The rules of DESIGN.md combine in two steps:

    1. **Exponents first.** The nearest prototype (Euclidean distance in the (e1, e2)
       plane) among the ten distinct prototype points wins. Exact ties go to the
       prototype listed first in ``kb.vocabulary.PRIMITIVES`` (stable, so the result is
       deterministic).
    2. **Then scales**, inside the winning prototype group only: at (0.1, 0.1) all three
       scales alike → ``cube``, exactly two alike → ``cuboid``, all differ → ``box``;
       at (1, 1) all alike → ``sphere``, otherwise ``ellipsoid``. Scales never move a
       superquadric to another exponent group.

    Parameters
    ----------
    scale : array_like, shape (3,)
        a1, a2, a3 (m).
    eps : array_like, shape (2,)
        e1, e2.

    Returns
    -------
    primitive_id : str
    margin : float
        Distance in the (e1, e2) plane from the exponents to the runner-up prototype
        minus the distance to the winning one (≥ 0; near 0 means ambiguous). Primitives
        of the same group share a prototype, so the runner-up is the nearest OTHER
        prototype point.
    """
    e = np.asarray(eps, dtype=np.float64)
    if e.shape != (2,) or not np.isfinite(e).all() or np.any(e <= 0):
        raise ValueError(f"eps must be two positive numbers (e1, e2), got {np.asarray(eps)!r}")
    pattern = scale_pattern(scale)
    dist = np.hypot(*(_PROTOTYPES - e).T)
    order = np.argsort(dist, kind="stable")
    best, runner_up = order[0], order[1]
    margin = float(dist[runner_up] - dist[best])
    for p in _GROUP_MEMBERS[best]:
        if _accepts(p.scales, pattern):
            return p.id, margin
    raise AssertionError("the scale rules of a prototype group cover every pattern")
