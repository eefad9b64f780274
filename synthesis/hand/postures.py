"""Open pre-shapes and closed postures of the 33 grasp types, composed from the taxonomy.

Each type's open pre-shape and fully closed posture are built from its taxonomy row
(opposition, VF2, VF3, thumb) out of per-finger postures (joint values proximal to distal:
fingers ``abd, mcp, pip, dip``, the little finger adds its ``cmc`` first; thumb ``rot, abd,
hub, mcp, ip``, rad); the closing synergy is their difference (:mod:`synthesis.hand.model`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from graspkb.kb.vocabulary import FINGERS, Grasp, grasp

__all__ = ["Posture", "design_posture"]

FingerPosture = tuple[float, ...]

_FINGER_EXTENDED = (0.0, 0.0, 0.0, 0.0)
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
_SIDE_VF2_OPEN = (0.0, 0.6, 0.7, 0.3)  # side opposition: VF2 semi-flexed and firm
_SIDE_VF2_CLOSED = (0.0, 0.8, 0.9, 0.4)
_VF3_EXTENDED = (0.0, 0.2, 0.1, 0.05)  # g17: the index extends along the tool
_SPREAD = {"index": 0.25, "middle": 0.05, "ring": 0.15, "little": 0.3}  # rad, away from middle
# The little finger's metacarpal (cmc) in the open and closed posture when it closes.
_LITTLE_CMC_OPEN, _LITTLE_CMC_CLOSED = 0.1, 0.5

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


@dataclass(frozen=True)
class Posture:
    """Open pre-shape and full-closure posture of one grasp type.

    Attributes
    ----------
    open, closed : ndarray, shape (n,)
        Joint vectors (rad) in :attr:`HandModel.joint_names` order, within the limits.
    active : tuple of str
        Fingers that close with the synergy (VF1 thumb, VF2, VF3), FINGERS order.
    measure : {"pad", "side", "palm"}
        How the aperture is measured (:meth:`HandModel.aperture`).
    """

    open: NDArray[np.float64]
    closed: NDArray[np.float64]
    active: tuple[str, ...]
    measure: str


def _vf2_posture(g: Grasp) -> tuple[FingerPosture, FingerPosture, bool]:
    """Open and closed posture of a VF2 finger, and whether it spreads (sphere-like)."""
    if g.opposition == "palm":
        if g.id == "g15":
            return _HOOK_OPEN, _HOOK_CLOSED, False
        if g.id == "g30":
            return _FLAT_OPEN, _FLAT_CLOSED, False
        return _WRAP_OPEN, _WRAP_CLOSED, True
    if g.opposition == "pad":
        if g.id == "g22":
            return _FLAT_OPEN, _FLAT_CLOSED, False
        return _PAD_OPEN, _PAD_VARIANTS.get(g.id, _PAD_CLOSED), True
    # side: VF2 stays semi-flexed and firm; the thumb closes onto it
    return _SIDE_VF2_OPEN, _SIDE_VF2_CLOSED, False


def _thumb_posture(g: Grasp) -> tuple[FingerPosture, FingerPosture, bool]:
    """Open and closed thumb posture, and whether the thumb closes with the synergy."""
    if g.opposition == "palm":
        if g.thumb == "abducted":
            return _THUMB_WRAP_OPEN, _THUMB_WRAP_CLOSED, True
        if "thumb" in g.vf3 or g.id in ("g17", "g30"):
            return _THUMB_ADD_OPEN, _THUMB_ADD_CLOSED, True
        return _THUMB_STRAIGHT, _THUMB_STRAIGHT, False  # g15 fixed hook: thumb stays out
    if g.opposition == "pad":
        if g.thumb == "adducted":  # g22 parallel extension: thumb pad flat against fingers
            return _THUMB_SIDE_OPEN, _THUMB_OPP_CLOSED, True
        return _THUMB_OPP_OPEN, _THUMB_OPP_CLOSED, True
    return _THUMB_SIDE_OPEN, _THUMB_SIDE_CLOSED, True


def _place(q_open: NDArray, q_closed: NDArray, index: tuple[int, ...], finger: str,
           open_: FingerPosture, closed: FingerPosture, spread: float = 0.0) -> None:
    """Write one finger's posture into the joint vectors (the little finger gains its cmc
    joint, cupped in closure; ``spread`` rad is added to the abduction)."""
    o, c = np.array(open_, dtype=np.float64), np.array(closed, dtype=np.float64)
    if finger == "little":
        moves = not np.array_equal(o, c)
        o = np.concatenate([[_LITTLE_CMC_OPEN if moves else 0.0], o])
        c = np.concatenate([[_LITTLE_CMC_CLOSED if moves else 0.0], c])
        o[1] += spread
        c[1] += spread
    elif finger != "thumb":
        o[0] += spread
        c[0] += spread
    q_open[list(index)] = o
    q_closed[list(index)] = c


def design_posture(grasp_id: str, finger_joints: Mapping[str, tuple[int, ...]], n: int
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64], tuple[str, ...], str]:
    """Compose the open and closed postures of a grasp type from its taxonomy row.

    Opposition type sets the finger pattern (palm: wrap around the object towards the
    palm; pad: fingertips towards the thumb pad; side: thumb onto the side of VF2), VF2 the
    fingers that close, VF3 a finger that presses along the object; the thumb is opposed
    when abducted, along the index when adducted. Fingers outside the grasp stay extended
    in the palm plane, clear of the object (curled into the palm they would stand in front
    of it).

    Parameters
    ----------
    grasp_id : str
        A grasp type, ``"g1"`` … ``"g33"``.
    finger_joints : mapping of str to tuple of int
        Finger -> indices of its joints in the joint vector (:attr:`HandModel.finger_joints`).
    n : int
        Length of the joint vector.

    Returns
    -------
    q_open, q_closed : ndarray, shape (n,)
        Joint vectors, rad, not yet clipped to the limits.
    active : tuple of str
        Fingers that close with the synergy, FINGERS order.
    measure : str
        The opposition type: how the aperture is measured.
    """
    g = grasp(grasp_id)
    q_open, q_closed = np.zeros(n), np.zeros(n)
    spread = g.id in _SPHERE_LIKE
    active: set[str] = set(g.vf2) | set(g.vf3)
    for f in ("index", "middle", "ring", "little"):
        if f in g.vf2:
            open_, closed, spreads = _vf2_posture(g)
            sp = _SPREAD[f] if spread and spreads else 0.0
            _place(q_open, q_closed, finger_joints[f], f, open_, closed, sp)
        elif f in g.vf3:
            _place(q_open, q_closed, finger_joints[f], f, _FINGER_EXTENDED, _VF3_EXTENDED)
        else:
            _place(q_open, q_closed, finger_joints[f], f, _FINGER_IDLE, _FINGER_IDLE)
    open_, closed, thumb_closes = _thumb_posture(g)
    _place(q_open, q_closed, finger_joints["thumb"], "thumb", open_, closed)
    if thumb_closes:
        active.add("thumb")
    rot = finger_joints["thumb"][0]
    q_open[rot] += _THUMB_ROT_OFFSET.get(g.id, 0.0)
    q_closed[rot] += _THUMB_ROT_OFFSET.get(g.id, 0.0)
    return q_open, q_closed, tuple(f for f in FINGERS if f in active), g.opposition
