"""Simulated human grasp demonstrations: a documented generative model of how people grasp.

The model reproduces the shape of the core paper's human study (Section 4) so that the
learning code can be run, and checked, without a lab:

**Subjects.** ``subjects`` right-handed people (the paper's 10: 9 men, 1 woman, 22-33
years). Each has a hand size (the five-finger model of :mod:`synthesis.hand` scaled by
``N(1, 0.05)``, clipped to 0.88-1.12) and their own preferences: every preference table
below is, for that subject, a draw from a Dirichlet distribution centred on the table
(concentration :data:`SUBJECT_CONCENTRATION`). The Dirichlet mean is the table itself, so
pooled over subjects the trials follow the table exactly: the tables are the ground truth
learning must recover.

**Shape study** (core Section 4.5, Figs. 18-19). Each subject demonstrates grasps on the 13
primitive shapes (objects named by primitive id, ``models/<primitive>.obj`` superquadric
meshes): per subject and primitive 1 to 10 demonstrations, 510 for 10 subjects, each grasp
type drawn from the subject's ``P(G | Q)``, the shape picked up by its middle and lifted
(logged with task ``pick_lift``, :data:`SHAPE_STUDY_TASK`). The tables give cylinder, box,
cube, cuboid and sphere the most grasp types and make g27 quadpod, g13 precision sphere,
g1 large diameter, g3 medium wrap and g31 ring the most frequent grasps, as the paper
reports.

**Task study** (core Section 4.4, Figs. 16-17). Each subject performs pick_place, pick_lift
and pick_pour once per everyday object of :mod:`datasets.objects` per session: the region
held is drawn from ``P(region | task, object)`` (the object's ``part_preferences``), the grasp
type from ``P(G | task, object, region)``: the object's ``grasp_preferences`` for that region,
reweighted by grasp class for the task (:data:`TASK_CLASS_WEIGHT`: pouring favours power
grasps, placing precision ones).

**Questionnaire** (core Section 4.3, Figs. 12-13). Every subject answers all 78 pairs of
primitives. A Thurstone (case V) model: primitive q has a latent graspability
:data:`GRASPABILITY` ``s_q``; a subject perceives ``s_q + N(0, sigma_s)`` (fixed for that
subject) and each answer adds ``N(0, sigma_a)`` per shape, so that
``P(a chosen over b) = Phi((s_a - s_b) / sqrt(2 sigma_s^2 + 2 sigma_a^2))`` pooled over
subjects — the ground-truth pair table.

**Trials as tracker frames.** Each trial is sampled at ``rate`` Hz (a Polhemus Liberty runs
at 240 Hz with up to 8 sensors, 120 Hz with 16): reach (wrist on a minimum-jerk path from a
rest pose to a pre-grasp 6 cm back along the approach, fingers opening from the flat hand to
the grasp's pre-shape), closing (fingers along the hand model's closing synergy to
``grasp_posture(grasp, aperture)``, touching fingertips blending onto the surface), stable
grasp (tactile forces on, the object moving rigidly with the hand through the task's motion:
lift, transfer, tilt-and-pour, always put back down) and release (forces off, fingers back to
the pre-shape, wrist retreating). The hand frame is placed so that the hand model's grasp
centre sits on the chosen region's centre, the palm facing along the approach (side:
horizontal from the subject, who sits on −x, thumb up; top: downwards, fingers pointing
away from the subject). The fingers that touch (the grasp's active fingers; the thumb too,
resting against the object in the thumb-adducted palm grasps) are projected onto the
object's surface within the chosen region, so a learner that overlays the contacts on the
model finds the touched region. Tracker noise: ``N(0, 0.8 mm)`` per position coordinate and
``N(0, 0.15 deg)`` per angle (Polhemus Liberty static accuracy, 0.76 mm / 0.15 deg RMS);
tactile noise ``|N(0, 0.02 N)|``.

Outputs of :func:`generate_demonstrations` in ``out_dir``: ``logs/shape_study.parquet`` and
``logs/task_study.parquet`` (the DESIGN.md log columns, with ``grasp`` and ``region``),
``trials.csv`` (one row per trial: what was drawn, and ``log``, the log file that holds it,
relative to ``out_dir``), ``questionnaire.csv``, ``models/`` (the
everyday objects and the 13 primitives, each in its own frame: origin at the surface
centroid, upright, z up), ``ground_truth.json`` (the generating tables) and
``graspkb_demo_set.json`` (written first: the files of the set, what ``overwrite`` may
delete).
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation, Slerp
from scipy.stats import norm

from graspkb.datasets import _geometry as geo
from graspkb.datasets.objects import (
    OBJECTS,
    check_object_name,
    major_axis,
    make_object,
    region_bounds,
    region_labels,
)
from graspkb.kb import constants
from graspkb.kb.vocabulary import FINGERS, GRASP_IDS, PRIMITIVE_IDS, TASKS, grasp, primitive
from graspkb.synthesis.hand import HandModel, mean_squared_fingertip_distance

__all__ = [
    "GRASPABILITY",
    "SHAPE_GRASPS",
    "SHAPE_STUDY_DEMOS",
    "TASK_CLASS_WEIGHT",
    "DEMO_MANIFEST",
    "DemoSet",
    "demo_set_contents",
    "generate_demonstrations",
    "log_columns",
    "primitive_mesh",
]

logger = logging.getLogger(__name__)

# --------------------------------------------------------------------------- the tables

# P(G | Q) of the shape study (core Figs. 18-19): per primitive 1-10 grasp types.
SHAPE_GRASPS: dict[str, dict[str, float]] = {
    "cylinder": {"g3": 0.20, "g1": 0.18, "g27": 0.12, "g13": 0.10, "g2": 0.10, "g31": 0.08,
                 "g14": 0.07, "g4": 0.06, "g6": 0.05, "g12": 0.04},
    "box": {"g27": 0.18, "g6": 0.14, "g3": 0.12, "g1": 0.12, "g13": 0.10, "g22": 0.10,
            "g31": 0.08, "g7": 0.06, "g30": 0.05, "g9": 0.05},
    "cube": {"g27": 0.22, "g13": 0.18, "g1": 0.10, "g14": 0.10, "g7": 0.10, "g31": 0.10,
             "g26": 0.08, "g9": 0.07, "g3": 0.05},
    "cuboid": {"g27": 0.20, "g3": 0.16, "g13": 0.14, "g1": 0.12, "g31": 0.10, "g6": 0.10,
               "g2": 0.08, "g22": 0.05, "g14": 0.05},
    "sphere": {"g13": 0.30, "g11": 0.18, "g27": 0.15, "g26": 0.12, "g1": 0.10, "g28": 0.08,
               "g14": 0.04, "g31": 0.03},
    "rounded_box": {"g27": 0.25, "g13": 0.20, "g3": 0.20, "g1": 0.15, "g31": 0.10, "g6": 0.10},
    "ellipsoid": {"g13": 0.25, "g27": 0.20, "g11": 0.15, "g1": 0.15, "g3": 0.15, "g31": 0.10},
    "octahedron": {"g27": 0.35, "g13": 0.30, "g14": 0.20, "g31": 0.15},
    "rounded_spinning_top": {"g13": 0.35, "g27": 0.30, "g1": 0.20, "g31": 0.15},
    "squared_spinning_top": {"g27": 0.40, "g3": 0.30, "g1": 0.30},
    "star_spinning_top": {"g27": 0.60, "g14": 0.40},
    "spherical_arch": {"g31": 0.35, "g15": 0.35, "g27": 0.30},
    "butterfly": {"g27": 1.0},
}
# Demonstrations per primitive in the paper-sized study (10 subjects): 510 in all.
SHAPE_STUDY_DEMOS: dict[str, int] = {
    "cylinder": 62, "box": 56, "cube": 52, "cuboid": 48, "sphere": 46, "rounded_box": 40,
    "ellipsoid": 38, "octahedron": 30, "rounded_spinning_top": 30, "squared_spinning_top": 28,
    "star_spinning_top": 26, "spherical_arch": 28, "butterfly": 26,
}
PAPER_SUBJECTS = 10
# The subjects picked each shape up to show a grasp: the shape study's task label (logs
# need one; its region and grasp tables are those of the shape study, not the task study).
SHAPE_STUDY_TASK = "pick_lift"

# Sizes of the primitive shapes shown to the subjects: superquadric semi-axes (m).
PRIMITIVE_SCALES: dict[str, tuple[float, float, float]] = {
    # a3 (vertical) exceeds a1 and a2 by >= 10 % so Eq. 2 picks z without a tie; the
    # "alike" shapes stay alike (max / min <= 1.2).
    "box": (0.035, 0.025, 0.05), "cuboid": (0.025, 0.025, 0.05), "cube": (0.033, 0.033, 0.037),
    "rounded_box": (0.035, 0.028, 0.045), "cylinder": (0.03, 0.03, 0.06),
    "ellipsoid": (0.035, 0.028, 0.05), "sphere": (0.036, 0.036, 0.04),
    "octahedron": (0.04, 0.04, 0.046), "rounded_spinning_top": (0.04, 0.04, 0.046),
    "squared_spinning_top": (0.04, 0.04, 0.046), "star_spinning_top": (0.045, 0.045, 0.052),
    "spherical_arch": (0.04, 0.04, 0.046), "butterfly": (0.04, 0.04, 0.046),
}

# Latent graspability of each primitive (Thurstone scale; questionnaire of core Sec. 4.3):
# shapes that are "easier to grasp or could be grasped in more different ways" score higher.
GRASPABILITY: dict[str, float] = {
    "cylinder": 1.0, "box": 0.85, "cuboid": 0.8, "cube": 0.7, "sphere": 0.65,
    "rounded_box": 0.6, "ellipsoid": 0.55, "rounded_spinning_top": 0.2,
    "squared_spinning_top": 0.15, "octahedron": 0.1, "spherical_arch": 0.05,
    "star_spinning_top": -0.2, "butterfly": -0.3,
}
GRASPABILITY_SUBJECT_SIGMA = 0.15  # sigma_s: a subject's own view of the scale
GRASPABILITY_ANSWER_SIGMA = 0.2  # sigma_a: per-answer noise

# Grasp-class weights per task (multiplied into the region's grasp table, renormalised).
TASK_CLASS_WEIGHT: dict[str, dict[str, float]] = {
    "pick_place": {"power": 1.0, "intermediate": 1.0, "precision": 1.5},
    "pick_lift": {"power": 1.3, "intermediate": 1.0, "precision": 1.0},
    "pick_pour": {"power": 2.0, "intermediate": 1.0, "precision": 0.5},
}

SUBJECT_CONCENTRATION = 40.0  # Dirichlet concentration of a subject's tables
HAND_SCALE_SIGMA = 0.05
HAND_SCALE_RANGE = (0.88, 1.12)
TRACKER_POSITION_SIGMA = 0.0008  # m
TRACKER_ANGLE_SIGMA = math.radians(0.15)  # rad
TACTILE_NOISE_SIGMA = 0.02  # N
GRIP_FORCE = (3.0, 0.8)  # N: mean and sd of a touching fingertip's force in the hold
THUMB_REST_FORCE = 0.9  # N: an adducted thumb resting against the object (g15)
PREGRASP_BACKOFF = 0.06  # m along the approach
SURFACE_SAMPLES = 6000  # per model, for region centres, widths and projection fallback
CONTACT_MARGIN = 0.006  # m: contacts stay this far inside their region's slab (< 20 %)

# Phase durations (s) and task motions.
REACH_TIME = 0.8
CLOSE_TIME = 0.25
RELEASE_TIME = 0.3
HOLD_TIME = {"pick_place": 1.2, "pick_lift": 1.0, "pick_pour": 1.5}
FORCE_RAMP = 0.06  # s


def log_columns() -> list[str]:
    """The log columns of DESIGN.md, in order (``grasp`` and ``region`` last)."""
    cols = ["trial", "subject", "object", "task", "t"]
    for prefix in ("wrist", *FINGERS):
        cols += [f"{prefix}_{s}" for s in ("x", "y", "z", "roll", "pitch", "yaw")]
        if prefix != "wrist":
            cols.append(f"{prefix}_force")
    cols += [f"object_{s}" for s in ("x", "y", "z", "roll", "pitch", "yaw")]
    return cols + ["grasp", "region"]


def primitive_mesh(primitive_id: str) -> trimesh.Trimesh:
    """The shape shown to the subjects for a primitive: its prototype superquadric, centred."""
    p = primitive(primitive_id)
    return geo.superquadric_mesh(PRIMITIVE_SCALES[p.id], p.eps)


# --------------------------------------------------------------------------- geometry


@dataclass(frozen=True, eq=False)
class _Model:
    """A demonstration object in its model frame (origin at the surface centroid)."""

    name: str
    mesh: trimesh.Trimesh
    axis: int
    bounds: dict[str, tuple[float, float]]
    samples: NDArray[np.float64]
    labels: NDArray[np.str_]
    trees: dict[str, cKDTree]
    region_meshes: dict[str, trimesh.Trimesh]  # faces reaching into each region's slab
    lying: bool
    rest_height: float  # z of the model origin above the table


def _model(name: str, mesh: trimesh.Trimesh) -> _Model:
    centroid = np.asarray(mesh.centroid, dtype=float)
    mesh = mesh.copy()
    rest = float(centroid[2] - mesh.bounds[0, 2])
    mesh.apply_translation(-centroid)
    axis = major_axis(mesh.extents)
    bounds = region_bounds(float(mesh.bounds[0, axis]), float(mesh.bounds[1, axis]))
    samples, _ = trimesh.sample.sample_surface(mesh, SURFACE_SAMPLES, seed=0)
    labels = region_labels(samples[:, axis], bounds)
    trees = {}
    for r, slab in bounds.items():
        lo, hi = _inner_slab(slab)
        inner = samples[(samples[:, axis] >= lo) & (samples[:, axis] <= hi)]
        trees[r] = cKDTree(inner)
    ext = mesh.extents
    lying = bool(ext[2] < 0.5 * ext.max())
    tri_axis = mesh.triangles[:, :, axis]
    region_meshes = {}
    for r, (lo, hi) in bounds.items():
        faces = np.flatnonzero((tri_axis.max(1) >= lo) & (tri_axis.min(1) <= hi))
        region_meshes[r] = mesh.submesh([faces], append=True)
    return _Model(name, mesh, axis, bounds, samples, labels, trees, region_meshes, lying, rest)


def _inner_slab(bounds: tuple[float, float]) -> tuple[float, float]:
    """A region's slab less a margin at each end, so tracker noise keeps contacts inside."""
    lo, hi = bounds
    margin = min(CONTACT_MARGIN, 0.2 * (hi - lo))
    return lo + margin, hi - margin


def _project_to_region(model: _Model, points: NDArray[np.float64],
                       region: str) -> NDArray[np.float64]:
    """Closest surface points to ``points`` inside ``region`` (model frame, m)."""
    lo, hi = _inner_slab(model.bounds[region])
    q = points.copy()
    q[:, model.axis] = np.clip(q[:, model.axis], lo, hi)
    closest, _, _ = geo.closest_point(model.region_meshes[region], q)
    c = closest[:, model.axis]
    outside = (c < lo) | (c > hi)
    if outside.any():  # a cap or a corner pulled it out: nearest surface sample inside
        _, idx = model.trees[region].query(points[outside])
        closest[outside] = model.trees[region].data[idx]
    return closest


def _min_jerk(s: NDArray[np.float64]) -> NDArray[np.float64]:
    s = np.clip(s, 0.0, 1.0)
    return np.clip(s**3 * (10 - 15 * s + 6 * s**2), 0.0, 1.0)


def _pose(rotation: NDArray[np.float64], translation: NDArray[np.float64]) -> NDArray:
    out = np.zeros(rotation.shape[:-2] + (4, 4))
    out[..., :3, :3] = rotation
    out[..., :3, 3] = translation
    out[..., 3, 3] = 1.0
    return out


@dataclass(frozen=True)
class _Subject:
    id: str
    hand_scale: float
    hand: HandModel
    rng_seed: int


@dataclass(frozen=True)
class _Trial:
    trial: int
    subject: str
    object: str
    task: str
    grasp: str
    region: str
    approach: str
    aperture: float
    d_v: float  # Eq. 25 of the noise-free stable grasp, m^2


# --------------------------------------------------------------------------- one trial


def _approach_frame(model: _Model, region: str, approach: str, rng: np.random.Generator
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Hand rotation (object frame), the region centre and the width to grasp across."""
    pts = model.samples[model.labels == region]
    centre = pts.mean(0)
    phi = rng.normal(0.0, 0.35)  # the subject sits on -x and reaches along +x
    if approach == "side":
        a = np.array([np.cos(phi), np.sin(phi), 0.0])
        x_h = np.array([0.0, 0.0, 1.0])  # thumb up
        y_h = -a
        z_h = np.cross(x_h, y_h)
        width = float(np.ptp(pts @ a))
    else:
        a = np.array([0.0, 0.0, -1.0])
        if model.lying and model.axis != 2:  # fingers across the long axis
            long = np.eye(3)[model.axis]
            across = np.cross([0.0, 0.0, 1.0], long)
            across *= np.sign(across[0]) if abs(across[0]) > 1e-9 else 1.0
            z_h = across
        else:
            z_h = np.array([np.cos(phi), np.sin(phi), 0.0])
        y_h = -a
        x_h = np.cross(y_h, z_h)
        width = float(np.ptp(pts @ z_h))
    rotation = np.column_stack([x_h, y_h, z_h])
    roll = Rotation.from_rotvec(a * rng.normal(0.0, math.radians(8.0))).as_matrix()
    return roll @ rotation, centre, width


def _trial_frames(model: _Model, subject: _Subject, task: str, grasp_id: str,
                  region: str, approach: str, rate: float, rng: np.random.Generator,
                  cache: dict) -> tuple[dict[str, NDArray], float, float]:
    """Frames of one trial: poses (tracker frame) and forces; aperture; D_v."""
    hand = subject.hand
    rotation, centre, width = _approach_frame(model, region, approach, rng)
    lo_ap, hi_ap = hand.min_aperture(grasp_id), hand.max_aperture(grasp_id)
    aperture = float(np.clip(width, lo_ap + 1e-3, max(hi_ap - 1e-3, lo_ap + 1e-3)))
    key = (subject.id, grasp_id, round(aperture * 500))  # 2 mm bins
    if key not in cache:
        cache[key] = _finger_path(hand, grasp_id, aperture)
    g_centre, tips_grasp, knots_u, knot_tips = cache[key]
    object_T_hand = _pose(rotation, centre - rotation @ g_centre)

    touching = set(hand.active_fingers(grasp_id)) | {"thumb"}
    touch = np.array([f in touching for f in FINGERS])
    tips_obj = tips_grasp @ rotation.T + object_T_hand[:3, 3]
    contacts = tips_obj.copy()
    contacts[touch] = _project_to_region(model, tips_obj[touch], region)
    contacts_hand = (contacts - object_T_hand[:3, 3]) @ rotation  # back in the hand frame
    d_v = float(mean_squared_fingertip_distance(dict(zip(FINGERS, contacts_hand,
                                                         strict=True))))  # Eq. 25

    # Time line.
    speed = rng.uniform(0.85, 1.15)
    t_reach, t_close = REACH_TIME * speed, CLOSE_TIME * speed
    t_hold, t_release = HOLD_TIME[task] * rng.uniform(0.9, 1.1), RELEASE_TIME * speed
    t_end = t_reach + t_close + t_hold + t_release
    t = np.arange(0.0, t_end, 1.0 / rate)
    n = len(t)
    s_reach = _min_jerk(t / t_reach)
    s_close = _min_jerk((t - t_reach) / t_close)
    t_hold0 = t_reach + t_close
    s_hold = np.clip((t - t_hold0) / t_hold, 0.0, 1.0)
    s_rel = _min_jerk((t - t_hold0 - t_hold) / t_release)

    # Hand in the object frame (before the task motion): rest -> pre-grasp -> grasp -> back.
    a = -rotation[:, 1]  # approach direction: the palm normal
    pre = object_T_hand[:3, 3] - a * PREGRASP_BACKOFF
    rest = pre + np.array([-0.25, -0.1, 0.12])
    pos = (rest + (pre - rest) * s_reach[:, None]) + (object_T_hand[:3, 3] - pre) * \
        s_close[:, None] - (object_T_hand[:3, 3] - pre) * s_rel[:, None]
    start_rot = Rotation.from_matrix(rotation) * Rotation.from_rotvec([0.0, 0.0, 0.6])
    key_rots = Rotation.concatenate([start_rot, Rotation.from_matrix(rotation)])
    rot = Slerp([0.0, 1.0], key_rots)(s_reach).as_matrix()
    obj_T_hand_t = _pose(rot, pos)

    # Fingers: flat -> pre-shape (reach) -> grasp (close) -> pre-shape (release), a path
    # u in [0, 2] through joint space; forward kinematics at its knots, interpolated.
    u = s_reach + s_close - s_rel
    hand_T_tips = _interpolate_poses(knots_u, knot_tips, u)  # (n, 5, 4, 4)
    obj_T_tips = obj_T_hand_t[:, None] @ hand_T_tips
    # Touching fingertips blend onto their surface contacts while closing, stay there.
    blend = (s_close - s_rel)[:, None, None] * touch[None, :, None]
    correction = contacts - tips_obj  # (5, 3) object frame
    obj_T_tips[..., :3, 3] += blend * correction[None]

    # Task motion of the object (and the hand holding it), about the grasp point.
    tracker_T_obj0 = np.eye(4)
    yaw0 = rng.uniform(-0.3, 0.3)
    tracker_T_obj0[:3, :3] = Rotation.from_euler("z", yaw0).as_matrix()
    tracker_T_obj0[:3, 3] = [0.45 + rng.uniform(-0.03, 0.03), rng.uniform(-0.05, 0.05),
                             model.rest_height]
    motion = _task_motion(task, s_hold, tracker_T_obj0 @ np.append(centre, 1.0))
    tracker_T_obj = motion @ tracker_T_obj0
    tracker_T_hand = tracker_T_obj @ obj_T_hand_t
    tracker_T_tips = tracker_T_obj[:, None] @ obj_T_tips

    # Forces: on through the hold (ramping), off otherwise.
    ramp = np.clip((t - t_hold0 + FORCE_RAMP) / FORCE_RAMP, 0, 1) * \
        np.clip((t_hold0 + t_hold - t) / FORCE_RAMP, 0, 1)
    level = np.where(touch, np.clip(rng.normal(*GRIP_FORCE, size=5), 1.0, None), 0.0)
    if "thumb" not in hand.active_fingers(grasp_id):
        level[0] = THUMB_REST_FORCE
    # A slow 5 % tremor of the grip, and the sensors' noise floor everywhere.
    force = ramp[:, None] * level[None, :] * (1 + 0.05 * np.sin(7.0 * t)[:, None])
    force += np.abs(rng.normal(0.0, TACTILE_NOISE_SIGMA, size=force.shape))

    out = {"t": t}
    sensors = ("wrist", "object", *FINGERS)
    poses = np.concatenate([tracker_T_hand[:, None], tracker_T_obj[:, None], tracker_T_tips],
                           axis=1)  # (n, 7, 4, 4)
    xyz = poses[..., :3, 3] + rng.normal(0.0, TRACKER_POSITION_SIGMA, size=(n, 7, 3))
    ypr = _euler_zyx(poses[..., :3, :3]) + rng.normal(0.0, TRACKER_ANGLE_SIGMA, size=(n, 7, 3))
    for i, name in enumerate(sensors):
        out[f"{name}_x"], out[f"{name}_y"], out[f"{name}_z"] = xyz[:, i].T
        out[f"{name}_yaw"], out[f"{name}_pitch"], out[f"{name}_roll"] = ypr[:, i].T
    for i, f in enumerate(FINGERS):
        out[f"{f}_force"] = force[:, i]
    return out, aperture, d_v


FK_KNOTS = 16  # forward-kinematics samples per finger motion (pre-shaping, closing)


def _finger_path(hand, grasp_id: str, aperture: float):
    """Grasp centre, closed fingertips (5, 3) and FK knots of the finger path u in [0, 2].

    u in [0, 1] opens the flat hand into the pre-shape, u in [1, 2] closes it along the
    synergy into ``grasp_posture(grasp_id, aperture)``.
    """
    q_flat = hand.neutral_posture()
    q_pre = hand.pregrasp_posture(grasp_id)
    q_grasp = hand.grasp_posture(grasp_id, aperture)
    knots = np.linspace(0.0, 2.0, 2 * FK_KNOTS + 1)
    a, b = np.clip(knots, 0, 1), np.clip(knots - 1, 0, 1)
    q = q_flat + (q_pre - q_flat) * a[:, None] + (q_grasp - q_pre) * b[:, None]
    tips = hand.fingertip_poses(q)
    knot_tips = np.stack([tips[f] for f in FINGERS], axis=1)  # (k, 5, 4, 4)
    return (hand.grasp_centre(grasp_id, aperture), knot_tips[-1, :, :3, 3].copy(), knots,
            knot_tips)


def _interpolate_poses(knots: NDArray, poses: NDArray, u: NDArray) -> NDArray:
    """Piecewise-linear interpolation of poses (k, m, 4, 4) at u; rotations re-orthonormalised
    by scipy when they are converted (knots are a few degrees apart)."""
    i = np.clip(np.searchsorted(knots, u, side="right") - 1, 0, len(knots) - 2)
    w = ((u - knots[i]) / (knots[i + 1] - knots[i]))[:, None, None, None]
    return poses[i] * (1 - w) + poses[i + 1] * w


def _euler_zyx(rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    """(yaw, pitch, roll) of ``Rotation.from_euler("ZYX", [yaw, pitch, roll])`` (..., 3).

    Closed form of R = Rz(yaw) Ry(pitch) Rx(roll), vectorised; it tolerates the slightly
    non-orthonormal matrices of interpolated fingertip poses.
    """
    yaw = np.arctan2(rotation[..., 1, 0], rotation[..., 0, 0])
    pitch = -np.arcsin(np.clip(rotation[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(rotation[..., 2, 1], rotation[..., 2, 2])
    return np.stack([yaw, pitch, roll], axis=-1)


def _task_motion(task: str, s: NDArray[np.float64], pivot: NDArray) -> NDArray:
    """Rigid motions (n, 4, 4) of the held object in the tracker frame, s in [0, 1]."""
    n = len(s)
    bump = np.sin(np.pi * s)  # up and back down
    lift = np.zeros((n, 3))
    angle = np.zeros(n)
    if task == "pick_lift":
        lift[:, 2] = 0.15 * bump
    elif task == "pick_place":
        lift[:, 2] = 0.06 * bump
        lift[:, 1] = 0.2 * _min_jerk(s)
    elif task == "pick_pour":
        lift[:, 2] = 0.12 * bump
        angle = math.radians(100.0) * np.sin(np.pi * s) ** 2  # tilt about +x and back
    rot = Rotation.from_rotvec(np.column_stack([angle, np.zeros(n), np.zeros(n)])).as_matrix()
    p = pivot[:3]
    out = _pose(rot, p - rot @ p + lift)
    return out


# --------------------------------------------------------------------------- studies


def _subject_table(table: dict[str, float], rng: np.random.Generator) -> dict[str, float]:
    keys = list(table)
    p = np.array([table[k] for k in keys], dtype=float)
    p = p / p.sum()
    if len(keys) == 1:
        return {keys[0]: 1.0}
    draw = rng.dirichlet(SUBJECT_CONCENTRATION * p)
    return dict(zip(keys, draw, strict=True))


def _choice(table: dict[str, float], rng: np.random.Generator) -> str:
    keys = list(table)
    p = np.array([table[k] for k in keys], dtype=float)
    return keys[int(rng.choice(len(keys), p=p / p.sum()))]


def _shape_allocation(subjects: int, rng: np.random.Generator) -> dict[str, NDArray]:
    """Demonstrations per (primitive, subject): 1..10 each, paper totals scaled."""
    out = {}
    for prim, total10 in SHAPE_STUDY_DEMOS.items():
        total = int(round(total10 * subjects / PAPER_SUBJECTS))
        total = int(np.clip(total, subjects, 10 * subjects))
        counts = np.ones(subjects, dtype=int)
        for _ in range(total - subjects):
            open_ = np.flatnonzero(counts < 10)
            counts[rng.choice(open_)] += 1
        out[prim] = counts
    return out


def task_grasp_table(obj, task: str, region: str) -> dict[str, float]:
    """``P(G | task, object, region)``: the region's grasp table reweighted for the task."""
    weights = {g: p * TASK_CLASS_WEIGHT[task][grasp(g).grasp_class]
               for g, p in obj.grasp_preferences[region].items()}
    total = sum(weights.values())
    return {g: w / total for g, w in weights.items()}


def _pair_probability(a: str, b: str) -> float:
    scale = math.sqrt(2 * GRASPABILITY_SUBJECT_SIGMA**2 + 2 * GRASPABILITY_ANSWER_SIGMA**2)
    return float(norm.cdf((GRASPABILITY[a] - GRASPABILITY[b]) / scale))


@dataclass(frozen=True)
class DemoSet:
    """What :func:`generate_demonstrations` wrote.

    Attributes
    ----------
    out_dir, logs, questionnaire, models_dir, ground_truth, trials_csv : Path
    n_trials, n_frames : int
    seconds : float
    """

    out_dir: Path
    logs: tuple[Path, ...]
    questionnaire: Path
    models_dir: Path
    ground_truth: Path
    trials_csv: Path
    n_trials: int
    n_frames: int
    seconds: float


def _check_count(value: Any, what: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not \
            lo <= value <= hi:
        raise ValueError(f"{what} must be an integer in {lo}..{hi}, got {value!r}")
    return int(value)


# What generate_demonstrations writes into its folder. It first writes DEMO_MANIFEST, which
# marks the folder as its own and lists every file it is about to write; overwrite=True
# deletes only a folder holding that manifest and nothing but the files it lists
# (demo_set_contents), and of it only those files.
DEMO_MANIFEST = "graspkb_demo_set.json"
_MANIFEST_MARK = "demo-set"
_DEMO_FILES = ("questionnaire.csv", "trials.csv", "ground_truth.json")
_DEMO_LOGS = tuple(f"{study}.{ext}" for study in ("shape_study", "task_study")
                   for ext in ("parquet", "csv"))


def _is_demo_file(rel: str) -> bool:
    """Whether ``rel`` (a '/'-separated path inside a set) is a name the writer uses."""
    parts = rel.split("/")
    if len(parts) == 1:
        return parts[0] in _DEMO_FILES
    if len(parts) != 2 or parts[1] in ("", ".", ".."):
        return False
    if parts[0] == "logs":
        return parts[1] in _DEMO_LOGS
    return parts[0] == "models" and parts[1].endswith(".obj") and "\\" not in parts[1]


def _read_manifest(out: Path) -> list[str]:
    """The files :data:`DEMO_MANIFEST` lists, or a one-line error when it is not graspkb's."""
    path = out / DEMO_MANIFEST
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FileExistsError(f"{path} cannot be read ({exc}); nothing was deleted: choose a "
                              "new or empty folder") from None
    files = data.get("files") if isinstance(data, dict) else None
    if not (isinstance(data, dict) and data.get("graspkb") == _MANIFEST_MARK
            and isinstance(files, list) and all(isinstance(f, str) and _is_demo_file(f)
                                                for f in files)):
        raise FileExistsError(f"{path} is not a graspkb demonstration-set manifest; nothing "
                              "was deleted: choose a new or empty folder")
    return files


def demo_set_contents(out_dir: str | Path) -> list[Path]:
    """What replacing an existing folder by a new demonstration set deletes, or a one-line
    error when the folder is not a set :func:`generate_demonstrations` wrote.

    A set is a folder holding :data:`DEMO_MANIFEST` (``"graspkb": "demo-set"`` and the
    files the writer was about to write, each one of ``questionnaire.csv``, ``trials.csv``,
    ``ground_truth.json``, ``logs/`` ``shape_study`` or ``task_study`` ``.parquet`` or
    ``.csv``, ``models/*.obj``) and nothing but those files (some may be missing: an
    interrupted run) and its ``logs`` and ``models`` folders. Names alone prove nothing (a
    folder of one's own ``models/cup.obj`` and ``questionnaire.csv``), so a folder without
    the manifest is refused, sets written before it existed too (delete those by hand).
    Symbolic links count as foreign: replacing a set never deletes anything outside it.

    Parameters
    ----------
    out_dir : path
        An existing folder.

    Returns
    -------
    list of Path
        In deletion order: the listed files present, the manifest, then the ``logs`` and
        ``models`` folders present; empty for an empty folder.

    Raises
    ------
    NotADirectoryError
        ``out_dir`` is a file.
    FileExistsError
        It has no (valid) manifest, or holds something the manifest does not list (named).
    """
    out = Path(out_dir)
    if not out.is_dir():
        raise NotADirectoryError(f"{out} exists and is not a folder; give a folder name")
    entries = sorted(out.iterdir())
    if not entries:
        return []
    manifest = out / DEMO_MANIFEST
    listed = set(_read_manifest(out)) if manifest.is_file() and not manifest.is_symlink() \
        else None
    foreign, files = [], []
    for entry in entries:
        if entry.name == DEMO_MANIFEST and listed is not None:
            continue
        if entry.name in ("logs", "models") and entry.is_dir() and not entry.is_symlink():
            for p in sorted(entry.iterdir()):
                rel = f"{entry.name}/{p.name}"
                if p.is_symlink() or not p.is_file() or listed is None or rel not in listed:
                    foreign.append(rel + ("/" if p.is_dir() else ""))
                else:
                    files.append(p)
        elif not entry.is_symlink() and entry.is_file() and listed is not None and \
                entry.name in listed:
            files.append(entry)
        else:
            foreign.append(entry.name + ("/" if entry.is_dir() else ""))
    if listed is None:
        shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more"
                                          if len(foreign) > 3 else "")
        if not foreign:  # only empty logs/ or models/ folders
            empty = [f"{d}/" for d in ("logs", "models") if (out / d).is_dir()]
            shown = (f"an empty {empty[0]} folder" if len(empty) == 1
                     else f"empty {' and '.join(empty)} folders")
        raise FileExistsError(f"{out} is not a demonstration set written by graspkb datasets "
                              f"demos (it holds {shown}, and no {DEMO_MANIFEST}); nothing was "
                              "deleted: choose a new or empty folder (a set written before "
                              f"graspkb wrote {DEMO_MANIFEST}: delete it by hand)")
    if foreign:
        shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more"
                                          if len(foreign) > 3 else "")
        raise FileExistsError(f"{out} is not a demonstration set written by graspkb datasets "
                              f"demos (it holds {shown}, which its {DEMO_MANIFEST} does not "
                              "list); nothing was deleted: choose a new or empty folder")
    folders = [out / d for d in ("logs", "models") if (out / d).is_dir()]
    return [*files, manifest, *folders]


def _remove_demo_set(entries: Sequence[Path]) -> None:
    """Delete what :func:`demo_set_contents` listed: the files (the manifest last, so that an
    interrupted deletion can be retried), then the emptied folders (``rmdir`` deletes no
    folder that still holds anything)."""
    for entry in entries:
        if entry.is_dir():
            entry.rmdir()
        else:
            entry.unlink()


def generate_demonstrations(
    out_dir: str | Path,
    subjects: int = PAPER_SUBJECTS,
    trials: int | None = None,
    seed: int = 0,
    overwrite: bool = False,
    *,
    objects: Sequence[str] | None = None,
    primitives: Sequence[str] | None = None,
    rate: float = 120.0,
    log_format: str = "parquet",
) -> DemoSet:
    """Draw a demonstration data set (module docstring) into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Created; an existing folder is refused unless ``overwrite``, and then replaced
        only if it holds nothing but a demonstration set that this function wrote (its
        :data:`DEMO_MANIFEST` lists the files; :func:`demo_set_contents`).
    subjects : int
        Number of subjects (1-100).
    trials : int, optional
        Sessions per subject (1-50): each session is one shape study (51 demonstrations
        per subject on average, 1-10 per primitive) and one trial per everyday object and
        task. None = 1, the paper's study: 510 shape demonstrations for 10 subjects.
    seed : int
        Everything is deterministic given the seed.
    overwrite : bool
    objects : sequence of str, optional
        Everyday objects of the task study (default all of :data:`datasets.OBJECTS`; an
        empty sequence skips the task study).
    primitives : sequence of str, optional
        Primitive shapes of the shape study (default all 13; empty skips the study).
    rate : float
        Tracker frame rate, Hz (120-240).
    log_format : {"parquet", "csv"}

    Returns
    -------
    DemoSet
    """
    import pandas as pd

    start = time.perf_counter()
    subjects = _check_count(subjects, "subjects", 1, 100)
    sessions = 1 if trials is None else _check_count(trials, "trials", 1, 50)
    seed = _check_count(seed, "seed", 0, 2**32 - 1)
    if not 60.0 <= float(rate) <= 1000.0:
        raise ValueError(f"rate must be a tracker frame rate in 60..1000 Hz, got {rate!r}")
    if log_format not in ("parquet", "csv"):
        raise ValueError(f"log_format must be 'parquet' or 'csv', got {log_format!r}")
    names = list(OBJECTS) if objects is None else [check_object_name(o) for o in objects]
    shapes = list(PRIMITIVE_IDS) if primitives is None else [primitive(q).id for q in primitives]
    out = Path(out_dir)
    if out.exists():
        entries = demo_set_contents(out)  # refuses a file, or a folder not a set of ours
        if not overwrite:
            raise FileExistsError(f"output folder {out} exists; pass --overwrite "
                                  "(overwrite=True) to replace it")
        _remove_demo_set(entries)
    out.mkdir(parents=True, exist_ok=True)
    # The manifest first: every file this run may write, so that an interrupted run's folder
    # is still recognised (and replaced) as a set.
    planned = [f"models/{name}.obj" for name in [*names, *shapes]]
    planned += [f"logs/{study}.{log_format}" for study, todo in
                (("shape_study", shapes), ("task_study", names)) if todo]
    planned += list(_DEMO_FILES)
    # written whole or not at all (a run killed mid-write leaves no truncated manifest)
    partial = out / (DEMO_MANIFEST + ".part")
    partial.write_text(json.dumps(
        {"graspkb": _MANIFEST_MARK, "version": 1, "files": planned}, indent=1))
    os.replace(partial, out / DEMO_MANIFEST)
    (out / "logs").mkdir()
    (out / "models").mkdir()

    rng = np.random.default_rng(seed)
    # Models (written in their own frame) and the everyday objects' tables.
    everyday = {name: make_object(name) for name in names}
    models: dict[str, _Model] = {}
    for name, obj in everyday.items():
        obj.to_obj(out / "models" / f"{name}.obj", centered=True)
        models[name] = _model(name, obj.mesh)
    for pid in shapes:
        mesh = primitive_mesh(pid)
        mesh.export(out / "models" / f"{pid}.obj", file_type="obj", include_normals=False)
        lifted = mesh.copy()
        lifted.apply_translation([0.0, 0.0, -mesh.bounds[0, 2]])
        models[pid] = _model(pid, lifted)

    people = []
    for i in range(subjects):
        scale = float(np.clip(rng.normal(1.0, HAND_SCALE_SIGMA), *HAND_SCALE_RANGE))
        people.append(_Subject(f"s{i + 1:02d}", scale, HandModel("right", scale),
                               int(rng.integers(2**31))))

    rows: dict[str, list[dict[str, NDArray]]] = {"shape_study": [], "task_study": []}
    meta: dict[str, list[_Trial]] = {"shape_study": [], "task_study": []}
    answers = []
    trial_id = 0
    allocations = [_shape_allocation(subjects, rng) for _ in range(sessions)]
    for k, person in enumerate(people):
        prng = np.random.default_rng(person.rng_seed)
        cache: dict = {}
        # The subject's own tables.
        shape_tables = {q: _subject_table(t, prng) for q, t in SHAPE_GRASPS.items()}
        region_tables = {(o, t): _subject_table(dict(everyday[o].part_preferences[t]), prng)
                         for o in names for t in TASKS}
        grasp_tables = {(o, t, r): _subject_table(task_grasp_table(everyday[o], t, r), prng)
                        for o in names for t in TASKS for r in everyday[o].regions}
        # The questionnaire draws from its own stream: the same answers whatever the trials.
        qrng = np.random.default_rng([person.rng_seed, 1])
        perceived = {q: s + qrng.normal(0.0, GRASPABILITY_SUBJECT_SIGMA)
                     for q, s in GRASPABILITY.items()}
        for a, b in combinations(PRIMITIVE_IDS, 2):  # 78 pairs, each once
            ua = perceived[a] + qrng.normal(0.0, GRASPABILITY_ANSWER_SIGMA)
            ub = perceived[b] + qrng.normal(0.0, GRASPABILITY_ANSWER_SIGMA)
            first, second = (a, b) if qrng.random() < 0.5 else (b, a)  # shown in random order
            answers.append((person.id, first, second, a if ua >= ub else b))
        for alloc in allocations:
            plan = [(q, SHAPE_STUDY_TASK) for q in shapes for _ in range(alloc[q][k])]
            plan += [(o, t) for o in names for t in TASKS]
            for obj_name, task in plan:
                model = models[obj_name]
                if obj_name in SHAPE_GRASPS:
                    g = _choice(shape_tables[obj_name], prng)
                    region = "middle" if "middle" in model.bounds else next(iter(model.bounds))
                    top_p = 0.3
                    study = "shape_study"
                else:
                    region = _choice(region_tables[(obj_name, task)], prng)
                    g = _choice(grasp_tables[(obj_name, task, region)], prng)
                    top_p = 0.85 if model.lying else (0.5 if region == "top" and
                                                      model.axis == 2 else 0.15)
                    study = "task_study"
                approach = "top" if prng.random() < top_p else "side"
                frames, aperture, d_v = _trial_frames(model, person, task, g, region, approach,
                                                      float(rate), prng, cache)
                frames["trial"] = np.full(len(frames["t"]), trial_id)
                rows[study].append(frames)
                meta[study].append(_Trial(trial_id, person.id, obj_name, task, g, region,
                                          approach, aperture, d_v))
                trial_id += 1

    logs = []
    n_frames = 0
    for study in ("shape_study", "task_study"):
        if not rows[study]:
            continue
        frame = _frames_table(rows[study], meta[study])
        n_frames += len(frame)
        path = out / "logs" / f"{study}.{log_format}"
        if log_format == "parquet":
            # Dictionary-encode the label columns only: pyarrow's attempt on the noisy
            # float columns (all values distinct) takes 85 % of the write time for nothing.
            frame.to_parquet(path, index=False, use_dictionary=list(_LABEL_COLUMNS))
        else:
            frame.to_csv(path, index=False, float_format="%.6g")
        logs.append(path)
    questionnaire = out / "questionnaire.csv"
    pd.DataFrame(answers, columns=["subject", "primitive_a", "primitive_b", "choice"]).to_csv(
        questionnaire, index=False)
    # Each trial with the log file that holds it (graspkb replay LOG --trial ID).
    trial_rows = [{"trial": t.trial, "log": f"logs/{study}.{log_format}",
                   **{k: v for k, v in asdict(t).items() if k != "trial"}}
                  for study, trials in meta.items() for t in trials]
    trials_csv = out / "trials.csv"
    pd.DataFrame(trial_rows).to_csv(trials_csv, index=False)
    truth = _ground_truth(everyday, names, people, meta, seed, sessions, rate)
    gt_path = out / "ground_truth.json"
    gt_path.write_text(json.dumps(truth, indent=1, sort_keys=False))
    seconds = time.perf_counter() - start
    logger.info("generated %d trials (%d frames) in %.1f s", len(trial_rows), n_frames, seconds)
    return DemoSet(out, tuple(logs), questionnaire, out / "models", gt_path, trials_csv,
                   len(trial_rows), n_frames, seconds)


_LABEL_COLUMNS = ("subject", "object", "task", "grasp", "region")


def _frames_table(rows: list[dict[str, NDArray]], meta: list[_Trial]):
    import pandas as pd

    lengths = [len(r["t"]) for r in rows]
    data: dict[str, Any] = {}
    cols = log_columns()
    for c in cols:
        if c in _LABEL_COLUMNS:
            values = [getattr(m, c) for m in meta]
            data[c] = np.repeat(np.array(values, dtype=object), lengths)
        else:
            data[c] = np.concatenate([r[c] for r in rows])
    frame = pd.DataFrame(data, columns=cols)
    frame["trial"] = frame["trial"].astype(np.int64)
    for c in _LABEL_COLUMNS:
        frame[c] = frame[c].astype("string")
    return frame


def _ground_truth(everyday, names, people, meta, seed, sessions, rate) -> dict[str, Any]:
    shape_counts: dict[str, int] = {}
    for t in meta["shape_study"]:
        shape_counts[t.object] = shape_counts.get(t.object, 0) + 1
    psi: dict[str, list[float]] = {}
    for study in meta.values():
        for t in study:
            psi.setdefault(t.grasp, []).append(t.d_v)
    # Over the task study: the shape study's pick_lift trials follow P(G | Q) instead.
    n_obj = len(names)
    grasp_given_task = {}
    for task in TASKS:
        acc: dict[str, float] = {}
        for o in names:
            obj = everyday[o]
            for r, pr in obj.part_preferences[task].items():
                for g, pg in task_grasp_table(obj, task, r).items():
                    acc[g] = acc.get(g, 0.0) + pr * pg / n_obj
        grasp_given_task[task] = dict(sorted(acc.items(), key=lambda kv: -kv[1]))
    # What a learner counting every logged trial by its task recovers: the task study's
    # P(G | T) mixed, for SHAPE_STUDY_TASK, with the shape study's P(G | Q) by trial counts.
    n_task = {t: sum(1 for m in meta["task_study"] if m.task == t) for t in TASKS}
    logged = {}
    for task in TASKS:
        acc = {g: p * n_task[task] for g, p in grasp_given_task[task].items()}
        if task == SHAPE_STUDY_TASK:
            for q, n in shape_counts.items():
                for g, p in SHAPE_GRASPS[q].items():
                    acc[g] = acc.get(g, 0.0) + n * p
        total = sum(acc.values())
        if total > 0:
            logged[task] = dict(sorted(((g, v / total) for g, v in acc.items()),
                                       key=lambda kv: -kv[1]))
    return {
        "graspkb": "demonstration-ground-truth",
        "version": 1,
        "generator": {"seed": seed, "subjects": len(people), "sessions": sessions,
                      "rate_hz": rate, "subject_concentration": SUBJECT_CONCENTRATION,
                      "tracker_position_sigma_m": TRACKER_POSITION_SIGMA,
                      "tracker_angle_sigma_rad": TRACKER_ANGLE_SIGMA},
        "subjects": [{"id": p.id, "hand_scale": round(p.hand_scale, 4)} for p in people],
        "grasp_given_primitive": {q: dict(t) for q, t in SHAPE_GRASPS.items()},
        "shape_study_demonstrations": shape_counts,
        "graspability": dict(GRASPABILITY),
        "pair_preference": [{"a": a, "b": b, "p_a": round(_pair_probability(a, b), 6)}
                            for a, b in combinations(PRIMITIVE_IDS, 2)],
        "region_given_task_object": {
            t: {o: dict(everyday[o].part_preferences[t]) for o in names} for t in TASKS},
        "grasp_given_task_object_region": {
            t: {o: {r: task_grasp_table(everyday[o], t, r) for r in everyday[o].regions}
                for o in names} for t in TASKS},
        "grasp_given_task": grasp_given_task,
        "grasp_given_task_logged": logged,
        "psi": {g: float(np.mean(v)) for g, v in sorted(psi.items(),
                                                        key=lambda kv: GRASP_IDS.index(kv[0]))},
        "object_parts": {o: {p.name: p.region for p in everyday[o].parts} for o in names},
        "object_regions": {o: list(everyday[o].regions) for o in names},
        "constants": {"segment_three_parts_min_length": constants.SEGMENT_THREE_PARTS_MIN_LENGTH,
                      "segment_two_parts_min_length": constants.SEGMENT_TWO_PARTS_MIN_LENGTH},
    }
