"""Pictures of a grasp query: the parts (Fig. 24 of the core paper) and the grasp frames.

:func:`plot_query` draws the cloud and each part's superquadric, the most probable graspable
part in red (as Fig. 24: "the marked quadratics in red are the object parts with higher
probability to be the graspable part"), and the top-K grasp frames as RGB axes (x red,
y green, z blue) with a line to their pre-grasp. :func:`export_query` writes the same scene
as a GLB: the cloud, the superquadrics and a hand marker (palm and finger slabs) per grasp.
Both are in the world frame. matplotlib and trimesh are imported here only.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from graspkb.kb import constants as C

__all__ = ["export_query", "plot_query"]

_RED = (0.85, 0.1, 0.1)
_GREY = (0.55, 0.6, 0.7)
_AXIS_RGB = ((1.0, 0.0, 0.0), (0.0, 0.7, 0.0), (0.0, 0.0, 1.0))


def _best_part(q: Any) -> str | None:
    return max(q.part_posterior.items(), key=lambda kv: kv[1])[0] if q.part_posterior else None


def _world(q: Any) -> NDArray[np.float64]:
    return np.asarray(q.model.input_T_object, dtype=np.float64)


def plot_query(q: Any, path: str | Path, top_k: int = 5, axis_length: float = 0.04) -> Path:
    """Draw a query's parts and its ``top_k`` best grasp frames to an image file.

    Parameters
    ----------
    q : synthesis.planning.query.GraspQuery
    path : str or Path
        Image file (format from the suffix: .png, .pdf, .svg).
    top_k : int
        How many grasp frames to draw.
    axis_length : float
        Length of the drawn frame axes (m).

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    T = _world(q)
    best = _best_part(q)
    fig = plt.figure(figsize=(7, 7))
    ax = fig.add_subplot(projection="3d")
    pts = q.model.points @ T[:3, :3].T + T[:3, 3]
    step = max(1, len(pts) // 3000)
    for part in q.model.parts:
        colour = _RED if part.region == best else _GREY
        idx = part.indices[::step]
        ax.scatter(*pts[idx].T, s=1, color=colour, alpha=0.35)
        if part.superquadric is not None:
            mesh = part.superquadric.to_mesh(resolution=20)
            v = np.asarray(mesh.vertices) @ T[:3, :3].T + T[:3, 3]
            faces = v[np.asarray(mesh.faces)]
            ax.add_collection3d(Poly3DCollection(faces, facecolor=colour, alpha=0.25,
                                                 edgecolor="none"))
            label = f"{part.region}: {part.primitive} ({q.part_posterior.get(part.region, 0):.2f})"
            ax.text(*(T[:3, :3] @ part.superquadric.translation + T[:3, 3]), label, fontsize=7)
    for c in q.candidates[:top_k]:
        G = T @ c.object_T_grasp
        P = T @ c.object_T_pregrasp
        for k in range(3):
            end = G[:3, 3] + axis_length * G[:3, k]
            ax.plot(*np.column_stack([G[:3, 3], end]), color=_AXIS_RGB[k], lw=2)
        ax.plot(*np.column_stack([P[:3, 3], G[:3, 3]]), color="k", lw=0.8, ls="--")
        ax.text(*G[:3, 3], f"#{c.rank} {c.grasp} {c.approach}", fontsize=7)
    lo, hi = pts.min(axis=0) - 0.1, pts.max(axis=0) + 0.1
    centre, half = (lo + hi) / 2, float(np.max(hi - lo)) / 2
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(max(0.0, centre[2] - half) - 0.01, centre[2] + half)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    title = "graspable part in red" + (f"; identified as {q.identity}" if q.identity else "")
    ax.set_title(title + (f"; task {q.task}" if q.task else ""), fontsize=9)
    from graspkb.kb.files import atomic_write

    path = Path(path)
    try:
        with atomic_write(path, "wb") as fh:  # the old picture stays if this fails
            fig.savefig(fh, format=path.suffix[1:].lower() or None, dpi=120,
                        bbox_inches="tight")
    finally:
        plt.close(fig)
    return path


def _hand_marker(world_T_hand: NDArray[np.float64], colour: tuple[float, ...],
                 hand: str = "right") -> Any:
    """Palm and straight-finger slabs of the hand frame (DESIGN.md), as one trimesh."""
    import trimesh

    d = C.HAND_WRIST_TO_PALM
    palm = trimesh.creation.box(extents=(C.HAND_PALM_WIDTH, C.HAND_THICKNESS,
                                         C.HAND_PALM_LENGTH))
    palm.apply_translation((0.0, C.HAND_THICKNESS / 2, d))
    fingers = trimesh.creation.box(extents=(C.HAND_PALM_WIDTH * 0.8, C.HAND_THICKNESS * 0.7,
                                            C.HAND_FINGER_LENGTH))
    fingers.apply_translation((0.0, C.HAND_THICKNESS / 2,
                               d + C.HAND_PALM_LENGTH / 2 + C.HAND_FINGER_LENGTH / 2))
    thumb = trimesh.creation.box(extents=(0.04, C.HAND_THICKNESS * 0.7, 0.02))
    side = 1.0 if hand == "right" else -1.0  # the thumb is on the hand's +x (right) / -x
    thumb.apply_translation((side * (C.HAND_PALM_WIDTH / 2 + 0.02), C.HAND_THICKNESS / 2, d))
    marker = trimesh.util.concatenate([palm, fingers, thumb])
    marker.apply_transform(world_T_hand)
    rgba = np.array([*(np.asarray(colour) * 255), 200], dtype=np.uint8)
    marker.visual.face_colors = np.tile(rgba, (len(marker.faces), 1))
    return marker


def export_query(q: Any, path: str | Path, top_k: int = 5) -> Path:
    """Write a GLB scene: the cloud, the superquadrics, a hand marker per top-K grasp.

    The best-ranked hand is green, the others fade to blue; the thumb block shows the
    thumb's side (+x of a right hand, -x of a left one).

    Parameters
    ----------
    q : synthesis.planning.query.GraspQuery
        The query; its cloud and parts in the object frame (m).
    path : str or Path
        The GLB file (written whole or not at all).
    top_k : int
        How many grasps to mark.

    Returns
    -------
    Path
        ``path``.
    """
    import trimesh

    T = _world(q)
    best = _best_part(q)
    scene = trimesh.Scene()
    pts = q.model.points @ T[:3, :3].T + T[:3, 3]
    colours = np.tile(np.array([150, 150, 160, 255], dtype=np.uint8), (len(pts), 1))
    for part in q.model.parts:
        if part.region == best:
            colours[part.indices] = (220, 30, 30, 255)
    scene.add_geometry(trimesh.PointCloud(pts, colors=colours), node_name="cloud")
    for part in q.model.parts:
        if part.superquadric is None:
            continue
        mesh = part.superquadric.to_mesh(resolution=24)
        mesh.apply_transform(T)
        colour = _RED if part.region == best else _GREY
        rgba = np.array([*(np.asarray(colour) * 255), 90], dtype=np.uint8)
        mesh.visual.face_colors = np.tile(rgba, (len(mesh.faces), 1))
        scene.add_geometry(mesh, node_name=f"superquadric_{part.region}")
    shown = q.candidates[:top_k]
    for i, c in enumerate(shown):
        t = i / max(1, len(shown) - 1)
        colour = (0.1, 0.8 * (1 - t) + 0.2 * t, 0.2 + 0.7 * t)
        scene.add_geometry(_hand_marker(T @ c.object_T_grasp, colour, q.hand),
                           node_name=f"grasp_{c.rank}_{c.grasp}_{c.approach}")
    from graspkb.kb.files import atomic_write

    path = Path(path)
    data = scene.export(file_type="glb")
    with atomic_write(path, "wb") as fh:
        fh.write(data)
    return path
