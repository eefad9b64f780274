"""Learning knowledge-base tables from human grasp demonstrations."""

from graspkb.kb._lazy import attach

# Public names -> the module that defines them, imported on first use.
_LAZY: dict[str, str] = {
    "learn": "graspkb.learning.pipeline",
    "read_log": "graspkb.learning.logs",
    "LearnSummary": "graspkb.learning.pipeline",
    "StableGraspDetector": "graspkb.learning.stable",
    "PsiGraspClassifier": "graspkb.learning.grasp_detection",
    "GaussianGraspClassifier": "graspkb.learning.grasp_detection",
    "evaluate_detectors": "graspkb.learning.grasp_detection",
}

__getattr__, __dir__, __all__ = attach(__name__, _LAZY)
