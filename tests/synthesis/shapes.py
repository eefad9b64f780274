"""Hand-built object models for the synthesis tests (shared helpers, no tests): the
superquadrics of a can, a box and a two-part object, and the ObjectModel a query takes; and
the box URDF, top grasp and grasp-list file the execution, replay and CLI tests run."""

from __future__ import annotations

import json

import numpy as np

from graspkb.decomposition.model import ObjectModel, Part
from graspkb.decomposition.segmentation import Segmentation
from graspkb.decomposition.superquadric import Superquadric
from graspkb.kb import constants as C
from graspkb.synthesis.alignment import align_grasp


def make_model(parts: list[tuple[str, Superquadric]], world_centre, vertical=True,
               n=200) -> ObjectModel:
    """An ObjectModel from superquadrics given in the object frame (origin world_centre)."""
    pts, idx, out_parts, start = [], [], [], 0
    for k, (region, sq) in enumerate(parts):
        p = sq.sample_surface(n, seed=k)
        pts.append(p)
        ind = np.arange(start, start + n)
        idx.append(ind)
        start += n
        out_parts.append(Part(region, ind, sq, sq.primitive, True, None))
    points = np.vstack(pts)
    T = np.eye(4)
    T[:3, 3] = world_centre
    seg = Segmentation(tuple(r for r, _ in parts), tuple(idx), 2, 0.2, np.zeros(3),
                       (0.0,), "major-axis", np.arange(start))
    return ObjectModel(tuple(out_parts), points, T, vertical, 2, "axis", "major-axis", {},
                       seg)


def cylinder(r, half_h, centre):
    """An upright cylinder-like superquadric: radius r, half-height half_h (m)."""
    return Superquadric(np.array([r, r, half_h]), (0.1, 1.0), np.asarray(centre, float))


def box(a, centre, rotation=None):
    """A box-like superquadric of half-sizes a (m)."""
    return Superquadric(np.asarray(a, float), (0.1, 0.1), np.asarray(centre, float),
                        np.eye(3) if rotation is None else rotation)


def two_part_object():
    """Standing: a cylinder (r 3 cm, 10 cm tall) on a box (6 x 4 x 10 cm); centroid 10 cm up."""
    return make_model([("top", cylinder(0.03, 0.05, [0, 0, 0.05])),
                       ("bottom", box([0.03, 0.02, 0.05], [0, 0, -0.05]))], [0, 0, 0.1])


# ------------------------------------------------- a box to execute grasps on (pybullet tests)

BOX = (0.045, 0.045, 0.12)  # m: a narrow box standing on the table


def box_urdf(path, size=BOX, mass=0.2):
    """Write a box URDF (size in m, mass in kg, its frame at the box centre); return path."""
    x, y, z = size
    ixx, iyy, izz = (mass / 12 * (b * b + c * c) for b, c in ((y, z), (x, z), (x, y)))
    path.write_text(
        f'<?xml version="1.0"?><robot name="box"><link name="box"><inertial>'
        f'<mass value="{mass}"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" '
        f'izz="{izz}"/></inertial><collision><geometry><box size="{x} {y} {z}"/></geometry>'
        f"</collision></link></robot>")
    return path


def standing_pose():
    """world_T_body of the BOX standing on the table: its centre 6 cm up."""
    T = np.eye(4)
    T[2, 3] = BOX[2] / 2
    return T


def top_grasp(grasp="g3", offset=(0.0, 0.0, 0.0)):
    """Palm down on the top face (palm normal -z), fingers along +x, thumb towards +y,
    aligned on the box centre as the planner aligns its candidates."""
    R = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.array([0.0, 0.0, BOX[2] / 2]) - C.HAND_WRIST_TO_PALM * R[:, 2]
    pre = T.copy()
    pre[2, 3] += 0.10
    T, pre, _ = align_grasp("right", grasp, BOX[0], T, pre, standing_pose(), depth=BOX[2] / 2)
    T[:3, 3] += offset
    pre[:3, 3] += offset
    return {"rank": 1, "grasp": grasp, "approach": "top", "part": "whole",
            "object_T_grasp": T, "object_T_pregrasp": pre, "aperture": BOX[0],
            "depth": BOX[2] / 2}


def write_grasp_list(path, grasps):
    """Write a right-hand pick_lift grasp-list document of `grasps` for the standing BOX."""
    doc = {"graspkb": "grasp-list", "version": 1, "cloud": None, "task": "pick_lift",
           "hand": "right", "world_T_object": standing_pose().tolist(), "object": {"parts": []},
           "grasps": [{**g, "score": 0.5, "grasp_name": "medium wrap", "primitive": "box",
                       "object_T_grasp": np.asarray(g["object_T_grasp"]).tolist(),
                       "object_T_pregrasp": np.asarray(g["object_T_pregrasp"]).tolist()}
                      for g in grasps]}
    path.write_text(json.dumps(doc))
    return path


def standing_box_urdf(tmp_path):
    """The test box as a URDF whose frame is on the table (its centre 6 cm up)."""
    path = box_urdf(tmp_path / "box.urdf")
    path.write_text(path.read_text().replace(
        "<collision>", f'<collision><origin xyz="0 0 {BOX[2] / 2}"/>').replace(
        "<inertial>", f'<inertial><origin xyz="0 0 {BOX[2] / 2}"/>'))
    return path
