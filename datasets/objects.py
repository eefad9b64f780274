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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from graspkb.datasets._geometry import write_obj
from graspkb.datasets.catalogue import BUILDERS, OBJECTS, Dimensions, ObjectSpec
from graspkb.datasets.regions import AXIS_NAMES, major_axis, region_bounds, region_labels
from graspkb.kb.urdf import UrdfShape, add_link, urdf_robot, write_urdf
from graspkb.kb.vocabulary import GRASP_IDS, REGIONS, TASKS

__all__ = [
    "OBJECTS",
    "EverydayObject",
    "ObjectPart",
    "check_object_name",
    "make_object",
    "object_names",
]

logger = logging.getLogger(__name__)

URDF_DIGITS = 6  # significant digits of an object URDF's numbers (mass, inertia, centre)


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
        """Region label of each point.

        Parameters
        ----------
        points : array_like, shape (n, 3)
            Object frame, m.

        Returns
        -------
        ndarray of str, shape (n,)
            ``top``, ``middle``, ``bottom`` or ``whole``.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        return region_labels(pts[:, self.major_axis], self.regions)

    def part(self, name: str) -> ObjectPart:
        """The part called ``name``.

        Parameters
        ----------
        name : str
            E.g. ``"handle"``; an unknown name raises ``ValueError`` listing the parts.

        Returns
        -------
        ObjectPart
        """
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
        path : path
            Destination; its folder is created.
        centered : bool
            False (default): the object's own frame (table z = 0). True: shifted so the
            origin is the surface centroid, the frame of a demonstration ``models/``
            file (DESIGN.md).

        Returns
        -------
        Path
        """
        path = Path(path)
        mesh = self.mesh.copy()
        if centered:
            mesh.apply_translation(-self.centroid)
        # OBJ carries colour per vertex: give each vertex its part's colour.
        mesh.visual.vertex_colors = mesh.visual.vertex_colors
        path.parent.mkdir(parents=True, exist_ok=True)
        return write_obj(mesh, path, include_color=True, include_normals=False)

    def to_urdf(self, path: str | Path) -> Path:
        """Write a pybullet-loadable URDF with its mesh files beside it.

        One link whose frame is the object frame (table z = 0, centred at x = y = 0);
        a ``<visual>`` per part with its colour; a ``<collision>`` per convex piece (each
        written as its convex hull, so pybullet's convex-hull loading is exact); mass and
        inertia about the centre of mass from the part densities. Written with
        :mod:`synthesis.urdf`'s writer, numbers to :data:`URDF_DIGITS` digits.

        Parameters
        ----------
        path : path
            Destination, ``*.urdf``; the mesh files ``<stem>_visual_<i>_<part>.obj`` and
            ``<stem>_collision_<k>.obj`` go beside it.

        Returns
        -------
        Path
        """
        path = Path(path)
        if path.suffix.lower() != ".urdf":
            raise ValueError(f"URDF path must end in .urdf, got {path.name!r}")
        path.parent.mkdir(parents=True, exist_ok=True)
        stem = path.stem
        mass, com, inertia = self._mass_properties
        visuals, collisions = [], []
        for i, part in enumerate(self.parts):
            fname = f"{stem}_visual_{i}_{part.name}.obj"
            write_obj(part.mesh, path.parent / fname, include_normals=False)
            rgba = (*(c / 255.0 for c in part.color), 1.0)
            visuals.append(UrdfShape("mesh", {"filename": fname, "scale": (1, 1, 1)},
                                     name=part.name, material=(f"{self.name}_{part.name}", rgba)))
        for k, (part, piece) in enumerate((p, c) for p in self.parts for c in p.convex_pieces):
            fname = f"{stem}_collision_{k}.obj"
            write_obj(piece.convex_hull, path.parent / fname, include_normals=False)
            collisions.append(UrdfShape("mesh", {"filename": fname, "scale": (1, 1, 1)},
                                        name=f"{part.name}_{k}"))
        robot = urdf_robot(self.name)
        com_T = np.eye(4)
        com_T[:3, 3] = com
        add_link(robot, self.name, mass=mass, inertia=inertia, inertial_T=com_T,
                 visuals=visuals, collisions=collisions, digits=URDF_DIGITS)
        return write_urdf(path, robot)

    def summary(self) -> dict[str, Any]:
        """The object in a few JSON-ready numbers, for tables.

        Returns
        -------
        dict
            ``name``, ``extents`` (m, 3 numbers), ``mass`` (kg), ``major_axis`` (``"x"``,
            ``"y"`` or ``"z"``) and ``parts`` (part -> region).
        """
        return {
            "name": self.name,
            "extents": [round(float(e), 4) for e in self.extents],
            "mass": round(self.mass, 4),
            "major_axis": AXIS_NAMES[self.major_axis],
            "parts": {p.name: p.region for p in self.parts},
        }



# Impossible sizes: below this an object is not graspable by a human hand, above it
# not a tabletop object (and probably a unit error).
MIN_EXTENT = 0.005  # m
MAX_EXTENT = 2.0  # m
SHARE_SAMPLES = 20_000  # surface samples per part for its region shares
WHOLE_SPAN = 0.85  # a part this long (fraction of the major axis) is labelled `whole`


def check_object_name(name: str) -> str:
    """Canonical object name, or ``ValueError`` listing the valid ones.

    Parameters
    ----------
    name : str
        A kind of :data:`OBJECTS`, any case, ``-`` or space for ``_``, or an alias
        (``"wii-mote"``, ``"cat"``, ``"rubiks cube"`` …).

    Returns
    -------
    str
        The name in :data:`OBJECTS`.
    """
    key = str(name).strip().lower().replace("-", "_").replace(" ", "_")
    aliases = {"wii_mote": "wiimote", "wii_nunchuck": "nunchuck", "cat": "wooden_cat",
               "spray": "spray_bottle", "rubik": "rubik_cube", "rubiks_cube": "rubik_cube"}
    key = aliases.get(key, key)
    if key not in BUILDERS:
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
    """The object names a command works on, checked.

    Parameters
    ----------
    objects : "all" or sequence of str
        ``"all"``: every bundled kind, in :data:`OBJECTS` order; else exact names (an
        unknown one raises ``ValueError`` listing the bundled ones).

    Returns
    -------
    list of str
    """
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
    dims = Dimensions(None if seed is None else int(seed))  # `scale` is applied below
    spec = BUILDERS[key](dims)
    volume = sum(c.volume for p in spec.parts for c in p.pieces)  # before scaling
    extents = _place_pieces(spec, key, scale)
    axis = major_axis(extents)
    pieces = [c for p in spec.parts for c in p.pieces]
    all_lo = np.min([c.bounds[0] for c in pieces], axis=0)
    all_hi = np.max([c.bounds[1] for c in pieces], axis=0)
    bounds = region_bounds(float(all_lo[axis]), float(all_hi[axis]))
    prefs, grasps = _preference_tables(spec, key, bounds)
    mass = spec.mass * scale**3 * (1.0 if seed is None else volume / _nominal_volume(key))
    return EverydayObject(
        name=key,
        parts=_labelled_parts(spec, axis, bounds, extents),
        mass=float(mass),
        part_preferences=MappingProxyType(prefs),
        grasp_preferences=MappingProxyType(grasps),
        dimensions=MappingProxyType({k: v * scale for k, v in dims.values.items()}),
        seed=None if seed is None else int(seed),
    )


def _place_pieces(spec: ObjectSpec, key: str, scale: float) -> NDArray[np.float64]:
    """Scale the pieces in place and move them onto the table (z = 0), centred at x = y = 0;
    their extents (3,), m, or a one-line error for an impossible size."""
    pieces = [c for p in spec.parts for c in p.pieces]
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
    return extents


def _labelled_parts(spec: ObjectSpec, axis: int, bounds: Mapping[str, tuple[float, float]],
                    extents: NDArray[np.float64]) -> tuple[ObjectPart, ...]:
    """The parts with their region shares and ground-truth region (module docstring)."""
    parts = []
    for p in spec.parts:
        mesh = trimesh.util.concatenate(p.pieces) if len(p.pieces) > 1 else p.pieces[0].copy()
        shares = _area_shares(mesh, axis, bounds)
        span = (mesh.bounds[1, axis] - mesh.bounds[0, axis]) / extents[axis]
        # A part running (nearly) end to end is the whole object along the major axis.
        region = "whole" if span >= WHOLE_SPAN else max(shares, key=shares.__getitem__)
        parts.append(ObjectPart(p.name, region, mesh, tuple(p.pieces), p.color, p.primitive,
                                MappingProxyType(shares), p.density_factor))
    return tuple(parts)


def _preference_tables(spec: ObjectSpec, key: str, bounds: Mapping[str, tuple[float, float]]
                       ) -> tuple[dict[str, Mapping[str, float]], dict[str, Mapping[str, float]]]:
    """The spec's task -> region and region -> grasp tables over the regions present,
    normalised (regions in ``bounds`` order)."""
    present = set(bounds)
    assert set(REGIONS) >= present
    prefs = {t: MappingProxyType(_normalise(spec.part_preferences[t], present)) for t in TASKS}
    grasps = {}
    for region in bounds:
        table = spec.grasp_preferences.get(region)
        if table is None:
            raise AssertionError(f"{key}: no grasp preferences for region {region}")
        unknown = set(table) - set(GRASP_IDS)
        if unknown:
            raise AssertionError(f"{key}: unknown grasp ids {sorted(unknown)}")
        grasps[region] = MappingProxyType(_normalise(table))
    return prefs, grasps


_NOMINAL_VOLUME: dict[str, float] = {}


def _nominal_volume(key: str) -> float:
    """Volume of the nominal instance (m^3): a varied instance's mass scales with it."""
    if key not in _NOMINAL_VOLUME:
        spec = BUILDERS[key](Dimensions(None))
        _NOMINAL_VOLUME[key] = sum(c.volume for p in spec.parts for c in p.pieces)
    return _NOMINAL_VOLUME[key]
