"""The bundled default knowledge base and sample data, rebuilt deterministically.

``build_default_kb`` draws the paper-sized demonstration set of :mod:`datasets.demos`
(10 subjects, 510 shape demonstrations, one task trial per subject, everyday object and
task, the 78-pair questionnaire) into a temporary folder and learns every table from it
with :func:`learning.learn`, then fills the rank pool by the simulated practice of
:mod:`datasets.practice` (three instances of each bundled object, about three minutes on
two cores). Everything is seeded, so the same graspkb gives the same counts; the shipped
``datasets/data/default_kb.sqlite`` is such a build (a test rebuilds the learned tables and
compares the counts, another checks the practice ranked with them).

``build_samples`` writes the small bundled samples: the README demo cloud
``samples/mug_partial.ply`` (a Kinect-noise partial view of the standing mug, table
removed), the bottle and cereal-box clouds, and a small log set ``samples/demos/``.
"""

from __future__ import annotations

import logging
import shutil
import tempfile
from importlib import resources
from pathlib import Path

from graspkb.datasets.demos import generate_demonstrations
from graspkb.kb import constants

__all__ = ["DEFAULT_KB_SEED", "build_default_kb", "build_samples", "bundled_data_dir",
           "default_kb_path"]

logger = logging.getLogger(__name__)

DEFAULT_KB_SEED = 0
SAMPLE_CLOUDS = {  # object -> sensor resolution giving ~20 000 (mug) object points
    "mug": (352, 264),
    "bottle": (320, 240),
    "cereal_box": (320, 240),
}


def bundled_data_dir() -> Path:
    """The package's ``datasets/data`` folder."""
    return Path(str(resources.files("datasets") / "data"))


def default_kb_path() -> Path:
    """Where the bundled default knowledge base lives."""
    return bundled_data_dir() / "default_kb.sqlite"


def build_default_kb(path: str | Path | None = None, seed: int = DEFAULT_KB_SEED,
                     overwrite: bool = True, practice_instances: int | None = None,
                     workers: int = 2):
    """Generate the default demonstrations and learn the default knowledge base.

    Parameters
    ----------
    path : path, optional
        Output SQLite file (default: the bundled :func:`default_kb_path`). It is
        written to a temporary file first and moved into place, so a failed build
        leaves an existing file untouched.
    seed : int
        Seed of the demonstrations (the bundled file uses 0).
    overwrite : bool
        Replace an existing file (default); False refuses it.
    practice_instances : int, optional
        Practice instances per object for the rank pool (:func:`datasets.practice.practice`;
        default :data:`kb.constants.PRACTICE_INSTANCES`, about a minute per instance on two
        cores); 0 learns the demonstrations only.
    workers : int
        Processes of the practice.

    Returns
    -------
    learning.LearnSummary
    """
    from graspkb import learning

    if practice_instances is not None and int(practice_instances) < 0:
        raise ValueError(f"practice_instances must be >= 0 (0 = no practice), got "
                         f"{practice_instances}")
    path = default_kb_path() if path is None else Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass --overwrite to replace it")
    if path.exists() and path.is_dir():
        raise IsADirectoryError(f"{path} is a folder; give a .sqlite file name")
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="graspkb-default-kb-") as tmp:
        demos = generate_demonstrations(Path(tmp) / "demos", seed=seed)
        staging = Path(tmp) / "default_kb.sqlite"
        summary = learning.learn(list(demos.logs), demos.models_dir, staging,
                                 questionnaire=demos.questionnaire, random_state=seed)
        n_practice = (constants.PRACTICE_INSTANCES if practice_instances is None
                      else int(practice_instances))
        if n_practice > 0:
            from graspkb.datasets.practice import practice

            result = practice(staging, "all", n_practice, workers=workers)
            logger.info("practice: %d trials, %d lifted, %.0f s", result["trials"],
                        result["successes"], result["seconds"])
        shutil.move(str(staging), path)
    logger.info("default knowledge base written to %s", path)
    return summary


def build_samples(out_dir: str | Path | None = None, seed: int = DEFAULT_KB_SEED) -> Path:
    """Write the bundled sample clouds and the small sample log set into ``out_dir``.

    Default: the package's ``datasets/data/samples``. Returns the folder.
    """
    from graspkb.datasets.objects import make_object
    from graspkb.datasets.sensor import render_cloud
    from graspkb.decomposition import save_cloud

    out = bundled_data_dir() / "samples" if out_dir is None else Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name, resolution in SAMPLE_CLOUDS.items():
        points, colors = render_cloud(make_object(name), noise="kinect", table=False,
                                      resolution=resolution, seed=seed)
        save_cloud(out / f"{name}_partial.ply", points, colors)
    generate_demonstrations(out / "demos", subjects=2, objects=["mug", "bottle"],
                            primitives=["cylinder"], seed=seed, overwrite=True)
    return out
