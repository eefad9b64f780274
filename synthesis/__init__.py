"""Grasp synthesis: grasp lists and hand poses, the hand model, pybullet execution, the CLI."""

from kb._lazy import attach

# Public names -> the module that defines them, imported on first use.
_LAZY: dict[str, str] = {
    "GraspCandidate": "synthesis.grasp_list",
    "synthesize": "synthesis.grasp_list",
    "synthesize_query": "synthesis.grasp_list",
    "GraspQuery": "synthesis.grasp_list",
    "read_grasp_list": "synthesis.grasp_list",
    "write_grasp_list": "synthesis.grasp_list",
    "HandModel": "synthesis.hand",
    "Attempt": "synthesis.execution",
    "execute": "synthesis.execution",
    "evaluate": "synthesis.evaluation",
    "retarget": "synthesis.replay",
}

__getattr__, __dir__, __all__ = attach(__name__, _LAZY)
