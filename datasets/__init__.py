"""Everyday objects with known parts, a virtual depth sensor, simulated demonstrations."""

from graspkb.kb._lazy import attach

# Public names -> the module that defines them, imported on first use.
_LAZY: dict[str, str] = {
    "OBJECTS": "graspkb.datasets.objects",
    "make_object": "graspkb.datasets.objects",
    "render_cloud": "graspkb.datasets.sensor",
    "generate_demonstrations": "graspkb.datasets.demos",
    "EverydayObject": "graspkb.datasets.objects",
    "ObjectPart": "graspkb.datasets.objects",
    "Camera": "graspkb.datasets.sensor",
    "render": "graspkb.datasets.sensor",
    "build_default_kb": "graspkb.datasets.default_kb",
    "practice": "graspkb.datasets.practice",
    "object_names": "graspkb.datasets.objects",
}

__getattr__, __dir__, __all__ = attach(__name__, _LAZY)
