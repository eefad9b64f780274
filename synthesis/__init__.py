"""Grasp synthesis: grasp lists and hand poses, the hand model, pybullet execution, the CLI."""

from graspkb.kb._lazy import attach

# Public names -> the module that defines them, imported on first use.
_LAZY: dict[str, str] = {
    "GraspCandidate": "graspkb.synthesis.formats.grasp_list",
    "synthesize": "graspkb.synthesis.planning.query",
    "synthesize_query": "graspkb.synthesis.planning.query",
    "GraspQuery": "graspkb.synthesis.planning.query",
    "read_grasp_list": "graspkb.synthesis.formats.grasp_list",
    "write_grasp_list": "graspkb.synthesis.formats.grasp_list",
    "HandModel": "graspkb.synthesis.hand",
    "Attempt": "graspkb.synthesis.execution",
    "execute": "graspkb.synthesis.execution",
    "evaluate": "graspkb.synthesis.evaluation",
    "retarget": "graspkb.synthesis.replay",
}

__getattr__, __dir__, __all__ = attach(__name__, _LAZY)
