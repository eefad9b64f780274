"""Joints and links of the Shadow-like hand: sizes, joint layout, the mirrored left hand.

Hand frame (``shared/DESIGN.md``): origin at the WRIST, +z from the wrist along the middle
finger, the palm faces −y (palm normal −y, as the Shadow hand), +x completes the
right-handed frame; for the right hand the thumb is on the +x side. The palm centre is at
(0, 0, ΔW_H), ΔW_H = :data:`kb.constants.HAND_WRIST_TO_PALM`.

Sizes and joint layout follow the Shadow Dexterous Hand E. The sizes shared with the rest of
graspkb (palm, phalanges, fingertip pads) are read from :mod:`kb.constants`, their one
source; the layout the hand model alone uses (knuckle coordinates, the thumb's base,
masses, limits) is here. Thumb with five joints (THJ5..THJ1 = ``thumb_rot, thumb_abd,
thumb_hub, thumb_mcp, thumb_ip``), index, middle and ring with four (FFJ4..FFJ1 =
``<finger>_abd, _mcp, _pip, _dip``; the distal joint is actuated independently here, the
synergies couple it to the middle joint as the Shadow's J1/J2 tendon does), the little
finger with its metacarpal joint LFJ5 (``little_cmc``): 22 actuated joints.

Link frames: each phalanx's link frame sits at its proximal joint with +z along the bone and
the flexion axis along +x, so that a positive flexion curls the finger towards the palm
(−y). The left hand is the mirror image through the hand's y-z plane: every fixed transform
is conjugated by M = diag(−1, 1, 1) and every joint axis a becomes −M a, so the same joint
vector gives the mirrored posture (``left.fingertip_poses(q) = M right.fingertip_poses(q) M``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants
from graspkb.kb.vocabulary import FINGERS

__all__ = [
    "FingerChain",
    "JointSpec",
    "LinkSpec",
    "PALM_THICKNESS",
    "build_hand",
    "forward_kinematics",
    "palm_base_z",
    "thumb_base_clearance_z",
]

MIRROR = np.diag([-1.0, 1.0, 1.0])

# ----------------------------------------------------------------------------- geometry
# Palm: HAND_PALM_LENGTH from the palm base to the knuckles; the wrist joint sits 0.0325
# behind the palm base so that the palm centre is at ΔW_H.
PALM_THICKNESS = constants.HAND_THICKNESS  # the name synthesis.execution imports
WRIST_TO_PALM_BASE = constants.HAND_WRIST_TO_PALM - constants.HAND_PALM_LENGTH / 2
# Knuckles (x, z above the palm base) of the Shadow palm: FF, MF, RF; LF's metacarpal joint.
KNUCKLES = {
    "index": (0.033, 0.095),
    "middle": (0.011, 0.099),
    "ring": (-0.011, 0.095),
}
LITTLE_CMC = (-0.033, 0.02071)
LITTLE_METACARPAL = 0.06579
LITTLE_CMC_AXIS = (0.573576, 0.0, 0.819152)  # LFJ5: tilted, cups the palm
THUMB_BASE = (0.034, -0.0085, 0.029)  # THJ5 on the palm, in front of its thenar side
THUMB_REST_ANGLE = 0.35  # rad between the adducted thumb and the hand's long axis
# Phalanx lengths (proximal, middle, distal) and capsule radii.
FINGER_LENGTHS = constants.HAND_PHALANX_LENGTHS
THUMB_LENGTHS = (0.038, 0.032, 0.0275)
RADII = constants.HAND_PHALANX_RADII
THUMB_RADIUS_FACTOR = 1.05  # the thumb's capsules are this much thicker than a finger's
# Masses (kg), Shadow-like; the palm carries the wrist's share.
PALM_MASS = 0.35
PHALANX_MASSES = (0.030, 0.017, 0.012)
SMALL_MASS = 0.01  # knuckle / hub links
TIP_MASS = 0.002

# Joint limits (rad), Shadow E ranges. Thumb zero = adducted in the palm plane.
LIMITS = {
    "thumb_rot": (-0.35, 1.75),
    "thumb_abd": (0.0, 1.222),
    "thumb_hub": (-0.209, 0.209),
    "thumb_mcp": (-0.698, 0.698),
    "thumb_ip": (-0.262, 1.571),
    "abd": (-0.349, 0.349),
    "mcp": (-0.262, 1.571),
    "pip": (0.0, 1.571),
    "dip": (0.0, 1.571),
    "little_cmc": (0.0, 0.785),
}
EFFORT = {"thumb": 1.5, "abd": 0.8, "flex": 1.2}  # N m: ~15 N at a fingertip, as the Shadow
VELOCITY = 2.0  # rad/s
# Clearance (m) kept between the thumb's base capsule and an object wrapped in the palm.
THUMB_CLEARANCE = 0.003


def palm_base_z(scale: float = 1.0) -> float:
    """Height of the palm base above the wrist along +z, metres.

    Parameters
    ----------
    scale : float
        Hand size factor (1 = Shadow size).

    Returns
    -------
    float
        ``(ΔW_H − palm length / 2) * scale``, m.
    """
    return WRIST_TO_PALM_BASE * scale


def thumb_base_clearance_z(scale: float = 1.0) -> float:
    """Height along +z (m) above which a part wrapped in the palm is clear of the thumb's base.

    The thumb's base joint plus its capsule radius and :data:`THUMB_CLEARANCE`, scaled.

    Parameters
    ----------
    scale : float
        Hand size factor (1 = Shadow size).

    Returns
    -------
    float
        Metres above the wrist, hand frame.
    """
    return (WRIST_TO_PALM_BASE + THUMB_BASE[2] + RADII[0] + THUMB_CLEARANCE) * scale


def _rotation_about(axis: ArrayLike, angle: float) -> NDArray[np.float64]:
    """Rotation matrix about an axis (Rodrigues).

    Parameters
    ----------
    axis : array_like, shape (3,)
        Rotation axis (normalised here).
    angle : float
        Angle, rad.

    Returns
    -------
    ndarray, shape (3, 3)
    """
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def _batched_rotation_about(axis: NDArray[np.float64], angle: NDArray[np.float64]) -> NDArray:
    """Rotations about one unit axis by many angles (Rodrigues, vectorised).

    Parameters
    ----------
    axis : ndarray, shape (3,)
        Unit rotation axis.
    angle : ndarray, shape (...)
        Angles, rad.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    k = np.array(
        [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
    )
    s = np.sin(angle)[..., None, None]
    c = (1.0 - np.cos(angle))[..., None, None]
    return np.eye(3) + s * k + c * (k @ k)


def _pose(xyz: ArrayLike = (0.0, 0.0, 0.0), rotation: ArrayLike | None = None) -> NDArray:
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    T[:3, 3] = xyz
    return T


@dataclass(frozen=True, eq=False)
class JointSpec:
    """One revolute joint.

    Attributes
    ----------
    name, finger : str
        E.g. ``"index_pip"``, ``"index"``.
    parent, child : str
        Link names.
    parent_T_joint : ndarray, shape (4, 4)
        Fixed transform from the parent link frame to the joint frame (= child link frame
        at q = 0), metres.
    axis : ndarray, shape (3,)
        Unit rotation axis in the joint frame.
    lower, upper : float
        Limits, rad.
    effort : float
        Maximum torque, N m.
    velocity : float
        Maximum speed, rad/s.
    """

    name: str
    finger: str
    parent: str
    child: str
    parent_T_joint: NDArray[np.float64]
    axis: NDArray[np.float64]
    lower: float
    upper: float
    effort: float
    velocity: float = VELOCITY


@dataclass(frozen=True, eq=False)
class LinkSpec:
    """One rigid link and its collision shape.

    Attributes
    ----------
    name, finger : str
        Link name; ``finger`` is ``"palm"`` for the palm.
    shape : str
        ``"box"``, ``"capsule"``, ``"sphere"`` or ``"none"``.
    size : tuple of float
        Box full extents (x, y, z); capsule (radius, length of the cylinder part); sphere
        (radius,); metres.
    link_T_shape : ndarray, shape (4, 4)
        Pose of the shape (its centre, capsule axis along z) in the link frame, metres.
    mass : float
        kg; the inertia is that of the shape, about its centre.
    """

    name: str
    finger: str
    shape: str
    size: tuple[float, ...]
    link_T_shape: NDArray[np.float64]
    mass: float

    @property
    def inertia(self) -> NDArray[np.float64]:
        """Diagonal inertia (ixx, iyy, izz), shape (3,), about the shape centre, kg m²."""
        m = self.mass
        if self.shape == "box":
            x, y, z = self.size
            return m / 12.0 * np.array([y * y + z * z, x * x + z * z, x * x + y * y])
        if self.shape == "capsule":  # solid cylinder of the full length: close enough
            r, length = self.size
            h = length + 2 * r
            ixx = m * (3 * r * r + h * h) / 12.0
            return np.array([ixx, ixx, m * r * r / 2.0])
        r = self.size[0] if self.size else 0.005
        return np.full(3, 0.4 * m * r * r)


class FingerChain(NamedTuple):
    """One finger's kinematic chain.

    Attributes
    ----------
    joints : tuple of JointSpec
        Proximal to distal; the first one's parent is the palm (or the little finger's
        metacarpal joint's).
    distal_T_tip : ndarray, shape (4, 4)
        Fixed transform from the last link to the fingertip pad centre, metres.
    """

    joints: tuple[JointSpec, ...]
    distal_T_tip: NDArray[np.float64]


def _limits(name: str) -> tuple[float, float]:
    return LIMITS[name] if name in LIMITS else LIMITS[name.split("_", 1)[1]]


def _phalanges(finger: str, parent: str, s: float, links: list[LinkSpec]
               ) -> tuple[list[JointSpec], NDArray[np.float64]]:
    """Flexion chain of a finger (mcp, pip, dip): its joints, and links appended to
    ``links``; returns the joints and ``distal_T_tip``."""
    joints = []
    prev = parent
    names = (f"{finger}_mcp", f"{finger}_pip", f"{finger}_dip")
    segments = ("proximal", "middle", "distal")
    lengths = FINGER_LENGTHS
    for k, (jn, seg) in enumerate(zip(names, segments, strict=True)):
        child = f"{finger}_{seg}"
        origin = np.eye(4) if k == 0 else _pose((0.0, 0.0, lengths[k - 1] * s))
        lo, hi = _limits(jn)
        joints.append(JointSpec(jn, finger, prev, child, origin,
                                np.array([1.0, 0.0, 0.0]), lo, hi, EFFORT["flex"]))
        r, m = RADII[k] * s, PHALANX_MASSES[k] * s**3
        length = lengths[k] * s - (r if seg == "distal" else 0.0)
        links.append(LinkSpec(child, finger, "capsule", (r, max(length - r, 1e-4)),
                              _pose((0.0, 0.0, length / 2)), m))
        prev = child
    tip = _pose((0.0, 0.0, lengths[2] * s - RADII[2] * s))
    links.append(LinkSpec(f"{finger}_tip", finger, "sphere", (RADII[2] * s,),
                          np.eye(4), TIP_MASS * s**3))
    return joints, tip


def _finger(finger: str, s: float, links: list[LinkSpec]) -> FingerChain:
    """Index, middle or ring: abduction at the knuckle, then the flexion chain."""
    z0 = WRIST_TO_PALM_BASE * s
    x, z = KNUCKLES[finger]
    knuckle = f"{finger}_knuckle"
    abd_axis = np.array([0.0, 1.0 if finger != "ring" else -1.0, 0.0])
    lo, hi = _limits(f"{finger}_abd")
    abd = JointSpec(f"{finger}_abd", finger, "palm", knuckle,
                    _pose((x * s, 0.0, z0 + z * s)), abd_axis, lo, hi, EFFORT["abd"])
    links.append(LinkSpec(knuckle, finger, "none", (), np.eye(4), SMALL_MASS * s**3))
    flex, tip = _phalanges(finger, knuckle, s, links)
    return FingerChain((abd, *flex), tip)


def _little(s: float, links: list[LinkSpec]) -> FingerChain:
    """Little finger: LFJ5 on a tilted axis, then the same four joints as the others."""
    z0 = WRIST_TO_PALM_BASE * s
    x, z = LITTLE_CMC
    lo, hi = _limits("little_cmc")
    axis = np.asarray(LITTLE_CMC_AXIS)
    cmc = JointSpec("little_cmc", "little", "palm", "little_metacarpal",
                    _pose((x * s, 0.0, z0 + z * s)), axis / np.linalg.norm(axis),
                    lo, hi, EFFORT["flex"])
    links.append(LinkSpec("little_metacarpal", "little", "capsule",
                          (RADII[0] * s, LITTLE_METACARPAL * s * 0.5),
                          _pose((0.0, 0.0, LITTLE_METACARPAL * s / 2)), 0.02 * s**3))
    lo, hi = _limits("little_abd")
    abd = JointSpec("little_abd", "little", "little_metacarpal", "little_knuckle",
                    _pose((0.0, 0.0, LITTLE_METACARPAL * s)),
                    np.array([0.0, -1.0, 0.0]), lo, hi, EFFORT["abd"])
    links.append(LinkSpec("little_knuckle", "little", "none", (), np.eye(4),
                          SMALL_MASS * s**3))
    flex, tip = _phalanges("little", "little_knuckle", s, links)
    return FingerChain((cmc, abd, *flex), tip)


def _thumb_joint(name: str, parent: str, child: str, parent_T_joint: NDArray,
                 axis: tuple[float, float, float]) -> JointSpec:
    lo, hi = _limits(name)
    return JointSpec(name, "thumb", parent, child, parent_T_joint, np.array(axis), lo, hi,
                     EFFORT["thumb"])


def _thumb(s: float, links: list[LinkSpec]) -> FingerChain:
    """Thumb: THJ5 swings it about the hand's long axis from the palm plane to the front of
    the palm (opposition); THJ4 lifts it away from the fingers; THJ3 (hub) and THJ2 act
    about the thumb's two cross axes; THJ1 flexes the tip."""
    z0 = WRIST_TO_PALM_BASE * s
    base = _pose((THUMB_BASE[0] * s, THUMB_BASE[1] * s, z0 + THUMB_BASE[2] * s))
    rot = _thumb_joint("thumb_rot", "palm", "thumb_base", base, (0.0, 0.0, -1.0))
    links.append(LinkSpec("thumb_base", "thumb", "none", (), np.eye(4), SMALL_MASS * s**3))
    abd = _thumb_joint("thumb_abd", "thumb_base", "thumb_proximal",
                       _pose(rotation=_rotation_about((0.0, 1.0, 0.0), THUMB_REST_ANGLE)),
                       (0.0, 1.0, 0.0))
    r0 = RADII[0] * s * THUMB_RADIUS_FACTOR
    L = [v * s for v in THUMB_LENGTHS]
    links.append(LinkSpec("thumb_proximal", "thumb", "capsule", (r0, L[0] - r0),
                          _pose((0.0, 0.0, L[0] / 2)), 0.04 * s**3))
    hub = _thumb_joint("thumb_hub", "thumb_proximal", "thumb_hub", _pose((0.0, 0.0, L[0])),
                       (0.0, 1.0, 0.0))
    links.append(LinkSpec("thumb_hub", "thumb", "none", (), np.eye(4), SMALL_MASS * s**3))
    mcp = _thumb_joint("thumb_mcp", "thumb_hub", "thumb_middle", np.eye(4), (1.0, 0.0, 0.0))
    r1 = RADII[1] * s * THUMB_RADIUS_FACTOR
    links.append(LinkSpec("thumb_middle", "thumb", "capsule", (r1, L[1] - r1),
                          _pose((0.0, 0.0, L[1] / 2)), 0.02 * s**3))
    ip = _thumb_joint("thumb_ip", "thumb_middle", "thumb_distal", _pose((0.0, 0.0, L[1])),
                      (1.0, 0.0, 0.0))
    rt = RADII[2] * s * THUMB_RADIUS_FACTOR
    links.append(LinkSpec("thumb_distal", "thumb", "capsule",
                          (rt, max(L[2] - 2 * rt, 1e-4)),
                          _pose((0.0, 0.0, (L[2] - rt) / 2)), 0.012 * s**3))
    links.append(LinkSpec("thumb_tip", "thumb", "sphere", (rt,), np.eye(4), TIP_MASS * s**3))
    return FingerChain((rot, abd, hub, mcp, ip), _pose((0.0, 0.0, L[2] - rt)))


def _mirror(chains: dict[str, FingerChain], links: list[LinkSpec]
            ) -> tuple[dict[str, FingerChain], list[LinkSpec]]:
    """Left hand: conjugate fixed transforms by M, axes a -> -M a (see module docstring)."""
    M4 = np.eye(4)
    M4[:3, :3] = MIRROR

    def conj(T: NDArray) -> NDArray:
        return M4 @ T @ M4

    out = {}
    for finger, (chain, tip) in chains.items():
        mirrored = tuple(
            JointSpec(j.name, j.finger, j.parent, j.child, conj(j.parent_T_joint),
                      -(MIRROR @ j.axis), j.lower, j.upper, j.effort, j.velocity)
            for j in chain
        )
        out[finger] = FingerChain(mirrored, conj(tip))
    links = [LinkSpec(k.name, k.finger, k.shape, k.size, conj(k.link_T_shape), k.mass)
             for k in links]
    return out, links


def build_hand(side: str, scale: float) -> tuple[dict[str, FingerChain], tuple[LinkSpec, ...]]:
    """The joints and links of a hand.

    Parameters
    ----------
    side : {"right", "left"}
        The left hand is the right one mirrored through the hand's y-z plane.
    scale : float
        Uniform size factor: lengths and radii scale with it, masses with its cube.

    Returns
    -------
    chains : dict of str to FingerChain
        Per finger, in :data:`kb.vocabulary.FINGERS` order.
    links : tuple of LinkSpec
        The palm (root, frame = hand frame), then the index, middle, ring, little and thumb
        links; poses in metres, hand frame.
    """
    s = scale
    z0 = WRIST_TO_PALM_BASE * s
    palm_length = constants.HAND_PALM_LENGTH * s
    links: list[LinkSpec] = [
        LinkSpec("palm", "palm", "box",
                 (constants.HAND_PALM_WIDTH * s, PALM_THICKNESS * s, palm_length),
                 _pose((0.0, 0.0, z0 + palm_length / 2)), PALM_MASS * s**3)
    ]
    chains = {finger: _finger(finger, s, links) for finger in ("index", "middle", "ring")}
    chains["little"] = _little(s, links)
    chains["thumb"] = _thumb(s, links)
    chains = {f: chains[f] for f in FINGERS}
    if side == "left":
        chains, links = _mirror(chains, links)
    return chains, tuple(links)


def forward_kinematics(chains: Mapping[str, FingerChain], qv: NDArray[np.float64]
                       ) -> dict[str, NDArray[np.float64]]:
    """Pose of every link frame for joint vector(s) ``qv``.

    Parameters
    ----------
    chains : mapping of str to FingerChain
        From :func:`build_hand`; the joint vector follows their joint order.
    qv : ndarray, shape (..., n)
        Joint angles, rad.

    Returns
    -------
    dict of str to ndarray, shape (..., 4, 4)
        ``hand_T_link`` (metres, hand frame) for ``palm``, every chain link and
        ``<finger>_tip``.
    """
    batch = qv.shape[:-1]
    names = [j.name for chain in chains.values() for j in chain.joints]
    index = {n: i for i, n in enumerate(names)}
    out: dict[str, NDArray] = {"palm": np.broadcast_to(np.eye(4), (*batch, 4, 4))}
    for finger, (chain, distal_T_tip) in chains.items():
        for joint in chain:
            parent = out[joint.parent]
            joint_T_child = np.broadcast_to(np.eye(4), (*batch, 4, 4)).copy()
            joint_T_child[..., :3, :3] = _batched_rotation_about(joint.axis,
                                                                qv[..., index[joint.name]])
            out[joint.child] = parent @ joint.parent_T_joint @ joint_T_child
        out[f"{finger}_tip"] = out[chain[-1].child] @ distal_T_tip
    return out
