"""Everyday objects with known parts, a virtual depth sensor, simulated demonstrations."""

from kb._lazy import attach

# Public names -> the module that defines them, imported on first use.
_LAZY: dict[str, str] = {
    "OBJECTS": "datasets.objects",
    "make_object": "datasets.objects",
    "render_cloud": "datasets.sensor",
    "generate_demonstrations": "datasets.demos",
    "EverydayObject": "datasets.objects",
    "ObjectPart": "datasets.objects",
    "Camera": "datasets.sensor",
    "render": "datasets.sensor",
    "build_default_kb": "datasets.default_kb",
    "practice": "datasets.practice",
    "object_names": "datasets.objects",
}

__getattr__, __dir__, __all__ = attach(__name__, _LAZY)
