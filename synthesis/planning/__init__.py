"""Grasp planning: from a point cloud to a ranked grasp list (core paper Algorithm 4).

:mod:`.query` runs the algorithm's stages (decompose, infer, score every hand pose,
rank); :mod:`.candidates` scores the hand poses of the parts; :mod:`.rank_pool` holds the
rank pool's counts and kernel. The result's file format is
:mod:`synthesis.formats.grasp_list`.
"""

from graspkb.kb._lazy import attach

_LAZY: dict[str, str] = {
    "GraspQuery": "graspkb.synthesis.planning.query",
    "MIN_POINTS": "graspkb.synthesis.planning.query",
    "query_points": "graspkb.synthesis.planning.query",
    "synthesize": "graspkb.synthesis.planning.query",
    "synthesize_query": "graspkb.synthesis.planning.query",
}

__getattr__, __dir__, __all__ = attach(__name__, _LAZY)
