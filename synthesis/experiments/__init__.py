"""Experiments: the simulated demonstrations, the practice that fills the rank pool, and the
default knowledge base built from both (the evaluation joins them when the simulation's
subpackage lands). They sit above the simulation and the planner, which they drive, and
below the command line."""

from graspkb.kb._lazy import attach

# Public names -> the module that defines them, imported on first use.
_LAZY: dict[str, str] = {
    "generate_demonstrations": "graspkb.synthesis.experiments.demos",
    "build_default_kb": "graspkb.synthesis.experiments.default_kb",
    "build_samples": "graspkb.synthesis.experiments.default_kb",
    "practice": "graspkb.synthesis.experiments.practice",
}

__getattr__, __dir__, __all__ = attach(__name__, _LAZY)
