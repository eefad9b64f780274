"""One simulated demonstration trial: tracker frames and tactile forces of a grasp.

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

The random draws of a trial follow one fixed order (approach, timing, placement on the
table, grip forces, tactile noise, tracker noise), so a seed gives the same trial.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation, Slerp

from graspkb.datasets import _geometry as geo
from graspkb.datasets.regions import major_axis, region_bounds, region_labels
from graspkb.kb.vocabulary import FINGERS
from graspkb.synthesis.hand import HandModel, mean_squared_fingertip_distance

__all__ = [
    "DemoModel",
    "Draw",
    "Subject",
    "TRACKER_ANGLE_SIGMA",
    "TRACKER_POSITION_SIGMA",
    "demo_model",
    "simulate_trial",
]

TRACKER_POSITION_SIGMA = 0.0008  # m
TRACKER_ANGLE_SIGMA = math.radians(0.15)  # rad
TACTILE_NOISE_SIGMA = 0.02  # N
GRIP_FORCE = (3.0, 0.8)  # N: mean and sd of a touching fingertip's force in the hold
THUMB_REST_FORCE = 0.9  # N: an adducted thumb resting against the object (g15)
PREGRASP_BACKOFF = 0.06  # m along the approach
SURFACE_SAMPLES = 6000  # per model, for region centres, widths and projection fallback
CONTACT_MARGIN = 0.006  # m: contacts stay this far inside their region's slab (< 20 %)
FK_KNOTS = 16  # forward-kinematics samples per finger motion (pre-shaping, closing)

# Phase durations (s) and task motions.
REACH_TIME = 0.8
CLOSE_TIME = 0.25
RELEASE_TIME = 0.3
HOLD_TIME = {"pick_place": 1.2, "pick_lift": 1.0, "pick_pour": 1.5}
FORCE_RAMP = 0.06  # s


# --------------------------------------------------------------------------- the object


@dataclass(frozen=True, eq=False)
class DemoModel:
    """A demonstration object in its model frame (origin at the surface centroid).

    Attributes
    ----------
    name : str
    mesh : trimesh.Trimesh
        Model frame, m.
    axis : int
        Major axis (Eq. 2).
    bounds : dict of str to tuple of float
        Eq. 6 region slabs along ``axis``, m.
    samples : ndarray, shape (SURFACE_SAMPLES, 3)
        Surface samples, m; ``labels`` their regions.
    labels : ndarray of str, shape (SURFACE_SAMPLES,)
    trees : dict of str to cKDTree
        Per region, the samples inside its inner slab (projection fallback).
    region_meshes : dict of str to trimesh.Trimesh
        Per region, the faces reaching into its slab.
    lying : bool
        Lower than half its longest extent: lies on the table.
    rest_height : float
        z of the model origin above the table, m.
    """

    name: str
    mesh: trimesh.Trimesh
    axis: int
    bounds: dict[str, tuple[float, float]]
    samples: NDArray[np.float64]
    labels: NDArray[np.str_]
    trees: dict[str, cKDTree]
    region_meshes: dict[str, trimesh.Trimesh]
    lying: bool
    rest_height: float


def demo_model(name: str, mesh: trimesh.Trimesh) -> DemoModel:
    """The demonstration model of a mesh resting on the table (z = 0).

    Parameters
    ----------
    name : str
    mesh : trimesh.Trimesh
        Resting on z = 0, m; copied, then moved so its surface centroid is the origin.

    Returns
    -------
    DemoModel
    """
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
    return DemoModel(name, mesh, axis, bounds, samples, labels, trees, region_meshes, lying,
                     rest)


def _inner_slab(bounds: tuple[float, float]) -> tuple[float, float]:
    """A region's slab less a margin at each end, so tracker noise keeps contacts inside."""
    lo, hi = bounds
    margin = min(CONTACT_MARGIN, 0.2 * (hi - lo))
    return lo + margin, hi - margin


def _project_to_region(model: DemoModel, points: NDArray[np.float64],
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


# --------------------------------------------------------------------------- motion helpers


def min_jerk(s: NDArray[np.float64]) -> NDArray[np.float64]:
    """Minimum-jerk profile 10 s³ − 15 s⁴ + 6 s⁵ of a phase fraction s, clipped to [0, 1].

    Parameters
    ----------
    s : ndarray, shape (n,)
        Fraction of the phase elapsed (any value; clipped).

    Returns
    -------
    ndarray, shape (n,)
        Fraction of the motion done, in [0, 1].
    """
    s = np.clip(s, 0.0, 1.0)
    return np.clip(s**3 * (10 - 15 * s + 6 * s**2), 0.0, 1.0)


def _pose(rotation: NDArray[np.float64], translation: NDArray[np.float64]) -> NDArray:
    out = np.zeros(rotation.shape[:-2] + (4, 4))
    out[..., :3, :3] = rotation
    out[..., :3, 3] = translation
    out[..., 3, 3] = 1.0
    return out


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
        lift[:, 1] = 0.2 * min_jerk(s)
    elif task == "pick_pour":
        lift[:, 2] = 0.12 * bump
        angle = math.radians(100.0) * np.sin(np.pi * s) ** 2  # tilt about +x and back
    rot = Rotation.from_rotvec(np.column_stack([angle, np.zeros(n), np.zeros(n)])).as_matrix()
    p = pivot[:3]
    return _pose(rot, p - rot @ p + lift)


# --------------------------------------------------------------------------- one trial


@dataclass(frozen=True)
class Subject:
    """A simulated subject.

    Attributes
    ----------
    id : str
        ``"s01"`` …
    hand_scale : float
        Size of their hand relative to the Shadow hand.
    hand : HandModel
        Their (right) hand.
    rng_seed : int
        Seed of their own random stream.
    """

    id: str
    hand_scale: float
    hand: HandModel
    rng_seed: int


class Draw(NamedTuple):
    """What was drawn for a trial: the task, grasp type, region held and approach.

    Attributes
    ----------
    task : str
        ``pick_place``, ``pick_lift`` or ``pick_pour``.
    grasp : str
        Grasp type, ``"g1"`` … ``"g33"``.
    region : str
        Region of the object held (Eq. 6).
    approach : {"top", "side"}
    """

    task: str
    grasp: str
    region: str
    approach: str


@dataclass(frozen=True)
class _Grip:
    """The stable grasp of a trial, object frame (m): where the hand and fingertips are."""

    rotation: NDArray[np.float64]  # (3, 3) object_R_hand
    centre: NDArray[np.float64]  # (3,) the region centre
    object_T_hand: NDArray[np.float64]  # (4, 4)
    touch: NDArray[np.bool_]  # (5,) FINGERS that touch the object
    tips: NDArray[np.float64]  # (5, 3) fingertips of the closed posture
    contacts: NDArray[np.float64]  # (5, 3) the touching ones projected onto the region
    knots: NDArray[np.float64]  # (k,) finger-path parameter u of the FK knots
    knot_tips: NDArray[np.float64]  # (k, 5, 4, 4) hand_T_fingertip at the knots


@dataclass(frozen=True)
class _Timeline:
    """Frame times (s) and the phase fractions of reach, closing, hold and release."""

    t: NDArray[np.float64]
    s_reach: NDArray[np.float64]
    s_close: NDArray[np.float64]
    s_hold: NDArray[np.float64]
    s_rel: NDArray[np.float64]
    t_hold0: float  # start of the hold, s
    t_hold: float  # its duration, s


def _approach_frame(model: DemoModel, region: str, approach: str, rng: np.random.Generator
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


def _finger_path(hand: HandModel, grasp_id: str, aperture: float):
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


def _grip(model: DemoModel, subject: Subject, grasp_id: str, region: str, approach: str,
          rng: np.random.Generator, cache: dict) -> tuple[_Grip, float, float]:
    """The stable grasp (hand placed on the region centre), its aperture (m) and D_v (m²)."""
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
    grip = _Grip(rotation, centre, object_T_hand, touch, tips_obj, contacts, knots_u,
                 knot_tips)
    return grip, aperture, d_v


def _timeline(task: str, rate: float, rng: np.random.Generator) -> _Timeline:
    """The trial's frame times and phases; the subject's speed varies ±15 %, the hold ±10 %."""
    speed = rng.uniform(0.85, 1.15)
    t_reach, t_close = REACH_TIME * speed, CLOSE_TIME * speed
    t_hold, t_release = HOLD_TIME[task] * rng.uniform(0.9, 1.1), RELEASE_TIME * speed
    t_end = t_reach + t_close + t_hold + t_release
    t = np.arange(0.0, t_end, 1.0 / rate)
    s_reach = min_jerk(t / t_reach)
    s_close = min_jerk((t - t_reach) / t_close)
    t_hold0 = t_reach + t_close
    s_hold = np.clip((t - t_hold0) / t_hold, 0.0, 1.0)
    s_rel = min_jerk((t - t_hold0 - t_hold) / t_release)
    return _Timeline(t, s_reach, s_close, s_hold, s_rel, t_hold0, t_hold)


def _hand_in_object(grip: _Grip, tl: _Timeline) -> tuple[NDArray, NDArray]:
    """Hand poses (n, 4, 4) and fingertip poses (n, 5, 4, 4) in the object frame, before the
    task motion: rest -> pre-grasp -> grasp -> back, the fingers flat -> pre-shape (reach) ->
    grasp (close) -> pre-shape (release)."""
    rotation, grasp_position = grip.rotation, grip.object_T_hand[:3, 3]
    a = -rotation[:, 1]  # approach direction: the palm normal
    pre = grasp_position - a * PREGRASP_BACKOFF
    rest = pre + np.array([-0.25, -0.1, 0.12])
    pos = (rest + (pre - rest) * tl.s_reach[:, None]) + (grasp_position - pre) * \
        tl.s_close[:, None] - (grasp_position - pre) * tl.s_rel[:, None]
    start_rot = Rotation.from_matrix(rotation) * Rotation.from_rotvec([0.0, 0.0, 0.6])
    key_rots = Rotation.concatenate([start_rot, Rotation.from_matrix(rotation)])
    rot = Slerp([0.0, 1.0], key_rots)(tl.s_reach).as_matrix()
    obj_T_hand_t = _pose(rot, pos)
    # The fingers follow a path u in [0, 2] through joint space; forward kinematics at its
    # knots, interpolated.
    u = tl.s_reach + tl.s_close - tl.s_rel
    hand_T_tips = _interpolate_poses(grip.knots, grip.knot_tips, u)  # (n, 5, 4, 4)
    obj_T_tips = obj_T_hand_t[:, None] @ hand_T_tips
    # Touching fingertips blend onto their surface contacts while closing, stay there.
    blend = (tl.s_close - tl.s_rel)[:, None, None] * grip.touch[None, :, None]
    correction = grip.contacts - grip.tips  # (5, 3) object frame
    obj_T_tips[..., :3, 3] += blend * correction[None]
    return obj_T_hand_t, obj_T_tips


def _forces(grip: _Grip, tl: _Timeline, thumb_active: bool, rng: np.random.Generator
            ) -> NDArray[np.float64]:
    """Fingertip forces (n, 5), N: on through the hold (ramping), off otherwise."""
    t = tl.t
    ramp = np.clip((t - tl.t_hold0 + FORCE_RAMP) / FORCE_RAMP, 0, 1) * \
        np.clip((tl.t_hold0 + tl.t_hold - t) / FORCE_RAMP, 0, 1)
    level = np.where(grip.touch, np.clip(rng.normal(*GRIP_FORCE, size=5), 1.0, None), 0.0)
    if not thumb_active:
        level[0] = THUMB_REST_FORCE
    # A slow 5 % tremor of the grip, and the sensors' noise floor everywhere.
    force = ramp[:, None] * level[None, :] * (1 + 0.05 * np.sin(7.0 * t)[:, None])
    force += np.abs(rng.normal(0.0, TACTILE_NOISE_SIGMA, size=force.shape))
    return force


def _tracker_columns(poses: NDArray, force: NDArray, rng: np.random.Generator
                     ) -> dict[str, NDArray]:
    """Log columns of the sensors' poses (n, 7, 4, 4: wrist, object, fingers) with tracker
    noise, and of the fingertip forces (n, 5)."""
    n = len(poses)
    out = {}
    sensors = ("wrist", "object", *FINGERS)
    xyz = poses[..., :3, 3] + rng.normal(0.0, TRACKER_POSITION_SIGMA, size=(n, 7, 3))
    ypr = _euler_zyx(poses[..., :3, :3]) + rng.normal(0.0, TRACKER_ANGLE_SIGMA, size=(n, 7, 3))
    for i, name in enumerate(sensors):
        out[f"{name}_x"], out[f"{name}_y"], out[f"{name}_z"] = xyz[:, i].T
        out[f"{name}_yaw"], out[f"{name}_pitch"], out[f"{name}_roll"] = ypr[:, i].T
    for i, f in enumerate(FINGERS):
        out[f"{f}_force"] = force[:, i]
    return out


def simulate_trial(model: DemoModel, subject: Subject, draw: Draw, rate: float,
                   rng: np.random.Generator, cache: dict
                   ) -> tuple[dict[str, NDArray], float, float]:
    """Frames of one trial (module docstring).

    Parameters
    ----------
    model : DemoModel
        The object.
    subject : Subject
        Who grasps (their hand).
    draw : Draw
        What was drawn for the trial.
    rate : float
        Tracker frame rate, Hz.
    rng : numpy.random.Generator
        The subject's stream.
    cache : dict
        Finger paths of this subject, reused across trials (2 mm aperture bins).

    Returns
    -------
    frames : dict of str to ndarray, shape (n,)
        ``t`` (s) and the DESIGN.md log columns of the sensors: positions (m, tracker
        frame), yaw/pitch/roll (rad), fingertip forces (N).
    aperture : float
        The width grasped across, m.
    d_v : float
        Eq. 25 of the noise-free stable grasp's contacts, m².
    """
    task, grasp_id = draw.task, draw.grasp
    grip, aperture, d_v = _grip(model, subject, grasp_id, draw.region, draw.approach, rng,
                                cache)
    tl = _timeline(task, rate, rng)
    obj_T_hand_t, obj_T_tips = _hand_in_object(grip, tl)

    # Task motion of the object (and the hand holding it), about the grasp point.
    tracker_T_obj0 = np.eye(4)
    yaw0 = rng.uniform(-0.3, 0.3)
    tracker_T_obj0[:3, :3] = Rotation.from_euler("z", yaw0).as_matrix()
    tracker_T_obj0[:3, 3] = [0.45 + rng.uniform(-0.03, 0.03), rng.uniform(-0.05, 0.05),
                             model.rest_height]
    motion = _task_motion(task, tl.s_hold, tracker_T_obj0 @ np.append(grip.centre, 1.0))
    tracker_T_obj = motion @ tracker_T_obj0
    tracker_T_hand = tracker_T_obj @ obj_T_hand_t
    tracker_T_tips = tracker_T_obj[:, None] @ obj_T_tips

    force = _forces(grip, tl, "thumb" in subject.hand.active_fingers(grasp_id), rng)
    poses = np.concatenate([tracker_T_hand[:, None], tracker_T_obj[:, None], tracker_T_tips],
                           axis=1)  # (n, 7, 4, 4)
    return {"t": tl.t, **_tracker_columns(poses, force, rng)}, aperture, d_v
