"""Pictures and 3-D exports of a decomposition (matplotlib and trimesh imported inside)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .model import ObjectModel
from .superquadric import Superquadric

__all__ = ["REGION_COLORS", "export_glb", "plot_model", "wireframe_grid"]

# Algorithm 1, step 6: top red, middle blue, bottom green; a single `whole` part is grey.
REGION_COLORS: dict[str, tuple[int, int, int]] = {
    "top": (220, 30, 30),
    "middle": (30, 60, 220),
    "bottom": (30, 160, 50),
    "whole": (128, 128, 128),
}
_UNLABELLED = (20, 20, 20)


def wireframe_grid(sq: Superquadric, n_lat: int = 16, n_lon: int = 24
                   ) -> tuple[NDArray, NDArray, NDArray]:
    """The surface as X, Y, Z grids, for matplotlib's ``plot_wireframe``.

    A latitude-longitude grid of directions projected radially onto the surface.

    Parameters
    ----------
    sq : Superquadric
        The shape, drawn in its outer frame.
    n_lat, n_lon : int
        Grid intervals in latitude and longitude.

    Returns
    -------
    X, Y, Z : ndarray, shape (n_lat + 1, n_lon + 1)
        Coordinates of the grid points in the outer frame (m).
    """
    lat = np.linspace(-np.pi / 2, np.pi / 2, n_lat + 1)
    lon = np.linspace(-np.pi, np.pi, n_lon + 1)
    lat_g, lon_g = np.meshgrid(lat, lon, indexing="ij")
    unit = np.stack([np.cos(lat_g) * np.cos(lon_g), np.cos(lat_g) * np.sin(lon_g),
                     np.sin(lat_g)], axis=-1).reshape(-1, 3) * sq.scale
    local = sq.project_to_surface(unit)
    world = local @ sq.rotation.T + sq.translation
    shape = lat_g.shape
    return world[:, 0].reshape(shape), world[:, 1].reshape(shape), world[:, 2].reshape(shape)


def _point_colors(model: ObjectModel) -> NDArray[np.uint8]:
    colors = np.tile(np.array(_UNLABELLED, dtype=np.uint8), (len(model.points), 1))
    for part in model.parts:
        colors[part.indices] = REGION_COLORS[part.region]
    return colors


def plot_model(model: ObjectModel, path: str | os.PathLike[str] | None = None, *,
               max_points: int = 20000, title: str | None = None, seed: int = 0) -> Any:
    """Cloud coloured by part with each fitted superquadric as a wireframe.

    Drawn in the object frame (metres).

    Parameters
    ----------
    model : ObjectModel
        The decomposition to draw.
    path : str or os.PathLike, optional
        Save the figure there (PNG, 150 dpi) and close it.
    max_points : int
        Draw at most this many of the cloud's points (a seeded subsample).
    title : str, optional
        The figure's title.
    seed : int
        Seed of the subsample.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    pts = model.points
    colors = _point_colors(model) / 255.0
    if len(pts) > max_points:  # keep the figure light; seeded so pictures are repeatable
        keep = np.random.default_rng(seed).choice(len(pts), max_points, replace=False)
        pts, colors = pts[keep], colors[keep]
    ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], c=colors, s=1.5, depthshade=False)
    for part in model.parts:
        if part.superquadric is None:
            continue
        x, y, z = wireframe_grid(part.superquadric)
        ax.plot_wireframe(x, y, z, color=np.array(REGION_COLORS[part.region]) / 255.0,
                          linewidth=0.4, alpha=0.6)
    lo, hi = model.points.min(axis=0), model.points.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 * 1.1
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    names = ", ".join(f"{p.region}: {p.primitive or 'not fitted'}" for p in model.parts)
    ax.set_title(title or f"{model.method} ({model.frame} frame)\n{names}", fontsize=9)
    if path is not None:
        from graspkb.kb.files import atomic_write

        try:
            with atomic_write(path, "wb") as fh:  # the old picture stays if this fails
                fig.savefig(fh, format=os.path.splitext(path)[1][1:].lower() or None,
                            dpi=150, bbox_inches="tight")
        finally:
            plt.close(fig)
    return fig


def export_glb(model: ObjectModel, path: str | os.PathLike[str], *, frame: str = "object",
               resolution: int = 32) -> None:
    """Write a GLB scene: the cloud (coloured by part) and one mesh per superquadric.

    Parameters
    ----------
    model : ObjectModel
    path : str or PathLike
        Output ``.glb`` file.
    frame : {"object", "world"}
        Coordinates of the scene: the model's object frame or the input (world) frame.
    resolution : int
        Latitude rings of each superquadric mesh.
    """
    import trimesh

    if frame not in ("object", "world"):
        raise ValueError(f"frame must be 'object' or 'world', got {frame!r}")
    transform = model.input_T_object if frame == "world" else np.eye(4)
    scene = trimesh.Scene()
    colors = _point_colors(model)
    rgba = np.hstack([colors, np.full((len(colors), 1), 255, dtype=np.uint8)])
    cloud = trimesh.PointCloud(model.points, colors=rgba)
    scene.add_geometry(cloud, node_name="points", geom_name="points", transform=transform)
    for part in model.parts:
        if part.superquadric is None:
            continue
        mesh = part.superquadric.to_mesh(resolution)
        mesh.visual.face_colors = (*REGION_COLORS[part.region], 140)
        name = f"{part.region}_{part.primitive}"
        scene.add_geometry(mesh, node_name=name, geom_name=name, transform=transform)
    from graspkb.kb.files import atomic_write

    data = scene.export(file_type="glb")
    with atomic_write(path, "wb") as fh:
        fh.write(data)
