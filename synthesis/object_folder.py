"""Objects from a folder, as the YCB packaging has them, placed as they rest (issue 17).

A folder holds one subfolder per object with a ``model.urdf`` (its collision meshes are
simulated, its first visual mesh is what the virtual sensor sees) or a mesh file (simulated
through its V-HACD decomposition, and seen). :func:`resting_poses` drops an object on the
table in pybullet from seeded random orientations and keeps the orientations it comes to
rest in; :func:`folder_scene` places instance i in one of them (drawn by how often it
occurred) with a random yaw and renders the partial view with the virtual sensor's
Kinect-class noise (:func:`graspkb.datasets.render_cloud`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from graspkb.kb import constants as C
from graspkb.kb.rotations import matrix_from_euler_zyx

__all__ = ["FolderObject", "Scene", "bundled_scene", "folder_scene", "read_object_folder",
           "resting_poses"]

DROP_HEIGHT = 0.3  # m above the table
DROP_STEPS = 720  # 3 s at SIM_TIME_STEP: every object of the YCB set is at rest by then
SAME_REST = np.radians(10.0)  # resting orientations whose up axes differ less are one


@dataclass(frozen=True)
class Scene:
    """One seeded instance of an object on the table, as the sensor sees it (the unit of
    :func:`synthesis.evaluation.evaluate`)."""

    name: str
    obj: Any                       # what load_object builds: EverydayObject, URDF or mesh
    world_T_body: NDArray[np.float64]
    points: NDArray[np.float64]    # (n, 3) partial cloud, world frame (m)
    seed: int                      # the instance's seed (shape, sensor noise, execution)
    rng: np.random.Generator       # the instance's generator, after the scene's draws


@dataclass(frozen=True, eq=False)
class FolderObject:
    """One object of a folder.

    Attributes
    ----------
    name : str
        Its subfolder's name.
    source : Path or EverydayObject
        What is simulated (:func:`~synthesis.sim.objects.load_object` builds it): the
        URDF or mesh file, or a bundled object placed under the same protocol.
    mesh : trimesh.Trimesh
        Its visible surface in the body frame (m), for the virtual sensor.
    """

    name: str
    source: Any
    mesh: Any


def _visual_mesh(urdf: Path) -> Any:
    """The first ``<visual>`` mesh of a URDF, scaled and placed in the link frame."""
    import trimesh

    root = ET.parse(urdf).getroot()
    for visual in root.iter("visual"):
        mesh = visual.find("geometry/mesh")
        if mesh is None:
            continue
        surface = trimesh.load(urdf.parent / str(mesh.get("filename")), force="mesh")
        scale = [float(v) for v in (mesh.get("scale") or "1 1 1").split()]
        surface.apply_scale(scale)
        origin = visual.find("origin")
        if origin is not None:
            T = np.eye(4)
            roll, pitch, yaw = (float(v) for v in (origin.get("rpy") or "0 0 0").split())
            T[:3, :3] = matrix_from_euler_zyx(yaw, pitch, roll)[0]
            T[:3, 3] = [float(v) for v in (origin.get("xyz") or "0 0 0").split()]
            surface.apply_transform(T)
        return surface
    raise ValueError(f"{urdf} has no <visual> mesh for the virtual sensor to see")


def read_object_folder(folder: str | Path) -> list[FolderObject]:
    """The objects of a folder: each subfolder with a ``model.urdf`` or a mesh file.

    Parameters
    ----------
    folder : str or Path
        The folder of object subfolders (YCB layout; meshes in metres).

    Returns
    -------
    list of FolderObject
        The objects, sorted by subfolder name.

    Raises
    ------
    ValueError
        The folder holds no such subfolder (naming it), or a URDF has no visual mesh.
    """
    import trimesh

    from graspkb.synthesis.sim.objects import MESH_SUFFIXES

    root = Path(folder)
    objects = []
    for sub in sorted(p for p in root.iterdir() if p.is_dir()):
        urdf = sub / "model.urdf"
        if urdf.is_file():
            objects.append(FolderObject(sub.name, urdf, _visual_mesh(urdf)))
            continue
        meshes = sorted(p for p in sub.iterdir() if p.suffix.lower() in MESH_SUFFIXES)
        if meshes:
            objects.append(FolderObject(sub.name, meshes[0],
                                        trimesh.load(meshes[0], force="mesh")))
    if not objects:
        raise ValueError(f"{root} holds no object subfolder (one per object, with a "
                         "model.urdf or a mesh file)")
    return objects


def resting_poses(obj: FolderObject, drops: int = 12, seed: int = 0
                  ) -> list[tuple[NDArray[np.float64], int]]:
    """The orientations the object rests in on the table, dropped from random ones.

    Parameters
    ----------
    obj : FolderObject
    drops : int
        Seeded drops from ``DROP_HEIGHT``, each simulated ``DROP_STEPS`` steps.
    seed : int

    Returns
    -------
    list of (ndarray, shape (3, 3), int)
        ``world_R_body`` of each distinct resting orientation (up axes within
        ``SAME_REST``; its yaw is arbitrary) and how many drops ended in it, most frequent
        first.
    """
    from scipy.spatial.transform import Rotation

    from graspkb.synthesis.sim.objects import load_object
    from graspkb.synthesis.sim.scene import bullet_pose, connect, read_pose

    body = load_object(obj.source)
    bullet = connect()
    rests: list[list[Any]] = []
    try:
        for R in Rotation.random(drops, random_state=seed).as_matrix():
            bullet.resetSimulation()
            bullet.setGravity(0.0, 0.0, -9.81)
            bullet.setPhysicsEngineParameter(fixedTimeStep=C.SIM_TIME_STEP)
            plane = bullet.createMultiBody(0.0, bullet.createCollisionShape(bullet.GEOM_PLANE))
            bullet.changeDynamics(plane, -1, lateralFriction=C.SIM_TABLE_FRICTION)
            uid = body.create(bullet)
            dropped = np.eye(4)
            dropped[:3, :3], dropped[2, 3] = R, DROP_HEIGHT
            pos, quat = bullet_pose(dropped)
            bullet.resetBasePositionAndOrientation(uid, pos, quat)
            for _ in range(DROP_STEPS):
                bullet.stepSimulation()
            # the body frame's rotation: the base pose is the inertial frame's
            link_T_inertial = read_pose(bullet.getDynamicsInfo(uid, -1)[3:5])
            world_R = (read_pose(bullet.getBasePositionAndOrientation(uid))
                       @ np.linalg.inv(link_T_inertial))[:3, :3]
            up = world_R.T @ np.array([0.0, 0.0, 1.0])  # the world's up in the body frame
            for rest in rests:
                if np.arccos(np.clip(rest[2] @ up, -1.0, 1.0)) < SAME_REST:
                    rest[1] += 1
                    break
            else:
                rests.append([world_R, 1, up])
    finally:
        bullet.disconnect()
    rests.sort(key=lambda r: -r[1])
    return [(r[0], r[1]) for r in rests]


def folder_scene(obj: FolderObject, rests: list[tuple[NDArray[np.float64], int]],
                 index: int, seed: int = 0) -> Any:
    """Instance ``index`` of a folder object under master seed ``seed``: one of its
    resting orientations (drawn by frequency), a yaw, a camera azimuth (±0.5 rad about
    the default view), and the partial cloud the virtual sensor sees with Kinect noise.

    Parameters
    ----------
    obj : FolderObject
        The object (its mesh in metres, body frame).
    rests : list of (ndarray, shape (3, 3), int)
        Its resting orientations ``world_R_body`` and how many drops ended in each
        (:func:`resting_poses`).
    index : int
        The instance's number (0, 1, ...).
    seed : int, optional
        The master seed.

    Returns
    -------
    Scene
        ``obj`` is the simulated source; the body rests on the table at ``world_T_body``.
    """
    from graspkb.datasets import render_cloud

    rng = np.random.default_rng([seed, zlib.crc32(obj.name.encode()), index])
    inst_seed = int(rng.integers(0, 2**31 - 1))
    counts = np.array([n for _, n in rests], dtype=np.float64)
    R_rest = rests[int(rng.choice(len(rests), p=counts / counts.sum()))][0]
    yaw = float(rng.uniform(-np.pi, np.pi))
    c, s = np.cos(yaw), np.sin(yaw)
    world_T_body = np.eye(4)
    world_T_body[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ R_rest
    vertices = np.asarray(obj.mesh.vertices) @ world_T_body[:3, :3].T
    centre = (vertices.min(axis=0) + vertices.max(axis=0)) / 2
    world_T_body[:3, 3] = [-centre[0], -centre[1], -vertices[:, 2].min()]  # on the table
    azimuth = float(rng.uniform(-0.5, 0.5))
    ca, sa = np.cos(azimuth), np.sin(azimuth)
    camera = np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]]) @ np.asarray(
        C.SENSOR_DEFAULT_OFFSET)
    points, _ = render_cloud(obj.mesh, camera, world_T_object=world_T_body, noise="kinect",
                             seed=inst_seed)
    return Scene(obj.name, obj.source, world_T_body, points, inst_seed, rng)


def bundled_scene(name: str, index: int, seed: int = 0) -> Any:
    """Instance ``index`` of a bundled object kind under the folders' protocol: its shape
    seeded as :func:`synthesis.evaluation.scene` seeds it, resting as it falls
    (:func:`resting_poses`, per instance), a yaw, and the Kinect-noise partial view
    (:func:`folder_scene`).

    Parameters
    ----------
    name : str
        The bundled object kind (``"mug"``, ``"cereal_box"``, ...).
    index : int
        The instance's number (0, 1, ...).
    seed : int, optional
        The master seed.

    Returns
    -------
    Scene
        As :func:`folder_scene` returns it.
    """
    from graspkb import datasets

    rng = np.random.default_rng([seed, zlib.crc32(name.encode()), index])
    inst_seed = int(rng.integers(0, 2**31 - 1))  # folder_scene draws the same seed first
    everyday = datasets.make_object(name, seed=inst_seed)
    obj = FolderObject(name, everyday, everyday.mesh)
    return folder_scene(obj, resting_poses(obj, seed=inst_seed), index, seed)
