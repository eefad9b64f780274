"""Learning knowledge-base tables from human grasp demonstrations."""

from kb._lazy import attach

# Public names -> the module that defines them, imported on first use.
_LAZY: dict[str, str] = {
    "learn": "learning.pipeline",
    "read_log": "learning.logs",
    "LearnSummary": "learning.pipeline",
    "learn_records": "learning.records",
    "read_records": "learning.records",
    "RecordsSummary": "learning.records",
    "StableGraspDetector": "learning.stable",
    "PsiGraspClassifier": "learning.grasp_detection",
    "GaussianGraspClassifier": "learning.grasp_detection",
    "evaluate_detectors": "learning.grasp_detection",
}

__getattr__, __dir__, __all__ = attach(__name__, _LAZY)
