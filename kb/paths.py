"""Where graspkb's files live: the bundled data, the default knowledge base, the cache.

The bundled data are package resources of ``graspkb.datasets`` (its ``data/`` folder);
they are looked up by name, so the core needs no import of the data layer.
"""

from __future__ import annotations

import os
import tempfile
from importlib import resources
from pathlib import Path

__all__ = ["bundled_data_dir", "cache_dir", "default_kb_path"]


def bundled_data_dir() -> Path:
    """The installed package's ``graspkb/datasets/data`` folder (samples, the default KB).

    Returns
    -------
    Path
        The folder inside the installed ``graspkb.datasets`` package (not the repository
        checkout unless graspkb is installed editable from it).
    """
    return Path(str(resources.files("graspkb.datasets") / "data"))


def default_kb_path() -> Path:
    """Where the bundled default knowledge base lives (``data/default_kb.sqlite``).

    Returns
    -------
    Path
        ``bundled_data_dir() / "default_kb.sqlite"``; not checked for existence.
    """
    return bundled_data_dir() / "default_kb.sqlite"


def cache_dir() -> Path:
    """Directory for generated files (URDFs, convex decompositions).

    Returns
    -------
    Path
        ``$GRASPKB_CACHE`` if set, else ``<tmp>/graspkb-cache``; created on demand.
    """
    root = Path(os.environ.get("GRASPKB_CACHE") or Path(tempfile.gettempdir()) / "graspkb-cache")
    root.mkdir(parents=True, exist_ok=True)
    return root
