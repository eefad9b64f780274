"""The hand model graspkb shares: a five-finger hand modelled on the Shadow hand (numpy only).

The kinematic model every part of graspkb uses: the synthesis poses (hand frame, ΔW_H of
core Eq. 35), the simulated demonstrations of ``datasets`` (fingertip trajectories from the
forward kinematics), the feasibility rules (apertures) and the pybullet URDF
(:mod:`synthesis.urdf` writes exactly these joints and links). The joints, links and frames
are those of :mod:`synthesis.hand.structure`, the grasp types' postures those of
:mod:`synthesis.hand.postures`; :class:`HandModel` caches them per side and scale.

Apertures are measured between pad surfaces (pad opposition: thumb pad to the VF2 pads;
side: thumb pad to the side of the VF2 middle phalanges; palm: VF2 pads to the palm at its
centre); ``grasp_posture(g, width)`` searches the closure fraction along the synergy whose
aperture is ``width``, so D_v (core Eq. 25) differs between the types. The wraps (palm
opposition, abducted thumb) are limited to :attr:`HandModel.wrap_max_aperture` (6.3 cm), the
room between the thumb's base and the knuckles: wider parts were squeezed out of the hand
in simulation.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants
from graspkb.kb.vocabulary import FINGER_PAIRS, FINGERS, GRASP_IDS, check_hand, grasp
from graspkb.synthesis.hand.postures import Posture, design_posture
from graspkb.synthesis.hand.structure import (
    KNUCKLES,
    PALM_THICKNESS,
    RADII,
    THUMB_BASE,
    THUMB_RADIUS_FACTOR,
    FingerChain,
    JointSpec,
    LinkSpec,
    build_hand,
    forward_kinematics,
    palm_base_z,
    thumb_base_clearance_z,
)

__all__ = ["HandModel", "mean_squared_fingertip_distance"]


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
        thumb = -THUMB_BASE[1] + RADII[0] * THUMB_RADIUS_FACTOR
        return max(PALM_THICKNESS / 2, thumb) * self.scale

    @property
    def palm_normal(self) -> NDArray[np.float64]:
        """Unit normal (3,) of the palm's grasping side in the hand frame: −y."""
        return np.array([0.0, -1.0, 0.0])

    @cached_property
    def joints(self) -> tuple[JointSpec, ...]:
        """All revolute joints, in :attr:`joint_names` order (finger by finger)."""
        return tuple(j for chain in self.chains.values() for j in chain.joints)

    @cached_property
    def links(self) -> tuple[LinkSpec, ...]:
        """All links: the palm (root, frame = hand frame), then each finger's chain."""
        return self._built[1]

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
        """Lower limits (n,) in joint_names order, rad."""
        return np.array([j.lower for j in self.joints])

    @cached_property
    def upper(self) -> NDArray[np.float64]:
        """Upper limits (n,) in joint_names order, rad."""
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
        return RADII[2] * self.scale

    @cached_property
    def chains(self) -> dict[str, FingerChain]:
        """Finger -> its kinematic chain (joints proximal to distal, ``distal_T_tip``)."""
        return self._built[0]

    @cached_property
    def _built(self) -> tuple[dict[str, FingerChain], tuple[LinkSpec, ...]]:
        return build_hand(self.side, self.scale)

    # ------------------------------------------------------------------ kinematics
    def as_vector(self, q: Mapping[str, float] | ArrayLike) -> NDArray[np.float64]:
        """Joint vector(s) from a dict (missing joints = 0) or an array, checked.

        Parameters
        ----------
        q : dict or ndarray, shape (n,) or (..., n)
            Joint angles (rad) in :attr:`joint_names` order, or ``{joint name: angle}``.

        Returns
        -------
        ndarray, shape (n,) or (..., n)
            rad, :attr:`joint_names` order.
        """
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
        """Joint vector -> ``{joint name: angle}``.

        Parameters
        ----------
        q : array_like, shape (n,)
            rad, :attr:`joint_names` order.

        Returns
        -------
        dict of str to float
            rad.
        """
        arr = self.as_vector(q)
        return {n: float(v) for n, v in zip(self.joint_names, arr, strict=True)}

    def clip(self, q: ArrayLike) -> NDArray[np.float64]:
        """Joint vector(s) clipped to the limits.

        Parameters
        ----------
        q : dict or ndarray, shape (n,) or (..., n)
            Joint angles (rad) in :attr:`joint_names` order, or ``{joint name: angle}``.

        Returns
        -------
        ndarray, shape (n,) or (..., n)
            rad, within [:attr:`lower`, :attr:`upper`].
        """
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
        return forward_kinematics(self.chains, self.as_vector(q))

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
        """Fingertip pad centres in FINGERS order.

        Parameters
        ----------
        q : dict or ndarray, shape (n,) or (..., n)
            Joint angles (rad) in :attr:`joint_names` order, or ``{joint name: angle}``.

        Returns
        -------
        ndarray, shape (..., 5, 3)
            Hand frame, metres.
        """
        tips = self.fingertip_poses(q)
        return np.stack([tips[f][..., :3, 3] for f in FINGERS], axis=-2)

    # ------------------------------------------------------------------ postures
    def neutral_posture(self) -> NDArray[np.float64]:
        """The flat open hand (all zeros, the thumb adducted in the palm plane).

        Returns
        -------
        ndarray, shape (n,)
            rad.
        """
        return np.zeros(len(self.joint_names))

    def pregrasp_posture(self, grasp_id: str) -> NDArray[np.float64]:
        """Open pre-shape of a grasp type: the posture the hand approaches with.

        Parameters
        ----------
        grasp_id : str
            Grasp type, ``"g1"`` … ``"g33"`` (or its number).

        Returns
        -------
        ndarray, shape (n,)
            rad, :attr:`joint_names` order.
        """
        return self._posture(grasp_id).open.copy()

    def closing_synergy(self, grasp_id: str) -> NDArray[np.float64]:
        """Joint direction that closes the pre-shape into the grasp.

        ``pregrasp_posture + s * closing_synergy`` for s in [0, 1] runs from the open
        pre-shape to the fully closed grasp; fingers outside the grasp have zero entries.

        Parameters
        ----------
        grasp_id : str
            Grasp type, ``"g1"`` … ``"g33"`` (or its number).

        Returns
        -------
        ndarray, shape (n,)
            rad per unit of closure fraction.
        """
        p = self._posture(grasp_id)
        return p.closed - p.open

    def active_fingers(self, grasp_id: str) -> tuple[str, ...]:
        """Fingers that close onto the object in this grasp type (VF1 thumb, VF2, VF3).

        Parameters
        ----------
        grasp_id : str
            Grasp type, ``"g1"`` … ``"g33"`` (or its number).

        Returns
        -------
        tuple of str
            In FINGERS order.
        """
        return self._posture(grasp_id).active

    def synergy_postures(self, grasp_id: str, s: ArrayLike) -> NDArray[np.float64]:
        """Postures at closure fractions along the synergy, clipped to the limits.

        Parameters
        ----------
        grasp_id : str
            Grasp type, ``"g1"`` … ``"g33"`` (or its number).
        s : array_like, shape (...)
            Closure fractions, 0 = pre-shape, 1 = fully closed.

        Returns
        -------
        ndarray, shape (..., n)
            rad.
        """
        p = self._posture(grasp_id)
        s = np.asarray(s, dtype=np.float64)[..., None]
        return self.clip(p.open + s * (p.closed - p.open))

    def aperture(self, grasp_id: str, q: Mapping[str, float] | ArrayLike) -> NDArray:
        """Opening of posture(s) ``q`` for a grasp type.

        Measured between the pad surfaces: pad opposition, thumb pad to the VF2 pads
        (mean); side opposition, thumb pad to the side of the VF2 middle phalanges; palm
        opposition, the VF2 pads to the palm surface at the palm centre.

        Parameters
        ----------
        grasp_id : str
            Grasp type, ``"g1"`` … ``"g33"`` (or its number).
        q : dict or ndarray, shape (n,) or (..., n)
            Joint angles (rad) in :attr:`joint_names` order, or ``{joint name: angle}``.

        Returns
        -------
        ndarray, shape (...)
            Metres, >= 0.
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
                radius = RADII[1] * self.scale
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
        knuckle = palm_base_z() + KNUCKLES["index"][1] + RADII[0]
        thumb = thumb_base_clearance_z()
        return (knuckle - thumb) * self.scale

    def max_aperture(self, grasp_id: str) -> float:
        """Widest object the grasp type can hold: the aperture of its pre-shape, and for
        the wraps (palm opposition, abducted thumb) at most :attr:`wrap_max_aperture`.

        Parameters
        ----------
        grasp_id : str
            Grasp type, ``"g1"`` … ``"g33"`` (or its number).

        Returns
        -------
        float
            Metres.
        """
        s, a = self._aperture_curve(grasp_id)
        g = grasp(grasp_id)
        if g.opposition == "palm" and g.thumb == "abducted":
            return float(min(a.max(), self.wrap_max_aperture))
        return float(a.max())

    def min_aperture(self, grasp_id: str) -> float:
        """Thinnest object the grasp type holds: the aperture at full closure.

        Parameters
        ----------
        grasp_id : str
            Grasp type, ``"g1"`` … ``"g33"`` (or its number).

        Returns
        -------
        float
            Metres.
        """
        s, a = self._aperture_curve(grasp_id)
        return float(a.min())

    def closure_for_aperture(self, grasp_id: str, aperture: float) -> float:
        """Closure fraction whose posture has the given aperture.

        A 1-D search along the synergy (the aperture falls monotonically with s over the
        sampled curve; the first crossing is interpolated). Apertures outside
        [min_aperture, max_aperture] give s = 1 or s = 0.

        Parameters
        ----------
        grasp_id : str
            Grasp type, ``"g1"`` … ``"g33"`` (or its number).
        aperture : float
            Width of the object, metres, >= 0.

        Returns
        -------
        float
            s in [0, 1].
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
        """Closed posture of a grasp type around an object ``aperture`` wide.

        Parameters
        ----------
        grasp_id : str
            Grasp type, ``"g1"`` … ``"g33"`` (or its number).
        aperture : float
            Width of the object, metres.

        Returns
        -------
        ndarray, shape (n,)
            rad, :attr:`joint_names` order.
        """
        s = self.closure_for_aperture(grasp_id, aperture)
        return self.synergy_postures(grasp_id, s)

    def grasp_centre(self, grasp_id: str, aperture: float) -> NDArray[np.float64]:
        """Where the held object's centre sits in the hand frame.

        Pad and side opposition: midway between the thumb pad and the VF2 contacts of
        ``grasp_posture(grasp_id, aperture)``. Palm opposition: against the palm surface,
        ``aperture / 2`` in front of it, midway between the thumb's base and the VF2
        knuckles, so that the fingers wrap its far side and the thumb its near side.
        The executor aligns this point with the part centre.

        Parameters
        ----------
        grasp_id : str
            Grasp type, ``"g1"`` … ``"g33"`` (or its number).
        aperture : float
            Width of the object, metres.

        Returns
        -------
        ndarray, shape (3,)
            Hand frame, metres.
        """
        return self.grasp_centres(grasp_id, [aperture])[0]

    def grasp_centres(self, grasp_ids: str | Sequence[str],
                      apertures: ArrayLike) -> NDArray[np.float64]:
        """:meth:`grasp_centre` for many grasps, with one batched forward kinematics.

        Parameters
        ----------
        grasp_ids : str or sequence of str, length k
            One grasp type for every aperture, or one per aperture (``"g1"`` … ``"g33"``).
        apertures : array_like, shape (k,)
            Widths of the object, metres.

        Returns
        -------
        ndarray, shape (k, 3)
            Hand frame, metres; row i is ``grasp_centre(grasp_ids[i], apertures[i])``.
        """
        widths = np.asarray(apertures, dtype=np.float64).reshape(-1)
        ids = [grasp_ids] * len(widths) if isinstance(grasp_ids, str) else list(grasp_ids)
        if len(ids) != len(widths):
            raise ValueError(f"grasp_centres takes one grasp type per aperture, got {len(ids)} "
                             f"for {len(widths)}")
        out = np.empty((len(widths), 3))
        if not len(widths):
            return out
        q = np.stack([self.synergy_postures(g, self.closure_for_aperture(g, w))
                      for g, w in zip(ids, widths, strict=True)])
        poses = self.link_poses(q)
        rows_of: dict[str, list[int]] = {}
        for i, g in enumerate(ids):
            rows_of.setdefault(g, []).append(i)
        for gid, rows in rows_of.items():
            p, vf2, r = self._posture(gid), grasp(gid).vf2, np.asarray(rows)
            w = widths[r]
            if p.measure == "palm":
                # midway between the thumb's base (plus its radius) and the knuckles: room
                # for the thumb on the near side and the fingers on the far side (a wide
                # part keeps its near side clear of the thumb and reaches past the
                # knuckles, where the fingers wrap it)
                knuckles = np.mean([poses[f"{f}_proximal"][r, :3, 3] for f in vf2], axis=0)
                thumb = thumb_base_clearance_z(self.scale)
                out[r, 0] = 0.0
                out[r, 1] = -(PALM_THICKNESS * self.scale / 2 + w / 2)
                out[r, 2] = np.maximum((knuckles[:, 2] + thumb) / 2, thumb + w / 2)
                continue
            link = "middle" if p.measure == "side" else "tip"
            others = np.mean([poses[f"{f}_{link}"][r, :3, 3] for f in vf2], axis=0)
            out[r] = (poses["thumb_tip"][r, :3, 3] + others) / 2
        return out

    def _posture(self, grasp_id: str) -> Posture:
        gid = grasp(grasp_id).id
        key = ("posture", gid)
        if key not in self._cache:
            q_open, q_closed, active, measure = design_posture(
                gid, self.finger_joints, len(self.joint_names))
            self._cache[key] = Posture(self.clip(q_open), self.clip(q_closed), active, measure)
        return self._cache[key]

    def postures(self) -> dict[str, Posture]:
        """Every grasp type's posture (for inspection and tests).

        Returns
        -------
        dict of str to Posture
            Grasp id -> its open and closed postures, active fingers and aperture measure.
        """
        return {gid: self._posture(gid) for gid in GRASP_IDS}


