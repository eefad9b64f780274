"""Everyday objects with known parts, a virtual depth sensor, the bundled data files.

The generators that drive the hand and the simulation (simulated demonstrations, the
practice, the default KB's build) are experiments: :mod:`graspkb.synthesis.experiments`.
"""

from graspkb.kb._lazy import attach

# Public names -> the module that defines them, imported on first use.
_LAZY: dict[str, str] = {
    "OBJECTS": "graspkb.datasets.objects",
    "make_object": "graspkb.datasets.objects",
    "render_cloud": "graspkb.datasets.sensor",
    "EverydayObject": "graspkb.datasets.objects",
    "ObjectPart": "graspkb.datasets.objects",
    "Camera": "graspkb.datasets.sensor",
    "render": "graspkb.datasets.sensor",
    "object_names": "graspkb.datasets.objects",
    "bundled_data_dir": "graspkb.kb.paths",
    "default_kb_path": "graspkb.kb.paths",
}

__getattr__, __dir__, __all__ = attach(__name__, _LAZY)
