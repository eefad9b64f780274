"""Object decomposition: cloud I/O and cleaning, segmentation, superquadrics, primitives."""

from graspkb.kb._lazy import attach

# Public names -> the module that defines them, imported on first use.
_LAZY: dict[str, str] = {
    # I/O and cleaning
    "load_cloud": "graspkb.decomposition.io",
    "save_cloud": "graspkb.decomposition.io",
    "sample_mesh": "graspkb.decomposition.io",
    "remove_nonfinite": "graspkb.decomposition.cleaning",
    "voxel_downsample": "graspkb.decomposition.cleaning",
    "remove_statistical_outliers": "graspkb.decomposition.cleaning",
    "remove_radius_outliers": "graspkb.decomposition.cleaning",
    "segment_plane": "graspkb.decomposition.cleaning",
    "remove_table": "graspkb.decomposition.cleaning",
    "crop_box": "graspkb.decomposition.cleaning",
    "saturation_filter": "graspkb.decomposition.cleaning",
    "to_object_frame": "graspkb.decomposition.cleaning",
    "table_frame": "graspkb.decomposition.cleaning",
    "mirror_complete": "graspkb.decomposition.cleaning",
    "clean_cloud": "graspkb.decomposition.cleaning",
    "CleaningOptions": "graspkb.decomposition.cleaning",
    # segmentation, superquadrics, object model
    "Superquadric": "graspkb.decomposition.superquadric",
    "fit_superquadric": "graspkb.decomposition.superquadric",
    "fit_superquadrics": "graspkb.decomposition.superquadric",
    "classify_primitive": "graspkb.decomposition.primitives",
    "Part": "graspkb.decomposition.model",
    "ObjectModel": "graspkb.decomposition.model",
    "decompose": "graspkb.decomposition.model",
    "segment_major_axis": "graspkb.decomposition.segmentation",
    "segment_gmm": "graspkb.decomposition.segmentation",
    "Segmentation": "graspkb.decomposition.segmentation",
    "plot_model": "graspkb.decomposition.plotting",
    "export_glb": "graspkb.decomposition.plotting",
}

__getattr__, __dir__, __all__ = attach(__name__, _LAZY)
