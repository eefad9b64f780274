"""Everyday objects at real sizes, built from convex parts with ground-truth labels.

Each kind of object is a small procedural model: a union of convex pieces (cylinders,
frusta, boxes, rounded boxes, ellipsoids and tapered-capsule chains for handles and
curved bodies), grouped into named parts. An instance stands as the object normally
stands on a table: resting on the plane z = 0 of its own frame and centred at x = y = 0
(bounding-box centre). Objects that normally lie on a table (hammer, ladle, wii-mote…)
lie with their long axis along y, so the default camera (in front of the object, on −x)
sees them broadside.

Ground truth per instance:

- **regions**: the top / middle / bottom slabs of core Eq. 6 along the major axis of
  Eq. 2 (the axis with the largest extent; a tie goes to the vertical axis, the one a
  standing object is measured along, then to x): top and bottom quarters and the middle
  half for a length of 7 cm or more, two halves between 5 and 7 cm, ``whole`` below 5 cm;
- **part.region**: the region holding the largest share of the part's surface area, or
  ``whole`` for a part, like a can's body, that spans (>= 85 % of) the object from end
  to end;
- **part_preferences**: ``{task: {region: p}}``, the regions humans hold for each task, in
  the manner of core Figs. 16–17 (a mug is poured by its handle or its middle, a bottle
  lifted by its middle…); **grasp_preferences**: ``{region: {grasp_id: weight}}``, the
  grasp types people use on that region;
- **mass** in kg; URDF inertia from a density per part (uniform unless a part, like a
  hammer's steel head, is denser).

``make_object(name, seed=None)`` draws an instance; ``seed=None`` is the nominal one, an
integer seed varies the dimensions by a few per cent around it (ranges chosen so that
the major axis and the region structure of the kind do not change).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from graspkb.datasets import _geometry as geo
from graspkb.kb import constants
from graspkb.kb.vocabulary import GRASP_IDS, REGIONS, TASKS

__all__ = [
    "OBJECTS",
    "object_names",
    "EverydayObject",
    "ObjectPart",
    "make_object",
    "major_axis",
    "region_bounds",
    "region_labels",
]

logger = logging.getLogger(__name__)

AXIS_NAMES = ("x", "y", "z")


# --------------------------------------------------------------------------- Eq. 6 regions


def major_axis(extents: ArrayLike) -> int:
    """Index of the major axis (core Eq. 2): the largest extent; ties go to z, then x, then y.

    The tie order is that of ``decomposition.segmentation``; the tolerance is 0.1 mm
    because a faceted sphere's extents differ by a few hundredths of a millimetre. The
    ground truth here is computed from the exact mesh bounds on purpose, independently of
    the segmentation code it is used to test.
    """
    ext = np.asarray(extents, dtype=float)
    best = ext.max()
    for axis in (2, 0, 1):
        if ext[axis] >= best - 1e-4:
            return axis
    raise AssertionError("unreachable")


def region_bounds(lo: float, hi: float) -> dict[str, tuple[float, float]]:
    """The region slabs of core Eq. 6 along the major axis, ``{region: (low, high)}``.

    Parameters
    ----------
    lo, hi : float
        Minimum and maximum coordinate of the object along its major axis, m.
    """
    length = hi - lo
    if length >= constants.SEGMENT_THREE_PARTS_MIN_LENGTH:  # Eq. 6, first case; Eqs. 7-8
        b = length / 4.0
        return {"top": (hi - b, hi), "middle": (lo + b, hi - b), "bottom": (lo, lo + b)}
    if length >= constants.SEGMENT_TWO_PARTS_MIN_LENGTH:  # Eq. 6, second case: two halves
        b = length / 2.0
        return {"top": (hi - b, hi), "bottom": (lo, lo + b)}
    return {"whole": (lo, hi)}  # Eq. 6, third case: one segment


def region_labels(coords: ArrayLike, bounds: Mapping[str, tuple[float, float]]) -> NDArray[np.str_]:
    """Region of each coordinate along the major axis (Eqs. 3-5), as strings."""
    c = np.asarray(coords, dtype=float)
    if "whole" in bounds:
        return np.full(c.shape, "whole", dtype="<U6")
    top_lo = bounds["top"][0]
    bottom_hi = bounds["bottom"][1]
    out = np.full(c.shape, "middle" if "middle" in bounds else "bottom", dtype="<U6")
    out[c >= top_lo] = "top"  # Eq. 3
    out[c <= bottom_hi] = "bottom"  # Eq. 4
    return out


# --------------------------------------------------------------------------- data classes


@dataclass(frozen=True, eq=False)
class ObjectPart:
    """One named part of an everyday object.

    Attributes
    ----------
    name : str
        E.g. ``"neck"``, ``"handle"``.
    region : str
            Region label (``top``/``middle``/``bottom``/``whole``) as Eq. 6 segments the
        object standing (module docstring).
    mesh : trimesh.Trimesh
        Visual mesh of the part in the object's frame (table z = 0), m.
    convex_pieces : tuple of trimesh.Trimesh
        The convex pieces whose union is the part (its collision model).
    color : tuple of int
        RGB 0-255.
    primitive : str
        The primitive a superquadric fit of this part is expected to resemble (a hint
        for readers and tests; the learner fits its own).
    region_shares : mapping of str to float
        Fraction of the part's surface area in each region slab.
    density_factor : float
        Density relative to the object's other parts (1 = uniform).
    """

    name: str
    region: str
    mesh: trimesh.Trimesh
    convex_pieces: tuple[trimesh.Trimesh, ...]
    color: tuple[int, int, int]
    primitive: str
    region_shares: Mapping[str, float]
    density_factor: float = 1.0


@dataclass(frozen=True, eq=False)
class EverydayObject:
    """An everyday object instance with ground-truth parts (see the module docstring).

    Attributes
    ----------
    name : str
        Kind, one of :data:`OBJECTS`.
    parts : tuple of ObjectPart
    mass : float
        kg.
    part_preferences : mapping
        ``{task: {region: p}}``, each inner mapping summing to 1 over the object's regions.
    grasp_preferences : mapping
        ``{region: {grasp_id: p}}`` summing to 1 per region.
    dimensions : mapping of str to float
        The generating parameters, m.
    seed : int or None
        ``None`` for the nominal instance.
    standing : bool
        True when the object stands upright (major axis vertical).
    """

    name: str
    parts: tuple[ObjectPart, ...]
    mass: float
    part_preferences: Mapping[str, Mapping[str, float]]
    grasp_preferences: Mapping[str, Mapping[str, float]]
    dimensions: Mapping[str, float] = field(default_factory=dict)
    seed: int | None = None

    @cached_property
    def mesh(self) -> trimesh.Trimesh:
        """All parts in one mesh, with per-face colours of their part."""
        meshes = []
        for part in self.parts:
            m = part.mesh.copy()
            m.visual.face_colors = np.append(part.color, 255)
            meshes.append(m)
        return trimesh.util.concatenate(meshes)

    @cached_property
    def face_part(self) -> NDArray[np.int64]:
        """Index into :attr:`parts` of every face of :attr:`mesh`, shape (n_faces,)."""
        return np.repeat(np.arange(len(self.parts)), [len(p.mesh.faces) for p in self.parts])

    @property
    def bounds(self) -> NDArray[np.float64]:
        """Axis-aligned bounds, shape (2, 3), m."""
        return self.mesh.bounds

    @property
    def extents(self) -> NDArray[np.float64]:
        """Axis-aligned extents, shape (3,), m."""
        return self.mesh.extents

    @property
    def major_axis(self) -> int:
        """0, 1 or 2: the axis Eq. 2 segments along."""
        return major_axis(self.extents)

    @property
    def standing(self) -> bool:
        """True when the major axis is vertical."""
        return self.major_axis == 2

    @property
    def regions(self) -> dict[str, tuple[float, float]]:
        """Eq. 6 region slabs ``{region: (low, high)}`` along :attr:`major_axis`, m."""
        a = self.major_axis
        return region_bounds(float(self.bounds[0, a]), float(self.bounds[1, a]))

    def region_of(self, points: ArrayLike) -> NDArray[np.str_]:
        """Region label of each point (object frame, m), shape (n,)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        return region_labels(pts[:, self.major_axis], self.regions)

    def part(self, name: str) -> ObjectPart:
        """The part called ``name``."""
        for p in self.parts:
            if p.name == name:
                return p
        raise ValueError(
            f"{self.name} has no part {name!r}; parts: {', '.join(p.name for p in self.parts)}"
        )

    @property
    def convex_pieces(self) -> tuple[trimesh.Trimesh, ...]:
        """Every convex piece of every part."""
        return tuple(c for p in self.parts for c in p.convex_pieces)

    @cached_property
    def volume(self) -> float:
        """Sum of the convex pieces' volumes, m^3 (joint overlaps counted twice: < 2 %)."""
        return float(sum(c.volume for c in self.convex_pieces))

    @cached_property
    def _mass_properties(self) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        # Density per part so the total is `mass`; inertia summed over convex pieces.
        weights = [p.density_factor * sum(c.volume for c in p.convex_pieces) for p in self.parts]
        rho0 = self.mass / sum(weights)
        masses, coms, inertias = [], [], []
        for p in self.parts:
            for c in p.convex_pieces:
                mp = c.mass_properties  # unit density
                masses.append(rho0 * p.density_factor * mp.volume)
                coms.append(mp.center_mass)
                inertias.append(rho0 * p.density_factor * np.asarray(mp.inertia))
        masses_a = np.asarray(masses)
        com = (masses_a[:, None] * np.asarray(coms)).sum(0) / masses_a.sum()
        inertia = np.zeros((3, 3))
        for m_i, c_i, i_i in zip(masses_a, coms, inertias, strict=True):
            d = np.asarray(c_i) - com
            inertia += i_i + m_i * (d @ d * np.eye(3) - np.outer(d, d))  # parallel axis
        return float(masses_a.sum()), com, inertia

    @property
    def center_mass(self) -> NDArray[np.float64]:
        """Centre of mass (object frame), shape (3,), m."""
        return self._mass_properties[1]

    @property
    def inertia(self) -> NDArray[np.float64]:
        """Inertia tensor about the centre of mass, shape (3, 3), kg m^2."""
        return self._mass_properties[2]

    @property
    def centroid(self) -> NDArray[np.float64]:
        """Area-weighted surface centroid, shape (3,), m: the origin of a model file."""
        return np.asarray(self.mesh.centroid, dtype=float)

    def to_obj(self, path: str | Path, centered: bool = False) -> Path:
        """Write the mesh (with per-vertex part colours) as Wavefront OBJ.

        Parameters
        ----------
        centered : bool
            False (default): the object's own frame (table z = 0). True: shifted so the
            origin is the surface centroid, the frame of a demonstration ``models/``
            file (DESIGN.md).
        """
        path = Path(path)
        mesh = self.mesh.copy()
        if centered:
            mesh.apply_translation(-self.centroid)
        # OBJ carries colour per vertex: give each vertex its part's colour.
        mesh.visual.vertex_colors = mesh.visual.vertex_colors
        path.parent.mkdir(parents=True, exist_ok=True)
        mesh.export(path, file_type="obj", include_color=True, include_normals=False)
        return path

    def to_urdf(self, path: str | Path) -> Path:
        """Write a pybullet-loadable URDF with its mesh files beside it.

        One link whose frame is the object frame (table z = 0, centred at x = y = 0);
        a ``<visual>`` per part with its colour; a ``<collision>`` per convex piece (each
        written as its convex hull, so pybullet's convex-hull loading is exact); mass and
        inertia about the centre of mass from the part densities.
        """
        path = Path(path)
        if path.suffix.lower() != ".urdf":
            raise ValueError(f"URDF path must end in .urdf, got {path.name!r}")
        path.parent.mkdir(parents=True, exist_ok=True)
        stem = path.stem
        mass, com, inertia = self._mass_properties
        lines = [
            '<?xml version="1.0"?>',
            f'<robot name="{self.name}">',
            f'  <link name="{self.name}">',
            "    <inertial>",
            f'      <origin xyz="{com[0]:.6g} {com[1]:.6g} {com[2]:.6g}" rpy="0 0 0"/>',
            f'      <mass value="{mass:.6g}"/>',
            f'      <inertia ixx="{inertia[0, 0]:.6g}" ixy="{inertia[0, 1]:.6g}" '
            f'ixz="{inertia[0, 2]:.6g}" iyy="{inertia[1, 1]:.6g}" iyz="{inertia[1, 2]:.6g}" '
            f'izz="{inertia[2, 2]:.6g}"/>',
            "    </inertial>",
        ]
        for i, part in enumerate(self.parts):
            fname = f"{stem}_visual_{i}_{part.name}.obj"
            part.mesh.export(path.parent / fname, file_type="obj", include_normals=False)
            r, g, b = (c / 255.0 for c in part.color)
            lines += [
                f'    <visual name="{part.name}">',
                '      <origin xyz="0 0 0" rpy="0 0 0"/>',
                f'      <geometry><mesh filename="{fname}" scale="1 1 1"/></geometry>',
                f'      <material name="{self.name}_{part.name}">'
                f'<color rgba="{r:.3f} {g:.3f} {b:.3f} 1"/></material>',
                "    </visual>",
            ]
        k = 0
        for part in self.parts:
            for piece in part.convex_pieces:
                fname = f"{stem}_collision_{k}.obj"
                piece.convex_hull.export(path.parent / fname, file_type="obj",
                                         include_normals=False)
                lines += [
                    f'    <collision name="{part.name}_{k}">',
                    '      <origin xyz="0 0 0" rpy="0 0 0"/>',
                    f'      <geometry><mesh filename="{fname}" scale="1 1 1"/></geometry>',
                    "    </collision>",
                ]
                k += 1
        lines += ["  </link>", "</robot>", ""]
        path.write_text("\n".join(lines))
        return path

    def summary(self) -> dict[str, Any]:
        """Name, extents (m), mass (kg), parts with their regions: for tables and JSON."""
        return {
            "name": self.name,
            "extents": [round(float(e), 4) for e in self.extents],
            "mass": round(self.mass, 4),
            "major_axis": AXIS_NAMES[self.major_axis],
            "parts": {p.name: p.region for p in self.parts},
        }


# --------------------------------------------------------------------------- builders


class _Dims:
    """Draws dimensions: the nominal value, or a seeded relative variation around it."""

    def __init__(self, seed: int | None) -> None:
        self.rng = None if seed is None else np.random.default_rng(seed)
        self.values: dict[str, float] = {}

    def __call__(self, name: str, nominal: float, rel: float = 0.05) -> float:
        value = nominal if self.rng is None else nominal * (1.0 + rel * self.rng.uniform(-1, 1))
        self.values[name] = value
        return value


@dataclass
class _PartSpec:
    name: str
    pieces: list[trimesh.Trimesh]
    color: tuple[int, int, int]
    primitive: str
    density_factor: float = 1.0


@dataclass
class _Spec:
    parts: list[_PartSpec]
    mass: float
    part_preferences: dict[str, dict[str, float]]
    grasp_preferences: dict[str, dict[str, float]]


def _prefs(place: dict[str, float], lift: dict[str, float],
           pour: dict[str, float]) -> dict[str, dict[str, float]]:
    return {"pick_place": place, "pick_lift": lift, "pick_pour": pour}


_EVEN_HALVES = {"top": 0.5, "bottom": 0.5}


def _bottle(d: _Dims) -> _Spec:
    h = d("height", 0.21, 0.05)
    r = d("radius", 0.0325, 0.05)
    r_neck = d("neck_radius", 0.013, 0.05)
    h_cap = d("cap_height", 0.015, 0.05)
    h_neck = d("neck_height", 0.025, 0.05)
    h_sh = d("shoulder_height", 0.025, 0.05)
    z_body = h - h_cap - h_neck - h_sh
    blue, white = (120, 170, 230), (235, 235, 240)
    parts = [
        _PartSpec("body", [geo.frustum(r, r, 0.0, z_body)], blue, "cylinder"),
        _PartSpec("shoulder", [geo.frustum(r, r_neck, z_body, z_body + h_sh)], blue,
                  "rounded_spinning_top"),
        _PartSpec("neck", [geo.frustum(r_neck, r_neck, z_body + h_sh, h - h_cap)], blue,
                  "cylinder"),
        _PartSpec("cap", [geo.frustum(r_neck * 1.15, r_neck * 1.15, h - h_cap, h)], white,
                  "cylinder"),
    ]
    return _Spec(
        parts, 0.53,
        _prefs({"top": 0.25, "middle": 0.70, "bottom": 0.05},
               {"top": 0.15, "middle": 0.80, "bottom": 0.05},
               {"top": 0.10, "middle": 0.85, "bottom": 0.05}),
        {"top": {"g2": 0.25, "g14": 0.2, "g27": 0.2, "g9": 0.15, "g13": 0.1, "g31": 0.1},
         "middle": {"g3": 0.35, "g1": 0.25, "g13": 0.1, "g27": 0.1, "g6": 0.1, "g4": 0.1},
         "bottom": {"g3": 0.3, "g1": 0.3, "g12": 0.2, "g10": 0.2}},
    )


def _ladle(d: _Dims) -> _Spec:
    rim = d("bowl_radius", 0.045, 0.06)
    depth = d("bowl_depth", 0.038, 0.06)
    length = d("handle_length", 0.29, 0.05)
    r_shaft = d("shaft_radius", 0.005, 0.05)
    r_grip = d("grip_radius", 0.0075, 0.05)
    steel, black = (190, 190, 200), (40, 40, 40)
    bowl = geo.sphere_cap(rim, depth)
    # The handle leaves the rim and slopes down so its end rests on the table.
    start = np.array([0.0, rim * 0.9, depth])
    end = np.array([0.0, rim + length, r_grip])
    split = 0.45
    mid = start + split * (end - start)
    shaft = geo.tube([start, mid], [r_shaft, r_shaft])
    grip_path = np.linspace(mid, end, 3)
    grip = geo.tube(grip_path, [r_shaft, r_grip, r_grip])
    parts = [
        _PartSpec("bowl", [bowl], steel, "ellipsoid"),
        _PartSpec("shaft", shaft, steel, "cylinder"),
        _PartSpec("grip", grip, black, "cylinder"),
    ]
    return _Spec(
        parts, 0.15,
        _prefs({"top": 0.70, "middle": 0.25, "bottom": 0.05},
               {"top": 0.75, "middle": 0.20, "bottom": 0.05},
               {"top": 0.85, "middle": 0.13, "bottom": 0.02}),
        {"top": {"g5": 0.25, "g3": 0.2, "g2": 0.2, "g16": 0.15, "g20": 0.1, "g17": 0.1},
         "middle": {"g2": 0.35, "g16": 0.25, "g14": 0.2, "g9": 0.2},
         "bottom": {"g12": 0.3, "g13": 0.3, "g11": 0.2, "g26": 0.2}},
    )


def _mug(d: _Dims) -> _Spec:
    r = d("radius", 0.041, 0.04)
    h = d("height", 0.095, 0.04)
    reach = d("handle_reach", 0.027, 0.06)
    r_tube = d("handle_radius", 0.006, 0.05)
    white, red = (230, 225, 215), (200, 60, 50)
    # C-shaped handle on +y: a half ellipse in the y-z plane, as seven tapered capsules.
    theta = np.linspace(-np.pi / 2, np.pi / 2, 8)
    zc, hz = 0.5 * h, 0.34 * h
    path = np.column_stack([np.zeros_like(theta), (r - r_tube) + reach * np.cos(theta),
                            zc + hz * np.sin(theta)])
    parts = [
        _PartSpec("body", [geo.frustum(r, r, 0.0, h)], white, "cylinder"),
        _PartSpec("handle", geo.tube(path, r_tube), red, "spherical_arch"),
    ]
    # With the handle the mug is longer across (y) than tall, so Eq. 2 picks y (core
    # Fig. 5, the laser-scanned mug): the handle is the top region, the far wall the bottom.
    return _Spec(
        parts, 0.33,
        _prefs({"top": 0.35, "middle": 0.55, "bottom": 0.10},
               {"top": 0.50, "middle": 0.45, "bottom": 0.05},
               {"top": 0.55, "middle": 0.40, "bottom": 0.05}),
        {"top": {"g31": 0.25, "g15": 0.2, "g4": 0.2, "g9": 0.15, "g33": 0.2},
         "middle": {"g3": 0.3, "g1": 0.25, "g13": 0.15, "g27": 0.15, "g6": 0.15},
         "bottom": {"g1": 0.4, "g3": 0.3, "g13": 0.3}},
    )


def _rubik_cube(d: _Dims) -> _Spec:
    s = d("side", 0.057, 0.02)
    parts = [_PartSpec("cube", [geo.rounded_box([s, s, s], 0.004, [0, 0, s / 2])],
                       (220, 40, 40), "cube")]
    grasps = {"g27": 0.25, "g13": 0.2, "g14": 0.15, "g7": 0.15, "g26": 0.1, "g9": 0.15}
    # A cube's three extents tie in Eq. 2, so its two Eq. 6 halves lie along whichever axis
    # a segmentation picks: only an even split is a well-defined preference.
    return _Spec(
        parts, 0.10,
        _prefs(_EVEN_HALVES, _EVEN_HALVES, _EVEN_HALVES),
        {"top": grasps, "bottom": grasps},
    )


def _sponge(d: _Dims) -> _Spec:
    length = d("length", 0.11, 0.05)
    width = d("width", 0.07, 0.05)
    t_foam = d("foam_thickness", 0.033, 0.06)
    t_pad = d("pad_thickness", 0.012, 0.08)
    parts = [
        _PartSpec("foam", [geo.rounded_box([width, length, t_foam], 0.004, [0, 0, t_foam / 2])],
                  (240, 210, 60), "box"),
        _PartSpec("scour_pad", [geo.box([width, length, t_pad], [0, 0, t_foam + t_pad / 2])],
                  (50, 140, 60), "box"),
    ]
    ends = {"g9": 0.3, "g24": 0.2, "g8": 0.25, "g16": 0.25}
    return _Spec(
        parts, 0.015,
        _prefs({"top": 0.1, "middle": 0.8, "bottom": 0.1},
               {"top": 0.075, "middle": 0.85, "bottom": 0.075},
               {"top": 0.15, "middle": 0.7, "bottom": 0.15}),
        {"middle": {"g6": 0.25, "g22": 0.2, "g30": 0.15, "g3": 0.15, "g27": 0.15, "g8": 0.1},
         "top": ends, "bottom": ends},
    )


def _spray_bottle(d: _Dims) -> _Spec:
    h_body = d("body_height", 0.16, 0.05)
    w = d("body_width", 0.09, 0.05)
    dep = d("body_depth", 0.055, 0.05)
    h_neck = d("neck_height", 0.025, 0.05)
    h_head = d("head_height", 0.05, 0.05)
    r_neck = 0.014 * (w / 0.09)
    z_head = h_body + h_neck
    parts = [
        _PartSpec("body", [geo.rounded_box([dep, w, h_body], 0.012, [0, 0, h_body / 2])],
                  (90, 170, 220), "rounded_box"),
        _PartSpec("neck", [geo.frustum(r_neck, r_neck, h_body - 0.002, z_head + 0.002)],
                  (250, 250, 250), "cylinder"),
        # Trigger head with the nozzle pointing forward (-x, towards the default camera).
        _PartSpec("head", [geo.rounded_box([0.07, 0.032, h_head], 0.006,
                                           [-0.012, 0, z_head + h_head / 2])],
                  (250, 250, 250), "box"),
        _PartSpec("trigger", [geo.rounded_box([0.012, 0.02, 0.045], 0.003,
                                              [-0.035, 0, z_head - 0.012])],
                  (230, 80, 40), "cuboid"),
    ]
    return _Spec(
        parts, 0.45,
        _prefs({"top": 0.35, "middle": 0.60, "bottom": 0.05},
               {"top": 0.40, "middle": 0.55, "bottom": 0.05},
               {"top": 0.75, "middle": 0.22, "bottom": 0.03}),
        {"top": {"g17": 0.35, "g3": 0.2, "g4": 0.15, "g5": 0.1, "g2": 0.2},
         "middle": {"g3": 0.3, "g1": 0.3, "g4": 0.15, "g22": 0.1, "g6": 0.15},
         "bottom": {"g1": 0.4, "g3": 0.3, "g30": 0.3}},
    )


def _wiimote(d: _Dims) -> _Spec:
    length = d("length", 0.148, 0.02)
    width = d("width", 0.036, 0.03)
    thick = d("thickness", 0.031, 0.03)
    parts = [
        _PartSpec("body", [geo.rounded_box([width, length, thick], 0.007, [0, 0, thick / 2])],
                  (245, 245, 245), "cuboid"),
        # D-pad and A button raised on the top face near the +y end.
        _PartSpec("buttons", [geo.box([0.018, 0.03, 0.003],
                                      [0, 0.5 * length - 0.035, thick + 0.0012])],
                  (120, 120, 130), "box"),
    ]
    return _Spec(
        parts, 0.11,
        _prefs({"top": 0.10, "middle": 0.60, "bottom": 0.30},
               {"top": 0.10, "middle": 0.55, "bottom": 0.35},
               {"top": 0.10, "middle": 0.40, "bottom": 0.50}),
        {"middle": {"g3": 0.3, "g6": 0.2, "g22": 0.15, "g27": 0.15, "g2": 0.2},
         "bottom": {"g3": 0.35, "g2": 0.3, "g17": 0.2, "g6": 0.15},
         "top": {"g9": 0.35, "g24": 0.2, "g8": 0.25, "g16": 0.2}},
    )


def _nunchuck(d: _Dims) -> _Spec:
    head_r = np.array([d("head_width", 0.036, 0.04) / 2, d("head_length", 0.048, 0.04) / 2,
                       d("head_height", 0.032, 0.04) / 2])
    grip_len = d("grip_length", 0.07, 0.05)
    r0, r1 = d("grip_radius", 0.016, 0.05), 0.011
    y_head = 0.03
    head = geo.ellipsoid(head_r, [0, y_head, head_r[2]])
    start = np.array([0.0, y_head - 0.018, head_r[2]])
    end = np.array([0.0, start[1] - grip_len, r1])
    grip = geo.tube(np.linspace(start, end, 3), [r0, 0.5 * (r0 + r1), r1])
    parts = [
        _PartSpec("head", [head], (235, 235, 235), "ellipsoid"),
        _PartSpec("grip", grip, (235, 235, 235), "cylinder"),
    ]
    return _Spec(
        parts, 0.045,
        _prefs({"top": 0.25, "middle": 0.70, "bottom": 0.05},
               {"top": 0.20, "middle": 0.75, "bottom": 0.05},
               {"top": 0.30, "middle": 0.60, "bottom": 0.10}),
        {"middle": {"g3": 0.35, "g2": 0.25, "g4": 0.2, "g27": 0.2},
         "top": {"g13": 0.3, "g27": 0.3, "g14": 0.2, "g11": 0.2},
         "bottom": {"g2": 0.4, "g9": 0.3, "g14": 0.3}},
    )


def _flat_based_ellipsoid(radii: NDArray[np.float64], cut: float) -> trimesh.Trimesh:
    """Ellipsoid sliced flat ``cut * radii[2]`` below its centre, resting on z = 0."""
    e = geo.ellipsoid(radii)
    v = e.vertices.copy()
    v[:, 2] = np.maximum(v[:, 2], -cut * radii[2])
    hull = trimesh.convex.convex_hull(v)
    hull.apply_translation([0.0, 0.0, cut * radii[2]])
    return hull


def _wooden_cat(d: _Dims) -> _Spec:
    body_r = np.array([d("body_depth", 0.052, 0.05) / 2, d("body_width", 0.042, 0.05) / 2,
                       d("body_height", 0.064, 0.05) / 2])
    head_r = d("head_radius", 0.019, 0.05)
    wood, dark = (190, 140, 90), (150, 105, 65)
    z_head = 1.8 * body_r[2] + 0.6 * head_r  # the body is cut flat 0.2 r_z up: it sits
    ears = [geo.frustum(0.007, 0.0, 0.0, 0.013) for _ in range(2)]
    for ear, side in zip(ears, (-1, 1), strict=True):
        ear.apply_translation([0.004, side * 0.009, z_head + 0.7 * head_r])
    tail_path = [[-body_r[0] * 0.9, 0.0, 0.006], [-0.6 * body_r[0], body_r[1] * 1.1, 0.006],
                 [0.3 * body_r[0], body_r[1] * 1.25, 0.005], [0.8 * body_r[0], body_r[1], 0.005]]
    parts = [
        _PartSpec("body", [_flat_based_ellipsoid(body_r, 0.8)], wood, "ellipsoid"),
        _PartSpec("head", [geo.ellipsoid([head_r] * 3, [0.006, 0, z_head])] + ears, wood,
                  "sphere"),
        _PartSpec("tail", geo.tube(tail_path, 0.005), dark, "cylinder"),
    ]
    return _Spec(
        parts, 0.06,
        _prefs({"top": 0.35, "middle": 0.60, "bottom": 0.05},
               {"top": 0.45, "middle": 0.50, "bottom": 0.05},
               {"top": 0.25, "middle": 0.70, "bottom": 0.05}),
        {"middle": {"g13": 0.3, "g27": 0.3, "g11": 0.2, "g26": 0.2},
         "top": {"g14": 0.3, "g27": 0.3, "g9": 0.2, "g13": 0.2},
         "bottom": {"g13": 0.5, "g27": 0.5}},
    )


def _can(d: _Dims) -> _Spec:
    r = d("radius", 0.033, 0.03)
    h = d("height", 0.115, 0.03)
    lid_h = 0.006
    parts = [
        _PartSpec("body", [geo.frustum(r, r, 0.0, h - lid_h)], (200, 30, 40), "cylinder"),
        _PartSpec("lid", [geo.frustum(r, 0.88 * r, h - lid_h, h)], (200, 200, 205), "cylinder"),
    ]
    return _Spec(
        parts, 0.35,
        _prefs({"top": 0.10, "middle": 0.85, "bottom": 0.05},
               {"top": 0.15, "middle": 0.80, "bottom": 0.05},
               {"top": 0.07, "middle": 0.90, "bottom": 0.03}),
        {"middle": {"g3": 0.35, "g1": 0.2, "g13": 0.15, "g27": 0.15, "g6": 0.15},
         "top": {"g12": 0.35, "g10": 0.25, "g13": 0.2, "g27": 0.2},
         "bottom": {"g1": 0.5, "g3": 0.5}},
    )


def _cereal_box(d: _Dims) -> _Spec:
    ext = [d("depth", 0.07, 0.05), d("width", 0.19, 0.05), d("height", 0.27, 0.05)]
    parts = [_PartSpec("box", [geo.box(ext, [0, 0, ext[2] / 2])], (230, 180, 40), "box")]
    return _Spec(
        parts, 0.5,
        _prefs({"top": 0.20, "middle": 0.75, "bottom": 0.05},
               {"top": 0.25, "middle": 0.70, "bottom": 0.05},
               {"top": 0.40, "middle": 0.55, "bottom": 0.05}),
        {"middle": {"g3": 0.2, "g22": 0.25, "g6": 0.2, "g30": 0.15, "g1": 0.2},
         "top": {"g22": 0.3, "g6": 0.3, "g8": 0.2, "g24": 0.2},
         "bottom": {"g1": 0.5, "g30": 0.5}},
    )


def _hammer(d: _Dims) -> _Spec:
    length = d("handle_length", 0.27, 0.04)
    hw, ht = d("handle_width", 0.03, 0.05), d("handle_thickness", 0.022, 0.05)
    head_len = d("head_length", 0.10, 0.05)
    head_s = d("head_size", 0.025, 0.05)
    y0, y1 = -0.5 * length, 0.5 * length
    # The head, the wider end, at -y: the bottom, as decomposition names a lying object's
    # wider end (segmentation.wider_end); the grip is the top. (Turned by pi about z from
    # the earlier +y head, so the same hammer: the head's offset is along -x too.)
    split = y1 - 0.45 * length
    zc = head_s / 2  # the head lies on its side; the handle hovers 1-2 mm above the table
    parts = [
        _PartSpec("grip", [geo.rounded_box([hw, y1 - split, ht], 0.006,
                                           [0, 0.5 * (split + y1), zc])],
                  (30, 30, 30), "cuboid"),
        _PartSpec("shaft", [geo.rounded_box([0.85 * hw, split - y0, 0.85 * ht], 0.005,
                                            [0, 0.5 * (y0 + split), zc])],
                  (170, 120, 70), "cuboid"),
        _PartSpec("head", [geo.box([head_len, head_s, head_s], [-0.15 * head_len, y0, zc])],
                  (120, 120, 130), "cuboid", density_factor=12.0),
    ]
    return _Spec(
        parts, 0.6,
        _prefs({"top": 0.55, "middle": 0.35, "bottom": 0.10},
               {"top": 0.50, "middle": 0.40, "bottom": 0.10},
               {"top": 0.60, "middle": 0.30, "bottom": 0.10}),
        {"top": {"g3": 0.3, "g1": 0.2, "g17": 0.2, "g5": 0.15, "g4": 0.15},
         "middle": {"g2": 0.3, "g3": 0.3, "g4": 0.2, "g16": 0.2},
         "bottom": {"g8": 0.3, "g14": 0.3, "g9": 0.2, "g3": 0.2}},
    )


def _tennis_ball(d: _Dims) -> _Spec:
    r = d("radius", 0.0335, 0.02)
    parts = [_PartSpec("ball", [geo.ellipsoid([r, r, r], [0, 0, r])], (200, 230, 50), "sphere")]
    grasps = {"g11": 0.2, "g13": 0.25, "g27": 0.2, "g26": 0.15, "g28": 0.1, "g14": 0.1}
    return _Spec(  # a ball's extents tie too (see the Rubik cube)
        parts, 0.058,
        _prefs(_EVEN_HALVES, _EVEN_HALVES, _EVEN_HALVES),
        {"top": grasps, "bottom": grasps},
    )


def _cup(d: _Dims) -> _Spec:
    r0, r1 = d("bottom_radius", 0.028, 0.05), d("top_radius", 0.04, 0.05)
    h = d("height", 0.10, 0.05)
    parts = [
        _PartSpec("base", [geo.frustum(r0, r0 + 0.1 * (r1 - r0), 0.0, 0.1 * h)],
                  (60, 120, 200), "cylinder"),
        _PartSpec("body", [geo.frustum(r0 + 0.1 * (r1 - r0), r1, 0.1 * h, h)],
                  (90, 150, 230), "cylinder"),
    ]
    return _Spec(
        parts, 0.08,
        _prefs({"top": 0.25, "middle": 0.70, "bottom": 0.05},
               {"top": 0.30, "middle": 0.65, "bottom": 0.05},
               {"top": 0.15, "middle": 0.80, "bottom": 0.05}),
        {"middle": {"g3": 0.3, "g1": 0.2, "g13": 0.2, "g27": 0.15, "g6": 0.15},
         "top": {"g12": 0.3, "g13": 0.3, "g27": 0.2, "g10": 0.2},
         "bottom": {"g3": 0.4, "g12": 0.3, "g1": 0.3}},
    )


def _banana(d: _Dims) -> _Spec:
    chord = d("length", 0.18, 0.05)
    sag = d("curvature", 0.035, 0.1)
    r_max = d("radius", 0.018, 0.05)
    t = np.linspace(0.0, 1.0, 9)
    y = chord * (t - 0.5)
    x = sag * (1.0 - (2.0 * t - 1.0) ** 2)  # curved sideways, lying on the table
    radii = 0.005 + (r_max - 0.005) * np.sin(np.pi * t) ** 0.6
    path = np.column_stack([x - 0.5 * sag, y, radii])  # each section touches z = 0
    pieces = geo.tube(path, radii)
    stalk_end = path[-1] + np.array([-0.003, 0.018, 0.004])
    stalk = geo.tube([path[-1], stalk_end], [0.0045, 0.004])
    yellow, brown = (240, 215, 60), (110, 85, 40)
    parts = [
        _PartSpec("tip", pieces[:2], yellow, "rounded_spinning_top"),
        _PartSpec("body", pieces[2:6], yellow, "ellipsoid"),
        _PartSpec("stem_end", pieces[6:] + stalk, brown, "cylinder"),
    ]
    return _Spec(
        parts, 0.12,
        _prefs({"top": 0.15, "middle": 0.80, "bottom": 0.05},
               {"top": 0.20, "middle": 0.75, "bottom": 0.05},
               {"top": 0.35, "middle": 0.60, "bottom": 0.05}),
        {"middle": {"g3": 0.3, "g2": 0.2, "g27": 0.2, "g6": 0.15, "g4": 0.15},
         "top": {"g9": 0.35, "g24": 0.25, "g14": 0.2, "g2": 0.2},
         "bottom": {"g9": 0.4, "g14": 0.3, "g24": 0.3}},
    )


def _screwdriver(d: _Dims) -> _Spec:
    l_handle = d("handle_length", 0.095, 0.04)
    r_handle = d("handle_radius", 0.015, 0.05)
    l_shaft = d("shaft_length", 0.11, 0.05)
    r_shaft = d("shaft_radius", 0.0035, 0.05)
    y0 = -0.5 * (l_handle + l_shaft + 0.01)
    handle = geo.frustum(r_handle, r_handle, 0.0, l_handle)
    shaft = geo.frustum(r_shaft, r_shaft, l_handle, l_handle + l_shaft)
    tip = geo.box([0.007, 0.0015, 0.01], [0, 0, l_handle + l_shaft + 0.005])
    # Built along z, then laid down along +y, resting on the handle.
    lay = trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0])
    lay[:3, 3] = [0.0, y0, r_handle]
    for m in (handle, shaft, tip):
        m.apply_transform(lay)
    parts = [
        _PartSpec("handle", [handle], (200, 40, 40), "cylinder"),
        _PartSpec("shaft", [shaft], (180, 180, 190), "cylinder"),
        _PartSpec("tip", [tip], (180, 180, 190), "box"),
    ]
    return _Spec(
        parts, 0.10,
        _prefs({"top": 0.05, "middle": 0.20, "bottom": 0.75},
               {"top": 0.05, "middle": 0.15, "bottom": 0.80},
               {"top": 0.03, "middle": 0.12, "bottom": 0.85}),
        {"bottom": {"g3": 0.3, "g2": 0.25, "g21": 0.15, "g20": 0.1, "g5": 0.2},
         "middle": {"g20": 0.3, "g14": 0.3, "g9": 0.2, "g24": 0.2},
         "top": {"g24": 0.5, "g9": 0.5}},
    )


_BUILDERS: dict[str, Callable[[_Dims], _Spec]] = {
    "bottle": _bottle,
    "ladle": _ladle,
    "mug": _mug,
    "rubik_cube": _rubik_cube,
    "sponge": _sponge,
    "spray_bottle": _spray_bottle,
    "wiimote": _wiimote,
    "nunchuck": _nunchuck,
    "wooden_cat": _wooden_cat,
    "can": _can,
    "cereal_box": _cereal_box,
    "hammer": _hammer,
    "tennis_ball": _tennis_ball,
    "cup": _cup,
    "banana": _banana,
    "screwdriver": _screwdriver,
}

OBJECTS: tuple[str, ...] = tuple(_BUILDERS)

# Impossible sizes: below this an object is not graspable by a human hand, above it
# not a tabletop object (and probably a unit error).
MIN_EXTENT = 0.005  # m
MAX_EXTENT = 2.0  # m
SHARE_SAMPLES = 20_000  # surface samples per part for its region shares
WHOLE_SPAN = 0.85  # a part this long (fraction of the major axis) is labelled `whole`


def check_object_name(name: str) -> str:
    """Canonical object name, or ``ValueError`` listing the valid ones."""
    key = str(name).strip().lower().replace("-", "_").replace(" ", "_")
    aliases = {"wii_mote": "wiimote", "wii_nunchuck": "nunchuck", "cat": "wooden_cat",
               "spray": "spray_bottle", "rubik": "rubik_cube", "rubiks_cube": "rubik_cube"}
    key = aliases.get(key, key)
    if key not in _BUILDERS:
        raise ValueError(f"unknown object {name!r}; valid objects: {', '.join(OBJECTS)}")
    return key


def _area_shares(mesh: trimesh.Trimesh, axis: int,
                 bounds: Mapping[str, tuple[float, float]]) -> dict[str, float]:
    # Uniform surface samples (faces can span the whole object, so face centroids won't
    # do); a fixed seed keeps labels deterministic, 20 000 samples give shares to ~0.4 %.
    pts, _ = trimesh.sample.sample_surface(mesh, SHARE_SAMPLES, seed=0)
    labels = region_labels(pts[:, axis], bounds)
    return {r: float(np.mean(labels == r)) for r in bounds}


def _normalise(table: Mapping[str, float], keep: set[str] | None = None) -> dict[str, float]:
    items = {k: float(v) for k, v in table.items() if keep is None or k in keep}
    s = sum(items.values())
    if s <= 0:
        raise ValueError("preference table has no mass over the object's regions")
    return {k: v / s for k, v in items.items()}


def object_names(objects: str | Sequence[str] = "all") -> list[str]:
    """``"all"`` (every bundled kind, in :data:`OBJECTS` order) or the given names,
    checked: an unknown name raises ``ValueError`` listing the bundled ones."""
    names = list(OBJECTS) if objects == "all" else list(objects)
    unknown = [n for n in names if n not in OBJECTS]
    if unknown:
        raise ValueError(f"unknown objects {unknown}; bundled: {', '.join(OBJECTS)}")
    return names


def make_object(name: str, seed: int | None = None, scale: float = 1.0) -> EverydayObject:
    """Build an everyday object instance.

    Parameters
    ----------
    name : str
        One of :data:`OBJECTS` (a few aliases such as ``"wii-mote"`` are accepted).
    seed : int or None
        ``None`` for the nominal instance; an integer draws dimensions a few per cent
        around it (deterministic per seed).
    scale : float
        Uniform scale on top (1 = real size); sizes outside 5 mm - 2 m are refused.

    Returns
    -------
    EverydayObject
    """
    key = check_object_name(name)
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))
                             or seed < 0):
        raise ValueError(f"seed must be a non-negative integer or None, got {seed!r}")
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a positive finite number, got {scale!r}")
    dims = _Dims(None if seed is None else int(seed))  # `scale` is applied below
    spec = _BUILDERS[key](dims)
    pieces = [c for p in spec.parts for c in p.pieces]
    volume = sum(c.volume for c in pieces)  # before scaling
    lo = np.min([c.bounds[0] for c in pieces], axis=0)
    hi = np.max([c.bounds[1] for c in pieces], axis=0)
    shift = np.array([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    transform = np.eye(4)
    transform[:3, :3] *= scale
    transform[:3, 3] = shift * scale
    extents = (hi - lo) * scale
    if extents.max() > MAX_EXTENT or extents.min() < MIN_EXTENT / 4 or extents.max() < MIN_EXTENT:
        raise ValueError(
            f"scale {scale:g} makes the {key} {extents.max():.3g} m long; objects must be "
            f"between {MIN_EXTENT} and {MAX_EXTENT} m (try a scale between "
            f"{MIN_EXTENT / (hi - lo).max():.2g} and {MAX_EXTENT / (hi - lo).max():.2g})"
        )
    for c in pieces:
        c.apply_transform(transform)
    axis = major_axis(extents)
    all_lo = np.min([c.bounds[0] for c in pieces], axis=0)
    all_hi = np.max([c.bounds[1] for c in pieces], axis=0)
    bounds = region_bounds(float(all_lo[axis]), float(all_hi[axis]))
    parts = []
    for p in spec.parts:
        mesh = trimesh.util.concatenate(p.pieces) if len(p.pieces) > 1 else p.pieces[0].copy()
        shares = _area_shares(mesh, axis, bounds)
        span = (mesh.bounds[1, axis] - mesh.bounds[0, axis]) / extents[axis]
        # A part running (nearly) end to end is the whole object along the major axis.
        region = "whole" if span >= WHOLE_SPAN else max(shares, key=shares.__getitem__)
        parts.append(ObjectPart(p.name, region, mesh, tuple(p.pieces), p.color, p.primitive,
                                MappingProxyType(shares), p.density_factor))
    present = set(bounds)
    prefs = {t: MappingProxyType(_normalise(spec.part_preferences[t], present)) for t in TASKS}
    grasps = {}
    for region in present:
        table = spec.grasp_preferences.get(region)
        if table is None:
            raise AssertionError(f"{key}: no grasp preferences for region {region}")
        unknown = set(table) - set(GRASP_IDS)
        if unknown:
            raise AssertionError(f"{key}: unknown grasp ids {sorted(unknown)}")
        grasps[region] = MappingProxyType(_normalise(table))
    mass = spec.mass * scale**3 * (1.0 if seed is None else volume / _nominal_volume(key))
    assert set(REGIONS) >= present
    return EverydayObject(
        name=key,
        parts=tuple(parts),
        mass=float(mass),
        part_preferences=MappingProxyType(prefs),
        grasp_preferences=MappingProxyType(grasps),
        dimensions=MappingProxyType({k: v * scale for k, v in dims.values.items()}),
        seed=None if seed is None else int(seed),
    )


_NOMINAL_VOLUME: dict[str, float] = {}


def _nominal_volume(key: str) -> float:
    """Volume of the nominal instance (m^3): a varied instance's mass scales with it."""
    if key not in _NOMINAL_VOLUME:
        spec = _BUILDERS[key](_Dims(None))
        _NOMINAL_VOLUME[key] = sum(c.volume for p in spec.parts for c in p.pieces)
    return _NOMINAL_VOLUME[key]
