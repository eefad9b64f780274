"""A virtual RGB-D sensor: point clouds of an object on a table, as a Kinect would see it.

Rendering is a z-buffer rasteriser in numpy rather than trimesh ray casting: trimesh's
pure-Python ray engine needs ``rtree`` (absent here) and, even with it, casts some
10^4 rays per second on these meshes, while rasterising visits each (pixel, triangle)
pair of the triangles' screen bounding boxes once, vectorised: a 20 000-point view takes
a few tens of milliseconds. Each hit is the exact intersection of the pixel's ray with
the winning triangle's plane, so a noise-free cloud lies on the mesh to rounding error.

Noise model (``noise="kinect"``), after K. Khoshelham and S. O. Elberink, "Accuracy and
Resolution of Kinect Depth Data for Indoor Mapping Applications", Sensors 12(2):1437-1454,
2012: a structured-light sensor measures disparity, and depth is
``Z = 1 / (c0 + c1 d)``, so the normalised disparity ``1 / (c1 Z)`` is what carries the
noise and the quantisation. With ``c1 = m / (f b) = 2.85e-3 1/m`` (their calibration) and a
disparity noise of 1/2 unit, the depth error is ``sigma_Z = 1.425e-3 Z^2`` m (their Eq. 11:
1.4 mm at 1 m, 3.6 cm at 5 m) and the depth resolution is one disparity unit,
``c1 Z^2`` (their 7 cm at 5 m). Points seen at grazing incidence (beyond 80 degrees from
the surface normal) return no depth, as with real structured light.

Frames: the cloud is in the WORLD frame (table top z = 0); the object stands at
``world_T_object`` (identity by default, so the object frame is the world frame). The
camera frame is the optical one (z forward, x right, y down).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Literal

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants

__all__ = ["Camera", "RenderedCloud", "look_at", "render", "render_cloud"]

logger = logging.getLogger(__name__)

TABLE_COLOR = (150, 112, 75)
TABLE_HALF_SIZE = 0.6  # m: table square around the object
NEAR = 0.05  # m: nearest depth the rasteriser keeps


def look_at(position: ArrayLike, target: ArrayLike) -> NDArray[np.float64]:
    """``world_T_camera`` of an optical-frame camera at ``position`` looking at ``target``."""
    pos = np.asarray(position, dtype=float).reshape(3)
    tgt = np.asarray(target, dtype=float).reshape(3)
    forward = tgt - pos
    norm = np.linalg.norm(forward)
    if not np.isfinite(norm) or norm < 1e-9:
        raise ValueError("camera position must differ from its target")
    forward /= norm
    up = np.array([0.0, 0.0, 1.0])
    if abs(forward @ up) > 0.999:  # looking straight down or up: image "up" is +x
        up = np.array([1.0, 0.0, 0.0])
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    world_T_camera = np.eye(4)
    world_T_camera[:3, 0], world_T_camera[:3, 1], world_T_camera[:3, 2] = right, down, forward
    world_T_camera[:3, 3] = pos
    return world_T_camera


@dataclass(frozen=True)
class Camera:
    """A pinhole depth camera.

    Attributes
    ----------
    world_T_camera : ndarray, shape (4, 4)
        Pose of the optical frame (z forward, x right, y down) in the world, m.
    resolution : tuple of int
        (width, height) in pixels.
    fov_y : float
        Vertical field of view, rad.
    """

    world_T_camera: NDArray[np.float64]
    resolution: tuple[int, int]
    fov_y: float

    @property
    def focal(self) -> float:
        """Focal length in pixels (square pixels)."""
        return 0.5 * self.resolution[1] / np.tan(0.5 * self.fov_y)

    @property
    def position(self) -> NDArray[np.float64]:
        return self.world_T_camera[:3, 3]


@dataclass(frozen=True)
class RenderedCloud:
    """A rendered cloud with what made each point.

    Attributes
    ----------
    points : ndarray, shape (n, 3)
        World frame, m.
    colors : ndarray, shape (n, 3), uint8
    part : ndarray, shape (n,), int
        Index into ``obj.parts`` of the part hit; -1 for the table.
    normals : ndarray, shape (n, 3)
        Unit surface normals (world frame) of the triangles hit.
    cameras : tuple of Camera
        The view or views rendered.
    """

    points: NDArray[np.float64]
    colors: NDArray[np.uint8]
    part: NDArray[np.int64]
    normals: NDArray[np.float64]
    cameras: tuple[Camera, ...]


def _check_choice(value: str, valid: tuple[str, ...], what: str) -> str:
    if value not in valid:
        raise ValueError(f"{what} must be one of {', '.join(valid)}, got {value!r}")
    return value


def _rasterise(vertices: NDArray[np.float64], faces: NDArray[np.int64], focal: float,
               width: int, height: int) -> tuple[NDArray[np.int64], NDArray[np.float64],
                                                 NDArray[np.int64]]:
    """Z-buffer: for each covered pixel the nearest front-facing triangle and its depth.

    Parameters
    ----------
    vertices : ndarray, shape (n, 3)
        Camera (optical) frame, m.
    faces : ndarray, shape (m, 3)
        Outward-wound triangles.

    Returns
    -------
    pixel : ndarray, shape (k,)
        ``row * width + col`` of each covered pixel.
    depth : ndarray, shape (k,)
        z of the hit in the camera frame, m.
    face : ndarray, shape (k,)
        Triangle hit.
    """
    cx, cy = 0.5 * width, 0.5 * height
    tri = vertices[faces]  # (m, 3, 3)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    # Front-facing (outward normal towards the camera) and in front of the camera.
    keep = (np.einsum("ij,ij->i", normal, tri[:, 0]) < 0) & (tri[:, :, 2].min(1) > NEAR)
    idx = np.flatnonzero(keep)
    tri, normal = tri[idx], normal[idx]
    uv = tri[:, :, :2] / tri[:, :, 2:3] * focal + np.array([cx, cy])
    # Pixel (col, row) has its centre at (col + 0.5, row + 0.5).
    c0 = np.clip(np.ceil(uv[:, :, 0].min(1) - 0.5), 0, width).astype(np.int64)
    c1 = np.clip(np.floor(uv[:, :, 0].max(1) - 0.5), -1, width - 1).astype(np.int64)
    r0 = np.clip(np.ceil(uv[:, :, 1].min(1) - 0.5), 0, height).astype(np.int64)
    r1 = np.clip(np.floor(uv[:, :, 1].max(1) - 0.5), -1, height - 1).astype(np.int64)
    ncol = np.maximum(c1 - c0 + 1, 0)
    counts = ncol * np.maximum(r1 - r0 + 1, 0)
    total = int(counts.sum())
    empty = (np.empty(0, np.int64), np.empty(0), np.empty(0, np.int64))
    if total == 0:
        return empty
    t = np.repeat(np.arange(len(idx)), counts)
    offset = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    col = c0[t] + offset % ncol[t]
    row = r0[t] + offset // ncol[t]
    px, py = col + 0.5, row + 0.5
    a, b, c = uv[t, 0], uv[t, 1], uv[t, 2]
    v0, v1 = b - a, c - a
    v2x, v2y = px - a[:, 0], py - a[:, 1]
    det = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        l1 = (v2x * v1[:, 1] - v1[:, 0] * v2y) / det
        l2 = (v0[:, 0] * v2y - v2x * v0[:, 1]) / det
    inside = (np.abs(det) > 1e-12) & (l1 >= 0) & (l2 >= 0) & (l1 + l2 <= 1)
    t, col, row, px, py = t[inside], col[inside], row[inside], px[inside], py[inside]
    # Exact hit: the pixel ray r = ((px - cx)/f, (py - cy)/f, 1) meets the triangle plane.
    ray = np.column_stack([(px - cx) / focal, (py - cy) / focal, np.ones_like(px)])
    n_t = normal[t]
    depth = np.einsum("ij,ij->i", n_t, tri[t, 0]) / np.einsum("ij,ij->i", n_t, ray)
    pixel = row * width + col
    order = np.lexsort((depth, pixel))
    pixel, depth, t = pixel[order], depth[order], t[order]
    first = np.ones(len(pixel), dtype=bool)
    first[1:] = pixel[1:] != pixel[:-1]
    return pixel[first], depth[first], idx[t[first]]


def _scene(obj: object, world_T_object: NDArray[np.float64], table: bool):
    """Vertices, faces, per-face part index and colour of the object (and table)."""
    mesh = obj if isinstance(obj, trimesh.Trimesh) else getattr(obj, "mesh", None)
    if not isinstance(mesh, trimesh.Trimesh):
        raise ValueError(
            f"obj must be an EverydayObject or a trimesh.Trimesh, got {type(obj).__name__}"
        )
    vertices = trimesh.transform_points(mesh.vertices, world_T_object)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if isinstance(obj, trimesh.Trimesh):
        part = np.zeros(len(faces), dtype=np.int64)
        palette = np.array([[200, 200, 200]], dtype=float)
    else:
        part = np.asarray(obj.face_part, dtype=np.int64)
        palette = np.array([p.color for p in obj.parts], dtype=float)
    color = palette[part]
    if table:
        centre = vertices.mean(0)
        s = TABLE_HALF_SIZE
        corners = np.array([[-s, -s, 0.0], [s, -s, 0.0], [s, s, 0.0], [-s, s, 0.0]])
        corners[:, :2] += centre[:2]
        n = len(vertices)
        vertices = np.vstack([vertices, corners])
        faces = np.vstack([faces, [[n, n + 1, n + 2], [n, n + 2, n + 3]]])  # normal +z
        part = np.concatenate([part, [-1, -1]])
        color = np.vstack([color, [TABLE_COLOR, TABLE_COLOR]])
    return vertices, faces, part, color


def _render_view(vertices, faces, part, color, camera: Camera, noise: str,
                 rng: np.random.Generator):
    width, height = camera.resolution
    camera_T_world = np.linalg.inv(camera.world_T_camera)
    v_cam = trimesh.transform_points(vertices, camera_T_world)
    pixel, depth, face = _rasterise(v_cam, faces, camera.focal, width, height)
    col, row = pixel % width, pixel // width
    ray = np.column_stack([(col + 0.5 - 0.5 * width) / camera.focal,
                           (row + 0.5 - 0.5 * height) / camera.focal, np.ones(len(pixel))])
    tri = v_cam[faces[face]]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    cos_inc = np.abs(np.einsum("ij,ij->i", normal, ray)) / np.linalg.norm(ray, axis=1)
    if noise == "kinect":
        keep = cos_inc > np.cos(constants.KINECT_MAX_INCIDENCE)
        depth, ray, face, normal, cos_inc = (depth[keep], ray[keep], face[keep], normal[keep],
                                             cos_inc[keep])
        # Normalised disparity 1 / (c1 Z): Gaussian noise of 1/2 unit, then rounding to
        # whole units (Khoshelham & Elberink 2012, Eqs. 9-11).
        c1 = constants.KINECT_DISPARITY_COEF
        disparity = 1.0 / (c1 * depth) + rng.normal(0.0, constants.KINECT_DISPARITY_SIGMA,
                                                    len(depth))
        depth = 1.0 / (c1 * np.round(disparity))
    points_cam = ray * depth[:, None]
    points = trimesh.transform_points(points_cam, camera.world_T_camera)
    normals = normal @ camera.world_T_camera[:3, :3].T
    # The emitter sits at the camera: Lambertian shading of the part colour.
    shade = 0.35 + 0.65 * cos_inc
    colors = np.clip(color[face] * shade[:, None], 0, 255).astype(np.uint8)
    return points, colors, part[face], normals


def _default_target(vertices: NDArray[np.float64]) -> NDArray[np.float64]:
    lo, hi = vertices.min(0), vertices.max(0)
    return 0.5 * (lo + hi)


def _frame_fov(vertices: NDArray[np.float64], position: NDArray[np.float64],
               target: NDArray[np.float64]) -> float:
    """Vertical fov in which the object's bounding sphere fills ROI_FILL of the image."""
    radius = 0.5 * np.linalg.norm(vertices.max(0) - vertices.min(0))
    distance = np.linalg.norm(target - position)
    half = np.arcsin(min(radius / distance, 0.99))
    return float(2.0 * np.arctan(np.tan(half) / constants.SENSOR_ROI_FILL))


def render(
    obj: object,
    camera: ArrayLike | Camera | None = None,
    *,
    camera_T_world: ArrayLike | None = None,
    view: Literal["partial", "full"] = "partial",
    noise: Literal["none", "kinect"] = "none",
    table: bool = False,
    resolution: tuple[int, int] = (160, 120),
    fov_y: float | None = None,
    world_T_object: ArrayLike | None = None,
    seed: int = 0,
) -> RenderedCloud:
    """Render a cloud with the part each point came from; see :func:`render_cloud`."""
    _check_choice(view, ("partial", "full"), "view")
    _check_choice(noise, ("none", "kinect"), "noise")
    res = tuple(int(r) for r in np.ravel(resolution))
    if len(res) != 2 or min(res) < 8 or max(res) > 4096:
        raise ValueError(f"resolution must be (width, height) within 8..4096, got {resolution!r}")
    if fov_y is not None and not 0.01 < fov_y < 3.0:
        raise ValueError(f"fov_y must be in radians within (0.01, 3.0), got {fov_y!r}")
    o_T = np.eye(4) if world_T_object is None else np.asarray(world_T_object, dtype=float)
    if o_T.shape != (4, 4):
        raise ValueError(f"world_T_object must have shape (4, 4), got {o_T.shape}")
    vertices, faces, part, color = _scene(obj, o_T, table)
    obj_vertices = vertices[: len(vertices) - (4 if table else 0)]
    target = _default_target(obj_vertices)
    if view == "full" and (camera_T_world is not None or isinstance(camera, Camera)):
        raise ValueError("view='full' orbits the object from a camera position; give camera "
                         "as a position (3,) or None, not a pose")
    if camera_T_world is not None:
        pose = np.asarray(camera_T_world, dtype=float)
        if pose.shape != (4, 4):
            raise ValueError(f"camera_T_world must have shape (4, 4), got {pose.shape}")
        poses = [np.linalg.inv(pose)]
    elif isinstance(camera, Camera):
        poses = [camera.world_T_camera]
        res, fov_y = camera.resolution, camera.fov_y
    else:
        if camera is None:
            # 0.6 m in front of the object (on -x, the robot's side) and 0.4 m above the table.
            position = np.array([target[0], target[1], 0.0]) + np.array(
                constants.SENSOR_DEFAULT_OFFSET)
        else:
            position = np.asarray(camera, dtype=float)
            if position.shape != (3,):
                raise ValueError(f"camera position must have shape (3,), got {position.shape}")
        if view == "full":
            poses = [look_at(p, target) for p in _orbit(position, target)]
        else:
            poses = [look_at(position, target)]
    rng = np.random.default_rng(seed)
    outputs, cameras = [], []
    for pose in poses:
        fov = fov_y if fov_y is not None else _frame_fov(obj_vertices, pose[:3, 3], target)
        cam = Camera(pose, (res[0], res[1]), fov)
        cameras.append(cam)
        outputs.append(_render_view(vertices, faces, part, color, cam, noise, rng))
    points, colors, parts, normals = (np.concatenate(x) for x in zip(*outputs, strict=True))
    logger.debug("rendered %d points from %d view(s)", len(points), len(poses))
    return RenderedCloud(points, colors.astype(np.uint8), parts, normals, tuple(cameras))


def _orbit(position: NDArray[np.float64], target: NDArray[np.float64]) -> list[NDArray]:
    """Camera positions of a full scan: six around the object at the default elevation,
    two more steeply from above, each at the default camera's distance."""
    offset = position - target
    dist = np.linalg.norm(offset)
    elev = np.arctan2(offset[2], np.linalg.norm(offset[:2]))
    az0 = np.arctan2(offset[1], offset[0])
    out = []
    for el, count in ((elev, 6), (np.radians(70.0), 2)):
        for k in range(count):
            az = az0 + 2 * np.pi * k / count
            out.append(target + dist * np.array([np.cos(el) * np.cos(az),
                                                 np.cos(el) * np.sin(az), np.sin(el)]))
    return out


def render_cloud(
    obj: object,
    camera: ArrayLike | Camera | None = None,
    *,
    camera_T_world: ArrayLike | None = None,
    view: Literal["partial", "full"] = "partial",
    noise: Literal["none", "kinect"] = "none",
    table: bool = False,
    resolution: tuple[int, int] = (160, 120),
    fov_y: float | None = None,
    world_T_object: ArrayLike | None = None,
    seed: int = 0,
) -> tuple[NDArray[np.float64], NDArray[np.uint8]]:
    """Point cloud of an object on the table as a depth camera sees it.

    Parameters
    ----------
    obj : EverydayObject or trimesh.Trimesh
        Standing on the table (its frame's z = 0 is the table top).
    camera : array_like, shape (3,), or Camera, optional
        Camera position (world, m) looking at the object's bounding-box centre, or a full
        :class:`Camera` (its resolution and field of view then replace the arguments).
        Default: 0.6 m in front of the object (on −x) and 0.4 m up.
    camera_T_world : array_like, shape (4, 4), optional
        Alternatively the camera pose (optical frame: z forward, x right, y down).
    view : {"partial", "full"}
        One view, or the union of eight views around and above the object (no table
        underside, so the bottom face stays unseen as on a real table).
    noise : {"none", "kinect"}
        Exact surface points, or the structured-light model of the module docstring.
    table : bool
        Also return the table top around the object (z = 0).
    resolution : (int, int)
        Image (width, height), px. The default field of view frames the object (its
        bounding sphere fills 90 % of the image height), like the object crop of a
        640 x 480 Kinect image; (160, 120) gives a few thousand object points,
        (320, 240) about four times as many.
    fov_y : float, optional
        Vertical field of view, rad, instead of framing the object.
    world_T_object : array_like, shape (4, 4), optional
        Pose of the object on the table (identity: the object frame is the world frame).
    seed : int
        Noise seed.

    Returns
    -------
    points : ndarray, shape (n, 3)
        World frame, m.
    colors : ndarray, shape (n, 3), uint8
        Part colour (table brown), shaded by the incidence angle.
    """
    cloud = render(obj, camera, camera_T_world=camera_T_world, view=view, noise=noise,
                   table=table, resolution=resolution, fov_y=fov_y,
                   world_T_object=world_T_object, seed=seed)
    return cloud.points, cloud.colors
