"""Object decomposition: cloud I/O and cleaning, segmentation, superquadrics, primitives."""

from kb._lazy import attach

# Public names -> the module that defines them, imported on first use.
_LAZY: dict[str, str] = {
    # I/O and cleaning
    "load_cloud": "decomposition.io",
    "save_cloud": "decomposition.io",
    "sample_mesh": "decomposition.io",
    "remove_nonfinite": "decomposition.cleaning",
    "voxel_downsample": "decomposition.cleaning",
    "remove_statistical_outliers": "decomposition.cleaning",
    "remove_radius_outliers": "decomposition.cleaning",
    "segment_plane": "decomposition.cleaning",
    "remove_table": "decomposition.cleaning",
    "crop_box": "decomposition.cleaning",
    "saturation_filter": "decomposition.cleaning",
    "to_object_frame": "decomposition.cleaning",
    "table_frame": "decomposition.cleaning",
    "mirror_complete": "decomposition.cleaning",
    "clean_cloud": "decomposition.cleaning",
    "CleaningOptions": "decomposition.cleaning",
    # segmentation, superquadrics, object model
    "Superquadric": "decomposition.superquadric",
    "fit_superquadric": "decomposition.superquadric",
    "fit_superquadrics": "decomposition.superquadric",
    "classify_primitive": "decomposition.primitives",
    "Part": "decomposition.model",
    "ObjectModel": "decomposition.model",
    "decompose": "decomposition.model",
    "segment_major_axis": "decomposition.segmentation",
    "segment_gmm": "decomposition.segmentation",
    "Segmentation": "decomposition.segmentation",
    "plot_model": "decomposition.plotting",
    "export_glb": "decomposition.plotting",
}

__getattr__, __dir__, __all__ = attach(__name__, _LAZY)
