"""The catalogue of everyday objects: one procedural builder per kind, with its preferences.

Each builder draws the kind's dimensions (:class:`Dimensions`: nominal, or varied a few per
cent by a seed), builds its convex pieces (:mod:`datasets._geometry`) grouped into named
parts, and states the kind's mass and the human preferences of core Figs. 16-17: which
region people hold for each task, which grasp types on each region
(:mod:`datasets.objects` turns a spec into an :class:`~datasets.objects.EverydayObject`).
Pieces are built in the kind's own construction frame; ``make_object`` places them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray

from graspkb.datasets import _geometry as geo

__all__ = ["BUILDERS", "OBJECTS", "Dimensions", "ObjectSpec", "PartSpec"]


class Dimensions:
    """Draws a kind's dimensions: the nominal values, or seeded variations around them.

    Parameters
    ----------
    seed : int or None
        ``None``: every call returns the nominal value; an integer seeds the variations.

    Attributes
    ----------
    values : dict of str to float
        Every dimension drawn so far, m.
    """

    def __init__(self, seed: int | None) -> None:
        self.rng = None if seed is None else np.random.default_rng(seed)
        self.values: dict[str, float] = {}

    def __call__(self, name: str, nominal: float, rel: float = 0.05) -> float:
        """Draw dimension ``name``: ``nominal`` (m) times a uniform factor in 1 ± ``rel``."""
        value = nominal if self.rng is None else nominal * (1.0 + rel * self.rng.uniform(-1, 1))
        self.values[name] = value
        return value


@dataclass
class PartSpec:
    """A named part as a builder makes it.

    Attributes
    ----------
    name : str
    pieces : list of trimesh.Trimesh
        Convex pieces, construction frame, m.
    color : tuple of int
        RGB 0-255.
    primitive : str
        The primitive a fit of the part is expected to resemble.
    density_factor : float
        Density relative to the other parts.
    """

    name: str
    pieces: list[trimesh.Trimesh]
    color: tuple[int, int, int]
    primitive: str
    density_factor: float = 1.0


@dataclass
class ObjectSpec:
    """What a builder returns for one kind.

    Attributes
    ----------
    parts : list of PartSpec
    mass : float
        Nominal mass, kg.
    part_preferences : dict
        ``{task: {region: weight}}``.
    grasp_preferences : dict
        ``{region: {grasp_id: weight}}``.
    """

    parts: list[PartSpec]
    mass: float
    part_preferences: dict[str, dict[str, float]]
    grasp_preferences: dict[str, dict[str, float]]


def _prefs(place: dict[str, float], lift: dict[str, float],
           pour: dict[str, float]) -> dict[str, dict[str, float]]:
    return {"pick_place": place, "pick_lift": lift, "pick_pour": pour}


_EVEN_HALVES = {"top": 0.5, "bottom": 0.5}


def _bottle(d: Dimensions) -> ObjectSpec:
    h = d("height", 0.21, 0.05)
    r = d("radius", 0.0325, 0.05)
    r_neck = d("neck_radius", 0.013, 0.05)
    h_cap = d("cap_height", 0.015, 0.05)
    h_neck = d("neck_height", 0.025, 0.05)
    h_sh = d("shoulder_height", 0.025, 0.05)
    z_body = h - h_cap - h_neck - h_sh
    blue, white = (120, 170, 230), (235, 235, 240)
    parts = [
        PartSpec("body", [geo.frustum(r, r, 0.0, z_body)], blue, "cylinder"),
        PartSpec("shoulder", [geo.frustum(r, r_neck, z_body, z_body + h_sh)], blue,
                 "rounded_spinning_top"),
        PartSpec("neck", [geo.frustum(r_neck, r_neck, z_body + h_sh, h - h_cap)], blue,
                 "cylinder"),
        PartSpec("cap", [geo.frustum(r_neck * 1.15, r_neck * 1.15, h - h_cap, h)], white,
                 "cylinder"),
    ]
    return ObjectSpec(
        parts, 0.53,
        _prefs({"top": 0.25, "middle": 0.70, "bottom": 0.05},
               {"top": 0.15, "middle": 0.80, "bottom": 0.05},
               {"top": 0.10, "middle": 0.85, "bottom": 0.05}),
        {"top": {"g2": 0.25, "g14": 0.2, "g27": 0.2, "g9": 0.15, "g13": 0.1, "g31": 0.1},
         "middle": {"g3": 0.35, "g1": 0.25, "g13": 0.1, "g27": 0.1, "g6": 0.1, "g4": 0.1},
         "bottom": {"g3": 0.3, "g1": 0.3, "g12": 0.2, "g10": 0.2}},
    )


def _ladle(d: Dimensions) -> ObjectSpec:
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
        PartSpec("bowl", [bowl], steel, "ellipsoid"),
        PartSpec("shaft", shaft, steel, "cylinder"),
        PartSpec("grip", grip, black, "cylinder"),
    ]
    return ObjectSpec(
        parts, 0.15,
        _prefs({"top": 0.70, "middle": 0.25, "bottom": 0.05},
               {"top": 0.75, "middle": 0.20, "bottom": 0.05},
               {"top": 0.85, "middle": 0.13, "bottom": 0.02}),
        {"top": {"g5": 0.25, "g3": 0.2, "g2": 0.2, "g16": 0.15, "g20": 0.1, "g17": 0.1},
         "middle": {"g2": 0.35, "g16": 0.25, "g14": 0.2, "g9": 0.2},
         "bottom": {"g12": 0.3, "g13": 0.3, "g11": 0.2, "g26": 0.2}},
    )


def _mug(d: Dimensions) -> ObjectSpec:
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
        PartSpec("body", [geo.frustum(r, r, 0.0, h)], white, "cylinder"),
        PartSpec("handle", geo.tube(path, r_tube), red, "spherical_arch"),
    ]
    # With the handle the mug is longer across (y) than tall, so Eq. 2 picks y (core
    # Fig. 5, the laser-scanned mug): the handle is the top region, the far wall the bottom.
    return ObjectSpec(
        parts, 0.33,
        _prefs({"top": 0.35, "middle": 0.55, "bottom": 0.10},
               {"top": 0.50, "middle": 0.45, "bottom": 0.05},
               {"top": 0.55, "middle": 0.40, "bottom": 0.05}),
        {"top": {"g31": 0.25, "g15": 0.2, "g4": 0.2, "g9": 0.15, "g33": 0.2},
         "middle": {"g3": 0.3, "g1": 0.25, "g13": 0.15, "g27": 0.15, "g6": 0.15},
         "bottom": {"g1": 0.4, "g3": 0.3, "g13": 0.3}},
    )


def _rubik_cube(d: Dimensions) -> ObjectSpec:
    s = d("side", 0.057, 0.02)
    parts = [PartSpec("cube", [geo.rounded_box([s, s, s], 0.004, [0, 0, s / 2])],
                       (220, 40, 40), "cube")]
    grasps = {"g27": 0.25, "g13": 0.2, "g14": 0.15, "g7": 0.15, "g26": 0.1, "g9": 0.15}
    # A cube's three extents tie in Eq. 2, so its two Eq. 6 halves lie along whichever axis
    # a segmentation picks: only an even split is a well-defined preference.
    return ObjectSpec(
        parts, 0.10,
        _prefs(_EVEN_HALVES, _EVEN_HALVES, _EVEN_HALVES),
        {"top": grasps, "bottom": grasps},
    )


def _sponge(d: Dimensions) -> ObjectSpec:
    length = d("length", 0.11, 0.05)
    width = d("width", 0.07, 0.05)
    t_foam = d("foam_thickness", 0.033, 0.06)
    t_pad = d("pad_thickness", 0.012, 0.08)
    parts = [
        PartSpec("foam", [geo.rounded_box([width, length, t_foam], 0.004, [0, 0, t_foam / 2])],
                  (240, 210, 60), "box"),
        PartSpec("scour_pad", [geo.box([width, length, t_pad], [0, 0, t_foam + t_pad / 2])],
                  (50, 140, 60), "box"),
    ]
    ends = {"g9": 0.3, "g24": 0.2, "g8": 0.25, "g16": 0.25}
    return ObjectSpec(
        parts, 0.015,
        _prefs({"top": 0.1, "middle": 0.8, "bottom": 0.1},
               {"top": 0.075, "middle": 0.85, "bottom": 0.075},
               {"top": 0.15, "middle": 0.7, "bottom": 0.15}),
        {"middle": {"g6": 0.25, "g22": 0.2, "g30": 0.15, "g3": 0.15, "g27": 0.15, "g8": 0.1},
         "top": ends, "bottom": ends},
    )


def _spray_bottle(d: Dimensions) -> ObjectSpec:
    h_body = d("body_height", 0.16, 0.05)
    w = d("body_width", 0.09, 0.05)
    dep = d("body_depth", 0.055, 0.05)
    h_neck = d("neck_height", 0.025, 0.05)
    h_head = d("head_height", 0.05, 0.05)
    r_neck = 0.014 * (w / 0.09)
    z_head = h_body + h_neck
    parts = [
        PartSpec("body", [geo.rounded_box([dep, w, h_body], 0.012, [0, 0, h_body / 2])],
                  (90, 170, 220), "rounded_box"),
        PartSpec("neck", [geo.frustum(r_neck, r_neck, h_body - 0.002, z_head + 0.002)],
                  (250, 250, 250), "cylinder"),
        # Trigger head with the nozzle pointing forward (-x, towards the default camera).
        PartSpec("head", [geo.rounded_box([0.07, 0.032, h_head], 0.006,
                                           [-0.012, 0, z_head + h_head / 2])],
                  (250, 250, 250), "box"),
        PartSpec("trigger", [geo.rounded_box([0.012, 0.02, 0.045], 0.003,
                                              [-0.035, 0, z_head - 0.012])],
                  (230, 80, 40), "cuboid"),
    ]
    return ObjectSpec(
        parts, 0.45,
        _prefs({"top": 0.35, "middle": 0.60, "bottom": 0.05},
               {"top": 0.40, "middle": 0.55, "bottom": 0.05},
               {"top": 0.75, "middle": 0.22, "bottom": 0.03}),
        {"top": {"g17": 0.35, "g3": 0.2, "g4": 0.15, "g5": 0.1, "g2": 0.2},
         "middle": {"g3": 0.3, "g1": 0.3, "g4": 0.15, "g22": 0.1, "g6": 0.15},
         "bottom": {"g1": 0.4, "g3": 0.3, "g30": 0.3}},
    )


def _wiimote(d: Dimensions) -> ObjectSpec:
    length = d("length", 0.148, 0.02)
    width = d("width", 0.036, 0.03)
    thick = d("thickness", 0.031, 0.03)
    parts = [
        PartSpec("body", [geo.rounded_box([width, length, thick], 0.007, [0, 0, thick / 2])],
                  (245, 245, 245), "cuboid"),
        # D-pad and A button raised on the top face near the +y end.
        PartSpec("buttons", [geo.box([0.018, 0.03, 0.003],
                                      [0, 0.5 * length - 0.035, thick + 0.0012])],
                  (120, 120, 130), "box"),
    ]
    return ObjectSpec(
        parts, 0.11,
        _prefs({"top": 0.10, "middle": 0.60, "bottom": 0.30},
               {"top": 0.10, "middle": 0.55, "bottom": 0.35},
               {"top": 0.10, "middle": 0.40, "bottom": 0.50}),
        {"middle": {"g3": 0.3, "g6": 0.2, "g22": 0.15, "g27": 0.15, "g2": 0.2},
         "bottom": {"g3": 0.35, "g2": 0.3, "g17": 0.2, "g6": 0.15},
         "top": {"g9": 0.35, "g24": 0.2, "g8": 0.25, "g16": 0.2}},
    )


def _nunchuck(d: Dimensions) -> ObjectSpec:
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
        PartSpec("head", [head], (235, 235, 235), "ellipsoid"),
        PartSpec("grip", grip, (235, 235, 235), "cylinder"),
    ]
    return ObjectSpec(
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


def _wooden_cat(d: Dimensions) -> ObjectSpec:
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
        PartSpec("body", [_flat_based_ellipsoid(body_r, 0.8)], wood, "ellipsoid"),
        PartSpec("head", [geo.ellipsoid([head_r] * 3, [0.006, 0, z_head])] + ears, wood,
                 "sphere"),
        PartSpec("tail", geo.tube(tail_path, 0.005), dark, "cylinder"),
    ]
    return ObjectSpec(
        parts, 0.06,
        _prefs({"top": 0.35, "middle": 0.60, "bottom": 0.05},
               {"top": 0.45, "middle": 0.50, "bottom": 0.05},
               {"top": 0.25, "middle": 0.70, "bottom": 0.05}),
        {"middle": {"g13": 0.3, "g27": 0.3, "g11": 0.2, "g26": 0.2},
         "top": {"g14": 0.3, "g27": 0.3, "g9": 0.2, "g13": 0.2},
         "bottom": {"g13": 0.5, "g27": 0.5}},
    )


def _can(d: Dimensions) -> ObjectSpec:
    r = d("radius", 0.033, 0.03)
    h = d("height", 0.115, 0.03)
    lid_h = 0.006
    parts = [
        PartSpec("body", [geo.frustum(r, r, 0.0, h - lid_h)], (200, 30, 40), "cylinder"),
        PartSpec("lid", [geo.frustum(r, 0.88 * r, h - lid_h, h)], (200, 200, 205), "cylinder"),
    ]
    return ObjectSpec(
        parts, 0.35,
        _prefs({"top": 0.10, "middle": 0.85, "bottom": 0.05},
               {"top": 0.15, "middle": 0.80, "bottom": 0.05},
               {"top": 0.07, "middle": 0.90, "bottom": 0.03}),
        {"middle": {"g3": 0.35, "g1": 0.2, "g13": 0.15, "g27": 0.15, "g6": 0.15},
         "top": {"g12": 0.35, "g10": 0.25, "g13": 0.2, "g27": 0.2},
         "bottom": {"g1": 0.5, "g3": 0.5}},
    )


def _cereal_box(d: Dimensions) -> ObjectSpec:
    ext = [d("depth", 0.07, 0.05), d("width", 0.19, 0.05), d("height", 0.27, 0.05)]
    parts = [PartSpec("box", [geo.box(ext, [0, 0, ext[2] / 2])], (230, 180, 40), "box")]
    return ObjectSpec(
        parts, 0.5,
        _prefs({"top": 0.20, "middle": 0.75, "bottom": 0.05},
               {"top": 0.25, "middle": 0.70, "bottom": 0.05},
               {"top": 0.40, "middle": 0.55, "bottom": 0.05}),
        {"middle": {"g3": 0.2, "g22": 0.25, "g6": 0.2, "g30": 0.15, "g1": 0.2},
         "top": {"g22": 0.3, "g6": 0.3, "g8": 0.2, "g24": 0.2},
         "bottom": {"g1": 0.5, "g30": 0.5}},
    )


def _hammer(d: Dimensions) -> ObjectSpec:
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
        PartSpec("grip", [geo.rounded_box([hw, y1 - split, ht], 0.006,
                                           [0, 0.5 * (split + y1), zc])],
                  (30, 30, 30), "cuboid"),
        PartSpec("shaft", [geo.rounded_box([0.85 * hw, split - y0, 0.85 * ht], 0.005,
                                            [0, 0.5 * (y0 + split), zc])],
                  (170, 120, 70), "cuboid"),
        PartSpec("head", [geo.box([head_len, head_s, head_s], [-0.15 * head_len, y0, zc])],
                  (120, 120, 130), "cuboid", density_factor=12.0),
    ]
    return ObjectSpec(
        parts, 0.6,
        _prefs({"top": 0.55, "middle": 0.35, "bottom": 0.10},
               {"top": 0.50, "middle": 0.40, "bottom": 0.10},
               {"top": 0.60, "middle": 0.30, "bottom": 0.10}),
        {"top": {"g3": 0.3, "g1": 0.2, "g17": 0.2, "g5": 0.15, "g4": 0.15},
         "middle": {"g2": 0.3, "g3": 0.3, "g4": 0.2, "g16": 0.2},
         "bottom": {"g8": 0.3, "g14": 0.3, "g9": 0.2, "g3": 0.2}},
    )


def _tennis_ball(d: Dimensions) -> ObjectSpec:
    r = d("radius", 0.0335, 0.02)
    parts = [PartSpec("ball", [geo.ellipsoid([r, r, r], [0, 0, r])], (200, 230, 50), "sphere")]
    grasps = {"g11": 0.2, "g13": 0.25, "g27": 0.2, "g26": 0.15, "g28": 0.1, "g14": 0.1}
    return ObjectSpec(  # a ball's extents tie too (see the Rubik cube)
        parts, 0.058,
        _prefs(_EVEN_HALVES, _EVEN_HALVES, _EVEN_HALVES),
        {"top": grasps, "bottom": grasps},
    )


def _cup(d: Dimensions) -> ObjectSpec:
    r0, r1 = d("bottom_radius", 0.028, 0.05), d("top_radius", 0.04, 0.05)
    h = d("height", 0.10, 0.05)
    parts = [
        PartSpec("base", [geo.frustum(r0, r0 + 0.1 * (r1 - r0), 0.0, 0.1 * h)],
                  (60, 120, 200), "cylinder"),
        PartSpec("body", [geo.frustum(r0 + 0.1 * (r1 - r0), r1, 0.1 * h, h)],
                  (90, 150, 230), "cylinder"),
    ]
    return ObjectSpec(
        parts, 0.08,
        _prefs({"top": 0.25, "middle": 0.70, "bottom": 0.05},
               {"top": 0.30, "middle": 0.65, "bottom": 0.05},
               {"top": 0.15, "middle": 0.80, "bottom": 0.05}),
        {"middle": {"g3": 0.3, "g1": 0.2, "g13": 0.2, "g27": 0.15, "g6": 0.15},
         "top": {"g12": 0.3, "g13": 0.3, "g27": 0.2, "g10": 0.2},
         "bottom": {"g3": 0.4, "g12": 0.3, "g1": 0.3}},
    )


def _banana(d: Dimensions) -> ObjectSpec:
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
        PartSpec("tip", pieces[:2], yellow, "rounded_spinning_top"),
        PartSpec("body", pieces[2:6], yellow, "ellipsoid"),
        PartSpec("stem_end", pieces[6:] + stalk, brown, "cylinder"),
    ]
    return ObjectSpec(
        parts, 0.12,
        _prefs({"top": 0.15, "middle": 0.80, "bottom": 0.05},
               {"top": 0.20, "middle": 0.75, "bottom": 0.05},
               {"top": 0.35, "middle": 0.60, "bottom": 0.05}),
        {"middle": {"g3": 0.3, "g2": 0.2, "g27": 0.2, "g6": 0.15, "g4": 0.15},
         "top": {"g9": 0.35, "g24": 0.25, "g14": 0.2, "g2": 0.2},
         "bottom": {"g9": 0.4, "g14": 0.3, "g24": 0.3}},
    )


def _screwdriver(d: Dimensions) -> ObjectSpec:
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
        PartSpec("handle", [handle], (200, 40, 40), "cylinder"),
        PartSpec("shaft", [shaft], (180, 180, 190), "cylinder"),
        PartSpec("tip", [tip], (180, 180, 190), "box"),
    ]
    return ObjectSpec(
        parts, 0.10,
        _prefs({"top": 0.05, "middle": 0.20, "bottom": 0.75},
               {"top": 0.05, "middle": 0.15, "bottom": 0.80},
               {"top": 0.03, "middle": 0.12, "bottom": 0.85}),
        {"bottom": {"g3": 0.3, "g2": 0.25, "g21": 0.15, "g20": 0.1, "g5": 0.2},
         "middle": {"g20": 0.3, "g14": 0.3, "g9": 0.2, "g24": 0.2},
         "top": {"g24": 0.5, "g9": 0.5}},
    )


BUILDERS: dict[str, Callable[[Dimensions], ObjectSpec]] = {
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

OBJECTS: tuple[str, ...] = tuple(BUILDERS)

OBJECTS: tuple[str, ...] = tuple(BUILDERS)
