"""A five-finger dexterous hand modelled on the Shadow hand (numpy only).

The kinematic model every part of graspkb shares: the synthesis poses (hand frame, ΔW_H of
core Eq. 35), the simulated demonstrations of ``datasets`` (fingertip trajectories from the
forward kinematics), the feasibility rules (apertures) and the pybullet URDF
(:mod:`synthesis.urdf` writes exactly these joints and links).

Hand frame (``shared/DESIGN.md`` and the common brief): origin at the WRIST, +z from the wrist
along the middle finger, the palm faces −y (palm normal −y, as the Shadow hand), +x completes
the right-handed frame; for the right hand the thumb is on the +x side. The palm centre is at
(0, 0, ΔW_H), ΔW_H = :data:`kb.constants.HAND_WRIST_TO_PALM`.

Sizes and joint layout follow the Shadow Dexterous Hand E: palm 0.095 m long, fingers
0.045 + 0.025 + 0.026 m, knuckles at the Shadow palm coordinates; thumb with five joints
(THJ5..THJ1 = ``thumb_rot, thumb_abd, thumb_hub, thumb_mcp, thumb_ip``), index, middle and
ring with four (FFJ4..FFJ1 = ``<finger>_abd, _mcp, _pip, _dip``; the distal joint is
actuated independently here, the synergies couple it to the middle joint as the Shadow's
J1/J2 tendon does), the little finger with its metacarpal joint LFJ5 (``little_cmc``):
22 actuated joints.

Link frames: each phalanx's link frame sits at its proximal joint with +z along the bone and
the flexion axis along +x, so that a positive flexion curls the finger towards the palm
(−y). The left hand is the mirror image through the hand's y-z plane: every fixed transform
is conjugated by M = diag(−1, 1, 1) and every joint axis a becomes −M a, so the same joint
vector gives the mirrored posture (``left.fingertip_poses(q) = M right.fingertip_poses(q) M``).

Grasp postures: each of the 33 types has an open pre-shape and a fully closed posture built
from its taxonomy row (opposition, VF2, VF3, thumb); the closing synergy is their difference.
Apertures are measured between pad surfaces (pad opposition: thumb pad to the VF2 pads;
side: thumb pad to the side of the VF2 middle phalanges; palm: VF2 pads to the palm at its
centre); ``grasp_posture(g, width)`` searches the closure fraction along the synergy whose
aperture is ``width``, so D_v (core Eq. 25) differs between the types. The wraps (palm
opposition, abducted thumb) are limited to :attr:`HandModel.wrap_max_aperture` (6.3 cm), the
room between the thumb's base and the knuckles: wider parts were squeezed out of the hand
in simulation.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants
from graspkb.kb.vocabulary import FINGER_PAIRS, FINGERS, GRASP_IDS, check_hand, grasp

__all__ = [
    "HandModel",
    "JointSpec",
    "LinkSpec",
    "mean_squared_fingertip_distance",
]

_MIRROR = np.diag([-1.0, 1.0, 1.0])

# ----------------------------------------------------------------------------- geometry
# Shadow Dexterous Hand E sizes (m). Palm: 0.095 long from the palm base to the knuckles;
# the wrist joint sits 0.0325 behind the palm base so that the palm centre is at ΔW_H.
PALM_LENGTH = 0.095
PALM_WIDTH = 0.088
PALM_THICKNESS = 0.022
WRIST_TO_PALM_BASE = constants.HAND_WRIST_TO_PALM - PALM_LENGTH / 2
# Knuckles (x, z above the palm base) of the Shadow palm: FF, MF, RF; LF's metacarpal joint.
_KNUCKLES = {
    "index": (0.033, 0.095),
    "middle": (0.011, 0.099),
    "ring": (-0.011, 0.095),
}
_LITTLE_CMC = (-0.033, 0.02071)
_LITTLE_METACARPAL = 0.06579
_LITTLE_CMC_AXIS = (0.573576, 0.0, 0.819152)  # LFJ5: tilted, cups the palm
_THUMB_BASE = (0.034, -0.0085, 0.029)  # THJ5 on the palm, in front of its thenar side
_THUMB_REST_ANGLE = 0.35  # rad between the adducted thumb and the hand's long axis
# Phalanx lengths (proximal, middle, distal) and capsule radii.
_FINGER_LENGTHS = (0.045, 0.025, 0.026)
_THUMB_LENGTHS = (0.038, 0.032, 0.0275)
_RADII = (0.0100, 0.0095, 0.0090)
# Masses (kg), Shadow-like; the palm carries the wrist's share.
_PALM_MASS = 0.35
_PHALANX_MASSES = (0.030, 0.017, 0.012)
_SMALL_MASS = 0.01  # knuckle / hub links

# Joint limits (rad), Shadow E ranges. Thumb zero = adducted in the palm plane.
_LIMITS = {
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
_EFFORT = {"thumb": 1.5, "abd": 0.8, "flex": 1.2}  # N m: ~15 N at a fingertip, as the Shadow
_VELOCITY = 2.0  # rad/s


def _rot(axis: ArrayLike, angle: float) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) about a unit axis (Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def _pose(xyz: ArrayLike = (0.0, 0.0, 0.0), rotation: ArrayLike | None = None) -> NDArray:
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    T[:3, 3] = xyz
    return T


def _batched_rot(axis: NDArray[np.float64], angle: NDArray[np.float64]) -> NDArray:
    """Rotations (..., 3, 3) about one unit axis by angles (...)."""
    k = np.array(
        [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
    )
    s = np.sin(angle)[..., None, None]
    c = (1.0 - np.cos(angle))[..., None, None]
    return np.eye(3) + s * k + c * (k @ k)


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
    velocity: float = _VELOCITY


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
        (radius,).
    link_T_shape : ndarray, shape (4, 4)
        Pose of the shape (its centre, capsule axis along z) in the link frame.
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
        """Diagonal inertia (ixx, iyy, izz) about the shape centre, kg m²."""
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


@dataclass(frozen=True)
class _Posture:
    """Open pre-shape and full-closure posture of one grasp type (joint vectors)."""

    open: NDArray[np.float64]
    closed: NDArray[np.float64]
    active: tuple[str, ...]  # fingers that close with the synergy
    measure: str  # "pad" | "side" | "palm": how the aperture is measured


def mean_squared_fingertip_distance(tips: Mapping[str, NDArray]) -> NDArray[np.float64]:
    """D_v of core Eq. 25 over the seven fingertip pairs of Algorithm 3.

    Parameters
    ----------
    tips : mapping finger -> ndarray, shape (..., 3) or (..., 4, 4)
        Fingertip positions (or poses) in one frame, metres.

    Returns
    -------
    ndarray, shape (...)
        Mean of the squared pair distances, m².
    """
    pos = {f: (t[..., :3, 3] if t.shape[-2:] == (4, 4) else t) for f, t in tips.items()}
    d2 = [np.sum((pos[p] - pos[q]) ** 2, axis=-1) for p, q in FINGER_PAIRS]  # Eq. 25
    return np.mean(d2, axis=0)


@dataclass(frozen=True)
class HandModel:
    """Kinematic and geometric model of the Shadow-like hand.

    Parameters
    ----------
    side : {"right", "left"}
        Which hand; the left is the mirror image through the hand's y-z plane.
    scale : float
        Uniform size factor (1.0 = Shadow size); lengths, radii and apertures scale with
        it, masses with its cube.

    Examples
    --------
    >>> hand = HandModel("right")
    >>> q = hand.grasp_posture("g24", aperture=0.02)
    >>> tips = hand.fingertip_poses(q)   # {finger: (4, 4) hand_T_fingertip}
    """

    side: str = "right"
    scale: float = 1.0
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        check_hand(self.side, "side")
        if not (np.isfinite(self.scale) and 0.2 <= self.scale <= 5.0):
            raise ValueError(f"scale must be a number in [0.2, 5], got {self.scale!r}")

    # ------------------------------------------------------------------ structure
    @property
    def wrist_to_palm(self) -> float:
        """ΔW_H of core Eq. 35: wrist to palm centre along +z, metres."""
        return constants.HAND_WRIST_TO_PALM * self.scale

    @property
    def palm_centre(self) -> NDArray[np.float64]:
        """Palm centre (3,) in the hand frame, on the palm's mid-plane, metres."""
        return np.array([0.0, 0.0, self.wrist_to_palm])

    @property
    def palm_clearance(self) -> float:
        """Distance (m) from the palm's mid-plane to the front of the hand at rest: the
        palm surface, or the thumb's base capsule where it stands out in front of it."""
        thumb = -_THUMB_BASE[1] + _RADII[0] * 1.05
        return max(PALM_THICKNESS / 2, thumb) * self.scale

    @property
    def palm_normal(self) -> NDArray[np.float64]:
        """Unit normal (3,) of the palm's grasping side in the hand frame: −y."""
        return np.array([0.0, -1.0, 0.0])

    @cached_property
    def joints(self) -> tuple[JointSpec, ...]:
        """All revolute joints, in :attr:`joint_names` order (finger by finger)."""
        return tuple(j for chain in self._chains.values() for j in chain[0])

    @cached_property
    def links(self) -> tuple[LinkSpec, ...]:
        """All links: the palm (root, frame = hand frame), then each finger's chain."""
        return self._build()[1]

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        """The 22 actuated joints, thumb first, then index … little (proximal first)."""
        return tuple(j.name for j in self.joints)

    @cached_property
    def joint_limits(self) -> dict[str, tuple[float, float]]:
        """Joint name -> (lower, upper), rad."""
        return {j.name: (j.lower, j.upper) for j in self.joints}

    @cached_property
    def lower(self) -> NDArray[np.float64]:
        """Lower limits (n,) in joint_names order."""
        return np.array([j.lower for j in self.joints])

    @cached_property
    def upper(self) -> NDArray[np.float64]:
        """Upper limits (n,) in joint_names order."""
        return np.array([j.upper for j in self.joints])

    @cached_property
    def finger_joints(self) -> dict[str, tuple[int, ...]]:
        """Finger -> indices of its joints in the joint vector."""
        names = self.joint_names
        return {f: tuple(i for i, n in enumerate(names) if n.startswith(f + "_"))
                for f in FINGERS}

    @cached_property
    def tip_radius(self) -> float:
        """Radius of the fingertip pads (the tip spheres), metres."""
        return _RADII[2] * self.scale

    @cached_property
    def _chains(self) -> dict[str, tuple[tuple[JointSpec, ...], NDArray[np.float64]]]:
        """Finger -> (joints proximal to distal, distal_T_tip)."""
        return self._build()[0]

    def _build(self) -> tuple[dict, tuple[LinkSpec, ...]]:
        key = "_built"
        if key in self._cache:
            return self._cache[key]
        s = self.scale
        z0 = WRIST_TO_PALM_BASE * s
        chains: dict[str, tuple[tuple[JointSpec, ...], NDArray]] = {}
        links: list[LinkSpec] = [
            LinkSpec(
                "palm", "palm", "box",
                (PALM_WIDTH * s, PALM_THICKNESS * s, PALM_LENGTH * s),
                _pose((0.0, 0.0, z0 + PALM_LENGTH * s / 2)), _PALM_MASS * s**3,
            )
        ]

        def limits(name: str) -> tuple[float, float]:
            return _LIMITS[name] if name in _LIMITS else _LIMITS[name.split("_", 1)[1]]

        def phalanges(finger: str, parent: str, first: NDArray, lengths, names):
            """Flexion chain: (joint name, parent_T_joint) for the three phalanges."""
            joints = []
            prev = parent
            segments = ("proximal", "middle", "distal")
            for k, (jn, seg) in enumerate(zip(names, segments, strict=True)):
                child = f"{finger}_{seg}"
                origin = first if k == 0 else _pose((0.0, 0.0, lengths[k - 1] * s))
                lo, hi = limits(jn)
                joints.append(JointSpec(jn, finger, prev, child, origin,
                                        np.array([1.0, 0.0, 0.0]), lo, hi, _EFFORT["flex"]))
                r, m = _RADII[k] * s, _PHALANX_MASSES[k] * s**3
                length = lengths[k] * s - (r if seg == "distal" else 0.0)
                links.append(LinkSpec(child, finger, "capsule", (r, max(length - r, 1e-4)),
                                      _pose((0.0, 0.0, length / 2)), m))
                prev = child
            tip = _pose((0.0, 0.0, lengths[2] * s - _RADII[2] * s))
            links.append(LinkSpec(f"{finger}_tip", finger, "sphere", (_RADII[2] * s,),
                                  np.eye(4), 0.002 * s**3))
            return joints, tip

        for finger in ("index", "middle", "ring"):
            x, z = _KNUCKLES[finger]
            knuckle = f"{finger}_knuckle"
            abd_axis = np.array([0.0, 1.0 if finger != "ring" else -1.0, 0.0])
            lo, hi = limits(f"{finger}_abd")
            abd = JointSpec(f"{finger}_abd", finger, "palm", knuckle,
                            _pose((x * s, 0.0, z0 + z * s)), abd_axis, lo, hi, _EFFORT["abd"])
            links.append(LinkSpec(knuckle, finger, "none", (), np.eye(4), _SMALL_MASS * s**3))
            flex, tip = phalanges(finger, knuckle, np.eye(4), _FINGER_LENGTHS,
                                  (f"{finger}_mcp", f"{finger}_pip", f"{finger}_dip"))
            chains[finger] = ((abd, *flex), tip)

        # Little finger: LFJ5 on a tilted axis, then the same four joints.
        x, z = _LITTLE_CMC
        lo, hi = limits("little_cmc")
        axis = np.asarray(_LITTLE_CMC_AXIS)
        cmc = JointSpec("little_cmc", "little", "palm", "little_metacarpal",
                        _pose((x * s, 0.0, z0 + z * s)), axis / np.linalg.norm(axis),
                        lo, hi, _EFFORT["flex"])
        links.append(LinkSpec("little_metacarpal", "little", "capsule",
                              (_RADII[0] * s, _LITTLE_METACARPAL * s * 0.5),
                              _pose((0.0, 0.0, _LITTLE_METACARPAL * s / 2)), 0.02 * s**3))
        lo, hi = limits("little_abd")
        abd = JointSpec("little_abd", "little", "little_metacarpal", "little_knuckle",
                        _pose((0.0, 0.0, _LITTLE_METACARPAL * s)),
                        np.array([0.0, -1.0, 0.0]), lo, hi, _EFFORT["abd"])
        links.append(LinkSpec("little_knuckle", "little", "none", (), np.eye(4),
                              _SMALL_MASS * s**3))
        flex, tip = phalanges("little", "little_knuckle", np.eye(4), _FINGER_LENGTHS,
                              ("little_mcp", "little_pip", "little_dip"))
        chains["little"] = ((cmc, abd, *flex), tip)

        # Thumb: THJ5 swings the thumb about the hand's long axis from the palm plane to
        # the front of the palm (opposition); THJ4 lifts it away from the fingers; THJ3
        # (hub) and THJ2 act about the thumb's two cross axes; THJ1 flexes the tip.
        lo, hi = limits("thumb_rot")
        rot = JointSpec("thumb_rot", "thumb", "palm", "thumb_base",
                        _pose((_THUMB_BASE[0] * s, _THUMB_BASE[1] * s,
                               z0 + _THUMB_BASE[2] * s)),
                        np.array([0.0, 0.0, -1.0]), lo, hi, _EFFORT["thumb"])
        links.append(LinkSpec("thumb_base", "thumb", "none", (), np.eye(4),
                              _SMALL_MASS * s**3))
        lo, hi = limits("thumb_abd")
        abd = JointSpec("thumb_abd", "thumb", "thumb_base", "thumb_proximal",
                        _pose(rotation=_rot((0.0, 1.0, 0.0), _THUMB_REST_ANGLE)),
                        np.array([0.0, 1.0, 0.0]), lo, hi, _EFFORT["thumb"])
        r0 = _RADII[0] * s * 1.05
        L = [v * s for v in _THUMB_LENGTHS]
        links.append(LinkSpec("thumb_proximal", "thumb", "capsule", (r0, L[0] - r0),
                              _pose((0.0, 0.0, L[0] / 2)), 0.04 * s**3))
        lo, hi = limits("thumb_hub")
        hub = JointSpec("thumb_hub", "thumb", "thumb_proximal", "thumb_hub",
                        _pose((0.0, 0.0, L[0])), np.array([0.0, 1.0, 0.0]), lo, hi,
                        _EFFORT["thumb"])
        links.append(LinkSpec("thumb_hub", "thumb", "none", (), np.eye(4), _SMALL_MASS * s**3))
        lo, hi = limits("thumb_mcp")
        mcp = JointSpec("thumb_mcp", "thumb", "thumb_hub", "thumb_middle", np.eye(4),
                        np.array([1.0, 0.0, 0.0]), lo, hi, _EFFORT["thumb"])
        r1 = _RADII[1] * s * 1.05
        links.append(LinkSpec("thumb_middle", "thumb", "capsule", (r1, L[1] - r1),
                              _pose((0.0, 0.0, L[1] / 2)), 0.02 * s**3))
        lo, hi = limits("thumb_ip")
        ip = JointSpec("thumb_ip", "thumb", "thumb_middle", "thumb_distal",
                       _pose((0.0, 0.0, L[1])), np.array([1.0, 0.0, 0.0]), lo, hi,
                       _EFFORT["thumb"])
        rt = _RADII[2] * s * 1.05
        links.append(LinkSpec("thumb_distal", "thumb", "capsule",
                              (rt, max(L[2] - 2 * rt, 1e-4)),
                              _pose((0.0, 0.0, (L[2] - rt) / 2)), 0.012 * s**3))
        links.append(LinkSpec("thumb_tip", "thumb", "sphere", (rt,), np.eye(4),
                              0.002 * s**3))
        chains["thumb"] = ((rot, abd, hub, mcp, ip), _pose((0.0, 0.0, L[2] - rt)))

        chains = {f: chains[f] for f in FINGERS}
        if self.side == "left":
            chains, links = _mirror(chains, links)
        self._cache[key] = (chains, tuple(links))
        return self._cache[key]

    # ------------------------------------------------------------------ kinematics
    def as_vector(self, q: Mapping[str, float] | ArrayLike) -> NDArray[np.float64]:
        """Joint vector(s) (..., n) from a dict (missing joints = 0) or an array."""
        if isinstance(q, Mapping):
            unknown = set(q) - set(self.joint_names)
            if unknown:
                raise ValueError(f"unknown joint names {sorted(unknown)}; valid: "
                                 f"{', '.join(self.joint_names)}")
            return np.array([float(q.get(n, 0.0)) for n in self.joint_names])
        arr = np.asarray(q, dtype=np.float64)
        if arr.shape[-1:] != (len(self.joint_names),):
            raise ValueError(f"q must have shape (..., {len(self.joint_names)}) in "
                             f"joint_names order, got {arr.shape}")
        return arr

    def as_dict(self, q: ArrayLike) -> dict[str, float]:
        """Joint vector (n,) -> {joint name: angle}."""
        arr = self.as_vector(q)
        return {n: float(v) for n, v in zip(self.joint_names, arr, strict=True)}

    def clip(self, q: ArrayLike) -> NDArray[np.float64]:
        """Joint vector(s) clipped to the limits."""
        return np.clip(self.as_vector(q), self.lower, self.upper)

    def link_poses(self, q: Mapping[str, float] | ArrayLike) -> dict[str, NDArray]:
        """Forward kinematics of every link frame.

        Parameters
        ----------
        q : dict or ndarray, shape (n,) or (..., n)
            Joint angles in :attr:`joint_names` order (rad).

        Returns
        -------
        dict of str to ndarray, shape (..., 4, 4)
            ``hand_T_link`` for every link (``<finger>_tip`` included).
        """
        qv = self.as_vector(q)
        batch = qv.shape[:-1]
        index = {n: i for i, n in enumerate(self.joint_names)}
        out: dict[str, NDArray] = {"palm": np.broadcast_to(np.eye(4), (*batch, 4, 4))}
        for finger, (chain, distal_T_tip) in self._chains.items():
            for joint in chain:
                parent = out[joint.parent]
                joint_T_child = np.broadcast_to(np.eye(4), (*batch, 4, 4)).copy()
                joint_T_child[..., :3, :3] = _batched_rot(joint.axis, qv[..., index[joint.name]])
                out[joint.child] = parent @ joint.parent_T_joint @ joint_T_child
            out[f"{finger}_tip"] = out[chain[-1].child] @ distal_T_tip
        return out

    def fingertip_poses(self, q: Mapping[str, float] | ArrayLike) -> dict[str, NDArray]:
        """Forward kinematics of the five fingertips (vectorised over leading axes of q).

        Parameters
        ----------
        q : dict or ndarray, shape (n,) or (..., n)
            Joint angles (rad), :attr:`joint_names` order.

        Returns
        -------
        dict of str to ndarray, shape (..., 4, 4)
            ``hand_T_fingertip`` per finger: the centre of the fingertip pad sphere (radius
            :attr:`tip_radius`), axes of the distal phalanx (+z along it, −y its pad).
        """
        poses = self.link_poses(q)
        return {f: poses[f"{f}_tip"] for f in FINGERS}

    def fingertip_positions(self, q: Mapping[str, float] | ArrayLike) -> NDArray:
        """Fingertip positions (..., 5, 3) in FINGERS order, hand frame, metres."""
        tips = self.fingertip_poses(q)
        return np.stack([tips[f][..., :3, 3] for f in FINGERS], axis=-2)

    # ------------------------------------------------------------------ postures
    def neutral_posture(self) -> NDArray[np.float64]:
        """The flat open hand (all zeros, the thumb adducted in the palm plane)."""
        return np.zeros(len(self.joint_names))

    def pregrasp_posture(self, grasp_id: str) -> NDArray[np.float64]:
        """Open pre-shape (n,) of a grasp type: the posture the hand approaches with."""
        return self._posture(grasp_id).open.copy()

    def closing_synergy(self, grasp_id: str) -> NDArray[np.float64]:
        """Joint direction (n,) that closes the pre-shape into the grasp (rad per unit).

        ``pregrasp_posture + s * closing_synergy`` for s in [0, 1] runs from the open
        pre-shape to the fully closed grasp; fingers outside the grasp have zero entries.
        """
        p = self._posture(grasp_id)
        return p.closed - p.open

    def active_fingers(self, grasp_id: str) -> tuple[str, ...]:
        """Fingers that close onto the object in this grasp type (VF1 thumb, VF2, VF3)."""
        return self._posture(grasp_id).active

    def synergy_postures(self, grasp_id: str, s: ArrayLike) -> NDArray[np.float64]:
        """Postures (..., n) at closure fractions s (...) along the synergy, clipped."""
        p = self._posture(grasp_id)
        s = np.asarray(s, dtype=np.float64)[..., None]
        return self.clip(p.open + s * (p.closed - p.open))

    def aperture(self, grasp_id: str, q: Mapping[str, float] | ArrayLike) -> NDArray:
        """Opening (...) of posture(s) q for a grasp type, metres.

        Measured between the pad surfaces: pad opposition, thumb pad to the VF2 pads
        (mean); side opposition, thumb pad to the side of the VF2 middle phalanges; palm
        opposition, the VF2 pads to the palm surface at the palm centre.
        """
        p = self._posture(grasp_id)
        poses = self.link_poses(q)
        vf2 = [f for f in grasp(grasp_id).vf2]
        r = self.tip_radius
        if p.measure == "palm":
            centre = self.palm_centre + self.palm_normal * PALM_THICKNESS * self.scale / 2
            d = [np.linalg.norm(poses[f"{f}_tip"][..., :3, 3] - centre, axis=-1) - r
                 for f in vf2]
        else:
            thumb = poses["thumb_tip"][..., :3, 3]
            if p.measure == "side":
                targets = [(poses[f"{f}_middle"][..., :3, 3] + poses[f"{f}_distal"][..., :3, 3])
                           / 2 for f in vf2]
                radius = _RADII[1] * self.scale
            else:
                targets = [poses[f"{f}_tip"][..., :3, 3] for f in vf2]
                radius = r
            d = [np.linalg.norm(thumb - t, axis=-1) - r - radius for t in targets]
        return np.maximum(np.mean(d, axis=0), 0.0)

    def _aperture_curve(self, grasp_id: str) -> tuple[NDArray, NDArray]:
        key = ("curve", grasp(grasp_id).id)
        if key not in self._cache:
            s = np.linspace(0.0, 1.0, 101)
            a = self.aperture(grasp_id, self.synergy_postures(grasp_id, s))
            self._cache[key] = (s, a)
        return self._cache[key]

    @property
    def wrap_max_aperture(self) -> float:
        """Widest part (m) a palm-opposition grasp wraps.

        The part lies against the palm with its near side clear of the thumb's base (where
        the thumb closes on it, see :meth:`grasp_centre`) and its far side at most a finger
        radius beyond the knuckles, so that the proximal phalanges close past it rather
        than onto it and push it out of the hand: 0.0625 m for the Shadow-sized hand.
        """
        knuckle = WRIST_TO_PALM_BASE + _KNUCKLES["index"][1] + _RADII[0]
        thumb = WRIST_TO_PALM_BASE + _THUMB_BASE[2] + _RADII[0] + 0.003
        return (knuckle - thumb) * self.scale

    def max_aperture(self, grasp_id: str) -> float:
        """Widest object (m) the grasp type can hold: the aperture of its pre-shape, and for
        the wraps (palm opposition, abducted thumb) at most :attr:`wrap_max_aperture`."""
        s, a = self._aperture_curve(grasp_id)
        g = grasp(grasp_id)
        if g.opposition == "palm" and g.thumb == "abducted":
            return float(min(a.max(), self.wrap_max_aperture))
        return float(a.max())

    def min_aperture(self, grasp_id: str) -> float:
        """Thinnest object (m) the grasp type holds: the aperture at full closure."""
        s, a = self._aperture_curve(grasp_id)
        return float(a.min())

    def closure_for_aperture(self, grasp_id: str, aperture: float) -> float:
        """Closure fraction s in [0, 1] whose posture has the given aperture (m).

        A 1-D search along the synergy (the aperture falls monotonically with s over the
        sampled curve; the first crossing is interpolated). Apertures outside
        [min_aperture, max_aperture] give s = 1 or s = 0.
        """
        aperture = float(aperture)
        if not np.isfinite(aperture) or aperture < 0:
            raise ValueError(f"aperture must be a finite width >= 0 in metres, got {aperture}")
        s, a = self._aperture_curve(grasp_id)
        if aperture >= a[0]:
            return 0.0
        below = np.nonzero(a <= aperture)[0]
        if below.size == 0:
            return 1.0
        k = int(below[0])
        a0, a1 = a[k - 1], a[k]
        t = 0.0 if a0 == a1 else (a0 - aperture) / (a0 - a1)
        return float(s[k - 1] + t * (s[k] - s[k - 1]))

    def grasp_posture(self, grasp_id: str, aperture: float) -> NDArray[np.float64]:
        """Closed posture (n,) of a grasp type around an object ``aperture`` metres wide."""
        s = self.closure_for_aperture(grasp_id, aperture)
        return self.synergy_postures(grasp_id, s)

    def grasp_centre(self, grasp_id: str, aperture: float) -> NDArray[np.float64]:
        """Where the held object's centre sits in the hand frame (3,), metres.

        Pad and side opposition: midway between the thumb pad and the VF2 contacts of
        ``grasp_posture(grasp_id, aperture)``. Palm opposition: against the palm surface,
        ``aperture / 2`` in front of it, midway between the thumb's base and the VF2
        knuckles, so that the fingers wrap its far side and the thumb its near side.
        The executor aligns this point with the part centre.
        """
        p = self._posture(grasp_id)
        q = self.grasp_posture(grasp_id, aperture)
        poses = self.link_poses(q)
        vf2 = grasp(grasp_id).vf2
        if p.measure == "palm":
            knuckles = np.mean([poses[f"{f}_proximal"][:3, 3] for f in vf2], axis=0)
            y = -(PALM_THICKNESS * self.scale / 2 + float(aperture) / 2)
            # midway between the thumb's base (plus its radius) and the knuckles: room for
            # the thumb on the near side and the fingers on the far side
            # (a wide part keeps its near side clear of the thumb and reaches past the
            # knuckles, where the fingers wrap it)
            thumb = (WRIST_TO_PALM_BASE + _THUMB_BASE[2] + _RADII[0] + 0.003) * self.scale
            z = max((knuckles[2] + thumb) / 2, thumb + float(aperture) / 2)
            return np.array([0.0, y, z])
        thumb = poses["thumb_tip"][:3, 3]
        link = "middle" if p.measure == "side" else "tip"
        others = np.mean([poses[f"{f}_{link}"][:3, 3] for f in vf2], axis=0)
        return (thumb + others) / 2

    def _posture(self, grasp_id: str) -> _Posture:
        gid = grasp(grasp_id).id
        key = ("posture", gid)
        if key not in self._cache:
            self._cache[key] = _design_posture(self, gid)
        return self._cache[key]

    def postures(self) -> dict[str, _Posture]:
        """Every grasp type's posture (for inspection and tests)."""
        return {gid: self._posture(gid) for gid in GRASP_IDS}


def _mirror(chains: dict, links: list[LinkSpec]) -> tuple[dict, list[LinkSpec]]:
    """Left hand: conjugate fixed transforms by M, axes a -> -M a (see module docstring)."""
    M4 = np.eye(4)
    M4[:3, :3] = _MIRROR

    def conj(T: NDArray) -> NDArray:
        return M4 @ T @ M4

    out = {}
    for finger, (chain, tip) in chains.items():
        mirrored = tuple(
            JointSpec(j.name, j.finger, j.parent, j.child, conj(j.parent_T_joint),
                      -(_MIRROR @ j.axis), j.lower, j.upper, j.effort, j.velocity)
            for j in chain
        )
        out[finger] = (mirrored, conj(tip))
    links = [LinkSpec(k.name, k.finger, k.shape, k.size, conj(k.link_T_shape), k.mass)
             for k in links]
    return out, links


# ----------------------------------------------------------------------------- grasp postures
# Per-finger postures (joint values proximal to distal) used to compose the 33 grasp types.
# Fingers: (abd, mcp, pip, dip); little adds its cmc first; thumb (rot, abd, hub, mcp, ip).
_FINGER_EXTENDED = (0.0, 0.0, 0.0, 0.0)
_FINGER_CURLED = (0.0, 1.45, 1.5, 1.1)  # tucked into the palm
# Fingers outside a grasp stay extended, nearly straight in the palm plane: curled into the
# palm they would stand 3-4 cm out in front of it, where the object is.
_FINGER_IDLE = (0.0, 0.1, 0.1, 0.05)
_WRAP_OPEN = (0.0, 0.05, 0.1, 0.05)
_WRAP_CLOSED = (0.0, 1.5, 1.55, 1.2)
_PAD_OPEN = (0.0, 0.25, 0.2, 0.1)
_PAD_CLOSED = (0.0, 1.3, 0.9, 0.45)
_HOOK_OPEN = (0.0, 0.0, 0.2, 0.1)
_HOOK_CLOSED = (0.0, 0.3, 1.5, 1.2)
_FLAT_OPEN = (0.0, -0.1, 0.0, 0.0)  # parallel extension / palmar: straight fingers
_FLAT_CLOSED = (0.0, 1.4, 0.15, 0.05)
_SPREAD = {"index": 0.25, "middle": 0.05, "ring": 0.15, "little": 0.3}  # rad, away from middle

_THUMB_TUCKED = (0.3, 0.1, 0.0, 0.5, 1.0)
_THUMB_OPP_OPEN = (0.8, 1.2, 0.0, -0.3, 0.0)
_THUMB_OPP_CLOSED = (1.35, 0.35, 0.0, 0.6, 0.9)
_THUMB_WRAP_OPEN = (1.75, 1.22, 0.0, 0.3, 0.2)  # hanging in front of the palm, clear
_THUMB_WRAP_CLOSED = (1.75, 0.3, 0.0, 0.6, 0.7)  # sweeping towards the fingers
_THUMB_ADD_OPEN = (0.1, 0.3, 0.0, 0.0, 0.0)
_THUMB_ADD_CLOSED = (0.25, 0.1, 0.0, 0.4, 0.6)
_THUMB_SIDE_OPEN = (0.6, 0.9, 0.0, 0.0, 0.0)
_THUMB_SIDE_CLOSED = (0.9, 0.1, 0.0, 0.5, 0.6)
_THUMB_STRAIGHT = (0.0, 0.2, 0.0, 0.0, 0.0)

_SPHERE_LIKE = {"g10", "g11", "g12", "g13", "g19", "g26", "g28", "g27"}
# Types sharing an opposition cell differ in how the VF2 pads meet the thumb (Feix et al.
# figures): closed finger posture (abd, mcp, pip, dip) and a thumb rotation offset (rad).
_PAD_VARIANTS = {
    "g9": (0.0, 1.05, 0.5, 0.1),  # palmar pinch: flat pads
    "g31": (0.0, 1.2, 1.35, 0.8),  # ring: index curled into a ring
    "g33": (0.0, 1.1, 0.4, 0.0),  # inferior pincer: extended index
    "g19": (0.0, 1.1, 1.1, 0.7),  # distal type
}
_THUMB_ROT_OFFSET = {"g1": -0.1, "g2": 0.15, "g3": 0.0, "g10": -0.15, "g11": 0.05,
                     "g6": -0.05, "g13": 0.05, "g28": 0.1}


def _design_posture(hand: HandModel, gid: str) -> _Posture:
    """Compose the open and closed postures of grasp type ``gid`` from its taxonomy row.

    Opposition type sets the finger pattern (palm: wrap around the object towards the
    palm; pad: fingertips towards the thumb pad; side: thumb onto the side of VF2), VF2 the
    fingers that close, VF3 a finger that presses along the object; the thumb is opposed
    when abducted, along the index when adducted. Fingers outside the grasp stay extended
    in the palm plane, clear of the object (curled into the palm they would stand in front
    of it).
    """
    g = grasp(gid)
    n = len(hand.joint_names)
    q_open, q_closed = np.zeros(n), np.zeros(n)
    idx = hand.finger_joints

    def put(finger: str, open_: tuple, closed: tuple, spread: float = 0.0) -> None:
        o, c = np.array(open_, dtype=np.float64), np.array(closed, dtype=np.float64)
        if finger == "little":  # cup the little finger's metacarpal in closure
            moves = not np.array_equal(o, c)
            o = np.concatenate([[0.1 if moves else 0.0], o])
            c = np.concatenate([[0.5 if moves else 0.0], c])
            o[1] += spread
            c[1] += spread
        elif finger != "thumb":
            o[0] += spread
            c[0] += spread
        q_open[list(idx[finger])] = o
        q_closed[list(idx[finger])] = c

    spread = g.id in _SPHERE_LIKE
    vf2, vf3 = set(g.vf2), set(g.vf3)
    active: set[str] = set(vf2) | set(vf3)
    measure = g.opposition

    for f in ("index", "middle", "ring", "little"):
        sp = _SPREAD[f] if spread else 0.0
        if f in vf2:
            if g.opposition == "palm":
                if g.id == "g15":
                    put(f, _HOOK_OPEN, _HOOK_CLOSED)
                elif g.id == "g30":
                    put(f, _FLAT_OPEN, _FLAT_CLOSED)
                else:
                    put(f, _WRAP_OPEN, _WRAP_CLOSED, sp)
            elif g.opposition == "pad":
                if g.id == "g22":
                    put(f, _FLAT_OPEN, _FLAT_CLOSED)
                else:
                    put(f, _PAD_OPEN, _PAD_VARIANTS.get(g.id, _PAD_CLOSED), sp)
            else:  # side: VF2 stays semi-flexed and firm; the thumb closes onto it
                put(f, (0.0, 0.6, 0.7, 0.3), (0.0, 0.8, 0.9, 0.4))
        elif f in vf3:  # g17: the index extends along the tool
            put(f, _FINGER_EXTENDED, (0.0, 0.2, 0.1, 0.05))
        else:
            put(f, _FINGER_IDLE, _FINGER_IDLE)

    if g.opposition == "palm":
        if g.thumb == "abducted":
            put("thumb", _THUMB_WRAP_OPEN, _THUMB_WRAP_CLOSED)
            active.add("thumb")
        elif "thumb" in vf3 or g.id in ("g17", "g30"):
            put("thumb", _THUMB_ADD_OPEN, _THUMB_ADD_CLOSED)
            active.add("thumb")
        else:  # g15 fixed hook: the thumb stays out of the grasp
            put("thumb", _THUMB_STRAIGHT, _THUMB_STRAIGHT)
    elif g.opposition == "pad":
        if g.thumb == "adducted":  # g22 parallel extension: thumb pad flat against fingers
            put("thumb", _THUMB_SIDE_OPEN, _THUMB_OPP_CLOSED)
        else:
            put("thumb", _THUMB_OPP_OPEN, _THUMB_OPP_CLOSED)
        active.add("thumb")
    else:
        put("thumb", _THUMB_SIDE_OPEN, _THUMB_SIDE_CLOSED)
        active.add("thumb")

    rot = idx["thumb"][0]
    q_open[rot] += _THUMB_ROT_OFFSET.get(g.id, 0.0)
    q_closed[rot] += _THUMB_ROT_OFFSET.get(g.id, 0.0)
    return _Posture(hand.clip(q_open), hand.clip(q_closed),
                    tuple(f for f in FINGERS if f in active), measure)
