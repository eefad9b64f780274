"""graspkb knowledge base: vocabulary, stored tables and Bayesian inference."""

from __future__ import annotations

from ._lazy import attach
from .vocabulary import (
    APPROACHES,
    FINGER_PAIRS,
    FINGERS,
    GRASP_IDS,
    GRASPS,
    PRIMITIVE_IDS,
    PRIMITIVES,
    REGIONS,
    TASKS,
    Grasp,
    Primitive,
    grasp,
    primitive,
)

# Heavier public names are imported on first use so that `import kb` stays fast.
_LAZY = {
    "KnowledgeBase": "graspkb.kb.store",
    "KnowledgeBaseError": "graspkb.kb.store",
}

_getattr, _dir, _lazy_all = attach(__name__, _LAZY)
__getattr__ = _getattr

__all__ = [
    "APPROACHES",
    "FINGERS",
    "FINGER_PAIRS",
    "GRASPS",
    "GRASP_IDS",
    "PRIMITIVES",
    "PRIMITIVE_IDS",
    "REGIONS",
    "TASKS",
    "Grasp",
    "Primitive",
    "grasp",
    "primitive",
    *_lazy_all,
]
