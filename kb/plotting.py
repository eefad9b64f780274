"""Heat maps of the knowledge base in the manner of the core paper's Figs. 13, 19 and 20.

matplotlib is imported here only, through the object-oriented API on an Agg canvas (no
global backend is set, nothing is shown).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .vocabulary import GRASP_IDS, PRIMITIVE_IDS, REGIONS, TASKS

if TYPE_CHECKING:  # pragma: no cover
    from .store import KnowledgeBase

__all__ = ["plot_kb"]


def _heatmap(ax, values, rows, cols, title, xlabel, ylabel, fig):
    """Draw ``values`` (shape (len(rows), len(cols)), probabilities) with a colour bar."""
    image = ax.imshow(values, vmin=0.0, vmax=max(float(np.max(values)), 1e-9), cmap="viridis",
                      aspect="auto", interpolation="nearest")
    ax.set_xticks(range(len(cols)), cols, rotation=90, fontsize=6)
    ax.set_yticks(range(len(rows)), rows, fontsize=6)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(xlabel, fontsize=8)
    ax.set_ylabel(ylabel, fontsize=8)
    fig.colorbar(image, ax=ax, fraction=0.04)


def plot_kb(kb: KnowledgeBase, path: str | Path, object_name: str | None = None,
            dpi: int = 120) -> Path:
    """Write a PNG with the pair table (Fig. 13), ``P(G | Q)`` (Fig. 19) and an object's
    component table (Fig. 20; the first known object unless ``object_name``) or, with no
    objects, the task-conditioned primitive table ``P(q | T)`` (Eq. 28).

    Parameters
    ----------
    kb : KnowledgeBase
        The knowledge base whose derived tables (``kb.derived``) are drawn.
    path : str or Path
        The picture to write, replaced atomically; its suffix picks the format (``.png``).
    object_name : str or None
        The object whose component table fills the lower panel; the first known object
        when None.
    dpi : int
        Resolution in dots per inch (the figure is 16 x 11 inches).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        ``object_name`` is not an object of the knowledge base.
    OSError
        ``path`` cannot be written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from . import inference as inf

    d = kb.derived
    fig = Figure(figsize=(16, 11))
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 2, width_ratios=[1, 1.6])
    _heatmap(fig.add_subplot(grid[0, 0]), d.preference.T, PRIMITIVE_IDS, PRIMITIVE_IDS,
             "Fig. 13: P(q_i chosen | pair q_i, q_j)", "q_i", "q_j", fig)
    _heatmap(fig.add_subplot(grid[0, 1]), d.grasp_given_primitive, PRIMITIVE_IDS, GRASP_IDS,
             "Fig. 19: P(G | Q) (Eq. 29 smoothing)", "grasp type", "primitive", fig)
    ax = fig.add_subplot(grid[1, :])
    if d.objects:
        name = object_name if object_name is not None else d.objects[0]
        if name not in d.objects:
            raise ValueError(f"object {name!r} is not in the knowledge base; known: "
                             f"{', '.join(d.objects)}")
        oi = d.objects.index(name)
        seen = [r for r in range(len(REGIONS)) if d.component_counts[oi, r].sum() > 0]
        table = d.components[oi][seen]
        _heatmap(ax, table.T, PRIMITIVE_IDS, [REGIONS[r] for r in seen],
                 f"Fig. 20: {name} — P(q | component)", "component (region)", "primitive",
                 fig)
    else:
        rows = []
        for ti in range(len(TASKS)):
            lik, prior = inf.task_likelihood(d.task_primitive, ti)
            rows.append(inf.part_posterior_task(lik, prior))
        _heatmap(ax, np.array(rows), TASKS, PRIMITIVE_IDS, "Eq. 28: P(q | T)", "primitive",
                 "task", fig)
    fig.suptitle(f"knowledge base {Path(kb.path).name}")
    fig.tight_layout()
    from graspkb.kb.files import atomic_write

    path = Path(path)
    with atomic_write(path, "wb") as fh:  # the old picture stays if this fails
        fig.savefig(fh, format=path.suffix[1:].lower() or None, dpi=dpi)
    return path
