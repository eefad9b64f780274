"""Top and side hand poses around a superquadric part (core paper Section 5.2.1, Eqs. 33-35).

Two layers:

* :func:`paper_grasp_frame` implements Eqs. 33-35 *literally*:
  ``O_T_S = O_T_H . H_T_R . R_T_S`` and ``O_T_T = O_T_H . H_T_R . R_T_T`` with the four
  matrices exactly as printed (``O_T_H`` has the rotation ``R_sq`` and no translation).
* :func:`grasp_poses` builds the poses graspkb uses — the hand frame of ``DESIGN.md`` placed
  so that the palm faces the part — from the same quantities (``R_sq``, the scales, ΔW_H).

The hand frame (DESIGN.md, shared with ``synthesis/hand/`` and the URDF)::

                 +z (fingers)             origin W = the wrist
                  ^                       palm centre P = (0, 0, ΔW_H)
             _ _ _|_ _ _                  palm normal = -y (the palm faces -y)
            | | | | | | |  fingers        right hand: thumb on the +x side
            |_|_|_|_|_|_|                 left hand:  thumb on the -x side
            |           |
     thumb  |     P     |  (right hand seen from the back, +y towards you;
      +x <--|           |   the palm faces away, -y)
            |           |
            |_____W_____|
                  |
                forearm

What the literal matrices give. With ``R_sq = I`` and ``H_T_R`` mapping (x, y, z)_R to
(z, -y, x)_O, Eq. 33 puts the side frame {S} at ``(-ΔW_H, -a2, 0)`` with axes
``x_S = +z_O, y_S = -y_O, z_S = +x_O``. Read in our hand convention that is exactly a
palm-facing pose: the palm centre ``W + ΔW_H z_S = (0, -a2, 0)`` lies on the part's surface
on its -y face (the robot's right, the robot standing at -x), the palm normal ``-y_S = +y_O``
points at the centre, the fingers point along +x (away from the robot, horizontal for a
standing part) and the right-hand thumb (+x_S) points up::

        top view (z up, out of the page)           robot at -x, looking along +x
                    +y
                     ^      .-----.
                     |     /       \\
                     |    |    C    |  part, centre C, half-width a2 along y
                     |     \\       /
                     |      '--P--'     <- palm centre P = C - a2 y, palm faces +y
               W-----+---->-----------> +x   fingers along +x, wrist W = P - ΔW_H x
                 (side grasp, variant 'right' of a right hand)

Eq. 34 taken literally does **not** give a top grasp: its rotation makes the palm face
-z_O with the fingers along +x_O and the thumb along +y_O (a correct palm-down top
orientation), but its translation column ``(0, a3, -ΔW_H)`` is applied in {R} before that
rotation, which puts the palm centre at ``(0, -a3, 0)`` — beside the part, at mid height —
instead of on its top face. Expressing the same offset in the top frame itself
(``R_T_T = Rot(R_T_T) . Trans(0, a3, -ΔW_H)``, i.e. translation column ``(a3, 0, -ΔW_H)``)
moves the palm centre to ``(0, 0, a3)``, on the top face, palm down. For Eq. 33 the two readings
coincide (its rotation is the identity). :func:`grasp_poses` uses that consistent reading,
plus the part centre as the translation of ``O_T_H`` (the literal ``O_T_H`` has none, i.e. its
{O} is the part's own centred frame)::

        side view (x to the right, z up)
                     W-------P-------->  fingers along +x, wrist W = P - ΔW_H x
                    =========|=========  palm faces down (-z), thumb towards +y
                          .--+--.  <- P = C + a3 z (top face)
                          |  C  |
                          |     |
        ==================================  table z = 0

Generalisation to any ``R_sq`` (the paper's "top" is the part's local z and its "side" the
local y): the *up axis* u is the part axis (column of ``R_sq``, signed) closest to the world's
up; the top grasp approaches along -u with the palm centre at ``C + a_u u``; side grasps
approach along a lateral axis w (signed, pointing from the centre to the palm) with the palm
centre at ``C + a_w w``. The two lateral axes play the paper's local x and y, ordered so
that ``a_x <= a_y`` (the fit's axis order is arbitrary; with this order the hand spans the
part's thinner side). Fingers: top — the x axis, pointing away from the robot; side (along
y for a part whose lateral scales differ) — right hand ``u x w``, left hand ``w x u``, i.e.
perpendicular to the up axis with the thumb up, so a power wrap closes around a standing
part. With ``R_sq = I`` and ``a1 <= a2`` these reproduce Eq. 33 and the consistent Eq. 34
(tests check it).

Snapped to the world (what :func:`synthesis.planning.query.synthesize` uses, given the part's
exponents): a fit from a partial, noisy view is often tilted by tens of degrees, and a hand
approaching along a tilted "up" axis with straight open fingers would dive into the table
(and is not the palm-down top grasp). So u is replaced by the world's up, the lateral axes
by their projections on the horizontal plane (they still choose which faces the hand
approaches), and each distance by the centre-to-surface distance of the superquadric along
that ray (``F(t d) = t^(2/e1) F(d)``, so the surface is at ``t = F(d)^(-e1/2)``). For an
upright part (``R_sq`` a rotation about z, or I) nothing changes.

The side variants (Section 5.2.1 "if the object is symmetric the approach can be performed
on the right side of the object or in its frontal side"): a right hand approaches from the
robot's right (variant ``'right'``; ``'left'`` for a left hand); a part whose two lateral
scales are alike also gets the frontal approach (``'front'``, from the robot). The left hand
is the mirror image (thumb on -x, fingers along ``w x u``), the frame stays right-handed. A
round part (a cylinder or sphere standing on its axis: the fit's lateral axes are arbitrary)
is approached exactly from the robot's side and front.

The pre-grasp is the same orientation backed off by :data:`~kb.constants.PREGRASP_DISTANCE`
along the approach axis, away from the part (the open hand "behind the object" of Section
5.2.1: on the robot's side of the part for a frontal grasp, on the hand's side for a lateral
one, above it for a top grasp).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.kb.constants import HAND_WRIST_TO_PALM, PREGRASP_DISTANCE, SCALE_ALIKE_RATIO
from graspkb.kb.rotations import check_rotation, check_transform
from graspkb.kb.vocabulary import check_hand

__all__ = [
    "H_T_R",
    "HandPose",
    "grasp_poses",
    "mirror_hand",
    "object_T_hand_from_axes",
    "paper_grasp_frame",
    "paper_matrices",
]

# Eq. 35: the change from the paper's hand frame {H} to the robot platform's hand frame {R}.
H_T_R: NDArray[np.float64] = np.array(
    [[0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
H_T_R.setflags(write=False)

_APPROACHES = ("top", "side")


# ----------------------------------------------------------------------------- validation


def _check_vector(value: ArrayLike, name: str) -> NDArray[np.float64]:
    v = np.asarray(value, dtype=np.float64)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a finite vector of shape (3,), got {v.shape}")
    return v


def _check_positive(value: float, name: str) -> float:
    value = float(value)
    if not np.isfinite(value) or value < 0.0:
        raise ValueError(f"{name} must be a finite non-negative length in metres, got {value}")
    return value


def _unit(v: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    n = float(np.linalg.norm(v))
    if n < 1e-9:
        raise ValueError(f"{name} must be a non-zero vector")
    return v / n


# ----------------------------------------------------------------------------- Eqs. 33-35


def paper_matrices(
    rotation: ArrayLike, a2: float, a3: float, wrist_to_palm: float = HAND_WRIST_TO_PALM
) -> dict[str, NDArray[np.float64]]:
    """The four matrices of Eq. 35, exactly as printed.

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        ``R_sq``, the superquadric's rotation (local -> object frame).
    a2, a3 : float
        Superquadric scales along its local y and z (m).
    wrist_to_palm : float
        ΔW_H, the wrist-to-palm-centre distance (m).

    Returns
    -------
    dict
        ``"O_T_H"``, ``"H_T_R"``, ``"R_T_S"``, ``"R_T_T"``: (4, 4) float64 each.
    """
    R_sq = check_rotation(rotation, "rotation (R_sq)")
    a2 = _check_positive(a2, "a2")
    a3 = _check_positive(a3, "a3")
    d = _check_positive(wrist_to_palm, "wrist_to_palm")
    O_T_H = np.eye(4)
    O_T_H[:3, :3] = R_sq  # Eq. 35: [R_sq 0; 0 0 0 1], no translation
    R_T_S = np.array(  # Eq. 35, side
        [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, a2], [0.0, 0.0, 1.0, -d], [0.0, 0.0, 0.0, 1.0]]
    )
    R_T_T = np.array(  # Eq. 35, top
        [[0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, a3], [0.0, 0.0, 1.0, -d], [0.0, 0.0, 0.0, 1.0]]
    )
    return {"O_T_H": O_T_H, "H_T_R": H_T_R.copy(), "R_T_S": R_T_S, "R_T_T": R_T_T}


def paper_grasp_frame(
    approach: str,
    rotation: ArrayLike,
    a2: float,
    a3: float,
    wrist_to_palm: float = HAND_WRIST_TO_PALM,
) -> NDArray[np.float64]:
    """Eq. 33 (``approach="side"``) or Eq. 34 (``"top"``) taken literally.

    Parameters
    ----------
    approach : {"top", "side"}
    rotation : array_like, shape (3, 3)
        ``R_sq``: the part's superquadric rotation (local -> object frame).
    a2, a3 : float
        The superquadric's half-extents along its local y and z (m).
    wrist_to_palm : float
        ΔW_H of Eq. 35 (m).

    Returns
    -------
    ndarray, shape (4, 4)
        ``O_T_S = O_T_H H_T_R R_T_S`` or ``O_T_T = O_T_H H_T_R R_T_T`` (metres, object
        frame). See the module docstring for what these frames are and why
        :func:`grasp_poses` departs from the literal top frame.

    Raises
    ------
    ValueError
        ``approach`` is neither "top" nor "side".
    """
    if approach not in _APPROACHES:
        raise ValueError(f"approach must be 'top' or 'side', got {approach!r}")
    m = paper_matrices(rotation, a2, a3, wrist_to_palm)
    last = m["R_T_S"] if approach == "side" else m["R_T_T"]
    return m["O_T_H"] @ m["H_T_R"] @ last  # Eq. 33 / Eq. 34


# ----------------------------------------------------------------------------- hand poses


def object_T_hand_from_axes(
    palm_centre: ArrayLike,
    palm_normal: ArrayLike,
    fingers: ArrayLike,
    wrist_to_palm: float = HAND_WRIST_TO_PALM,
) -> NDArray[np.float64]:
    """The hand-frame pose with the palm centre at ``palm_centre``.

    Parameters
    ----------
    palm_centre : array_like, shape (3,)
        Where the palm centre (0, 0, ΔW_H) of the hand frame goes (m, object frame).
    palm_normal : array_like, shape (3,)
        Direction the palm faces (the hand's -y), object frame.
    fingers : array_like, shape (3,)
        Direction of the fingers (the hand's +z); made orthogonal to ``palm_normal``.
    wrist_to_palm : float
        ΔW_H (m).

    Returns
    -------
    ndarray, shape (4, 4)
        ``object_T_hand``; the hand's x = y x z (the thumb side of a right hand).
    """
    c = _check_vector(palm_centre, "palm_centre")
    y = -_unit(_check_vector(palm_normal, "palm_normal"), "palm_normal")
    z = _check_vector(fingers, "fingers")
    z = _unit(z - (z @ y) * y, "fingers (orthogonal to the palm normal)")
    x = _cross(y, z)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = x, y, z
    T[:3, 3] = c - _check_positive(wrist_to_palm, "wrist_to_palm") * z
    return T


def mirror_hand(object_T_hand: ArrayLike) -> NDArray[np.float64]:
    """Right-hand pose -> the left-hand pose that is its mirror image through y = 0.

    The mirror ``M = diag(1, -1, 1)`` maps positions; the left hand's thumb is on its -x, so
    the rotation becomes ``M R diag(-1, 1, 1)``, still a proper rotation.

    Parameters
    ----------
    object_T_hand : array_like, shape (4, 4)
        A right-hand pose, metres, object frame.

    Returns
    -------
    ndarray, shape (4, 4)
        The left-hand pose, metres, object frame.
    """
    T = check_transform(object_T_hand, "object_T_hand")
    M = np.diag([1.0, -1.0, 1.0])
    out = np.eye(4)
    out[:3, :3] = M @ T[:3, :3] @ np.diag([-1.0, 1.0, 1.0])
    out[:3, 3] = M @ T[:3, 3]
    return out


@dataclass(frozen=True)
class HandPose:
    """One top or side hand pose around a part.

    Attributes
    ----------
    approach : str
        ``"top"`` or ``"side"``.
    variant : str or None
        Side grasps: ``"right"``, ``"left"`` (the hand's side of the robot) or ``"front"``
        (from the robot); ``"back"`` for a part whose only lateral axis faces away. Top: None.
    object_T_grasp, object_T_pregrasp : ndarray, shape (4, 4)
        Hand-frame poses in the object frame (m).
    approach_direction : ndarray, shape (3,)
        Unit direction of the hand's motion from pre-grasp to grasp (= the palm normal).
    depth : float
        Half-extent of the part along the approach axis (m): palm centre to part centre.
    width : float
        Full extent of the part along the fingers (m): what the hand spans between thumb
        and finger tips (the aperture the grasp needs).
    """

    approach: str
    variant: str | None
    object_T_grasp: NDArray[np.float64] = field(repr=False)
    object_T_pregrasp: NDArray[np.float64] = field(repr=False)
    approach_direction: NDArray[np.float64] = field(repr=False)
    depth: float
    width: float


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cross product of two 3-vectors (np.cross is slow for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _signed_axes(R: NDArray[np.float64], direction: NDArray[np.float64]) -> NDArray[np.float64]:
    """Columns of R, each flipped to point along ``direction`` (ties keep the sign)."""
    signs = np.where(R.T @ direction < -1e-9, -1.0, 1.0)
    return R * signs


def grasp_poses(
    rotation: ArrayLike,
    scale: ArrayLike,
    centre: ArrayLike,
    *,
    hand: str = "right",
    up: ArrayLike = (0.0, 0.0, 1.0),
    view: ArrayLike = (1.0, 0.0, 0.0),
    symmetric: bool | None = None,
    eps: ArrayLike | None = None,
    approaches: Sequence[str] = _APPROACHES,
    wrist_to_palm: float = HAND_WRIST_TO_PALM,
    pregrasp_distance: float = PREGRASP_DISTANCE,
) -> list[HandPose]:
    """Top and side hand poses around one superquadric part (Eqs. 33-35, module docstring).

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        ``R_sq``: the part's superquadric rotation (local -> object frame).
    scale : array_like, shape (3,)
        ``(a1, a2, a3)`` half-extents along the local axes (m).
    centre : array_like, shape (3,)
        The superquadric's centre in the object frame (m).
    hand : {"right", "left"}
        Which hand (the left-hand poses are the mirror images).
    up : array_like, shape (3,)
        World up expressed in the object frame.
    view : array_like, shape (3,)
        The robot's viewing direction in the object frame (the robot stands on the -view
        side of the object); projected on the horizontal plane.
    symmetric : bool, optional
        Whether both the lateral and the frontal side approaches are made; default: the two
        lateral scales are alike (max/min <= SCALE_ALIKE_RATIO).
    eps : array_like, shape (2,), optional
        The exponents (e1, e2). When given, the poses are snapped to the world (module
        docstring): top grasps come exactly from above, side grasps horizontally, and the
        distances are read off the superquadric's surface; a part symmetric about its up
        axis with a round cross-section (up axis = local z, e2 within
        :data:`~kb.constants.ROUND_SECTION_E2`) is approached exactly from the robot's side
        and front. Without them the part's own axes are used (the paper's frames).
    approaches : sequence of str
        Which of ``"top"``, ``"side"`` to make.
    wrist_to_palm, pregrasp_distance : float
        ΔW_H of Eq. 35, and the back-off of the pre-grasp along the approach axis (m).

    Returns
    -------
    list of HandPose
        Top first, then the side variants (the hand's side, then front).

    Raises
    ------
    ValueError
        An approach that is neither "top" nor "side".
    """
    frame = _PartFrame.build(rotation, scale, centre, hand=hand, up=up, view=view,
                             symmetric=symmetric, eps=eps, wrist_to_palm=wrist_to_palm,
                             pregrasp_distance=pregrasp_distance)
    for name in approaches:
        if name not in _APPROACHES:
            raise ValueError(f"approach must be 'top' or 'side', got {name!r}")
    poses: list[HandPose] = []
    if "top" in approaches:
        poses.append(frame.top_pose())
    if "side" in approaches:
        poses += frame.side_poses()
    return poses


@dataclass(frozen=True)
class _PartFrame:
    """One part's axes for :func:`grasp_poses`, in the object frame: the part's rotation
    ``R``, half-extents ``a`` (m) and centre ``c`` (m); the world's up, the robot's forward
    (horizontal) and the hand's side; the part's up axis ``k_up`` and its two lateral axes
    (thinner first); ``U`` the approach-from-above axis (the world's up when snapped, the
    part's own up otherwise) and ``axes`` the lateral directions the side poses use."""

    R: NDArray[np.float64]
    a: NDArray[np.float64]
    c: NDArray[np.float64]
    hand: str
    fwd: NDArray[np.float64]
    side_dir: NDArray[np.float64]
    k_up: int
    lateral: list[int]
    symmetric: bool
    world: bool
    U: NDArray[np.float64]
    round_section: bool
    eps: Any
    axes: dict[int, NDArray[np.float64]]
    wrist_to_palm: float
    back: float

    @classmethod
    def build(cls, rotation: ArrayLike, scale: ArrayLike, centre: ArrayLike, *, hand: str,
              up: ArrayLike, view: ArrayLike, symmetric: bool | None, eps: ArrayLike | None,
              wrist_to_palm: float, pregrasp_distance: float) -> _PartFrame:
        """The frame of :func:`grasp_poses`'s arguments, checked."""
        R = check_rotation(rotation)
        a = np.asarray(scale, dtype=np.float64)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or np.any(a <= 0.0):
            raise ValueError(f"scale must be three positive lengths in metres, got "
                             f"{a.tolist()}")
        c = _check_vector(centre, "centre")
        check_hand(hand)
        up_v = _unit(_check_vector(up, "up"), "up")
        fwd = _check_vector(view, "view")
        fwd = _unit(fwd - (fwd @ up_v) * up_v, "view (horizontal part)")
        right = _cross(fwd, up_v)  # the robot's right: +x view, z up -> -y
        d = _check_positive(wrist_to_palm, "wrist_to_palm")
        back = _check_positive(pregrasp_distance, "pregrasp_distance")
        k_up = int(np.argmax(np.abs(R.T @ up_v)))
        u = R[:, k_up] * (1.0 if R[:, k_up] @ up_v >= 0.0 else -1.0)
        # The paper's local x and y, ordered so that a_x <= a_y: the hand spans the
        # thinner side.
        lateral = sorted((k for k in range(3) if k != k_up), key=lambda k: (a[k], k))
        if symmetric is None:
            la, lb = a[lateral[0]], a[lateral[1]]
            symmetric = bool(max(la, lb) / min(la, lb) <= SCALE_ALIKE_RATIO)
        # With the exponents the poses are snapped to the world (module docstring): U is
        # the world's up, the part's axes are projected on the horizontal plane, and the
        # distances are read off the superquadric surface along the rays from its centre.
        world = eps is not None
        U = up_v if world else u
        round_section = False
        if world and symmetric and k_up == 2:
            e2 = float(np.asarray(eps, dtype=np.float64)[1])
            round_section = C.ROUND_SECTION_E2[0] <= e2 <= C.ROUND_SECTION_E2[1]
        axes = {k: (_unit(R[:, k] - (R[:, k] @ U) * U, "direction") if world else R[:, k])
                for k in lateral}
        return cls(R, a, c, hand, fwd, right if hand == "right" else -right, k_up, lateral,
                   symmetric, world, U, round_section, eps, axes, d, back)

    def span(self, direction: NDArray, k: int | None) -> float:
        """Centre-to-surface distance along a unit direction (object frame, m)."""
        if not self.world:
            return float(self.a[k])  # along the part's own axis k
        from graspkb.decomposition.superquadric import inside_outside

        F = float(inside_outside((self.R.T @ direction)[None, :], self.a, self.eps)[0])
        return F ** (-float(np.asarray(self.eps, dtype=np.float64)[0]) / 2.0)  # homogeneous

    def flat(self, v: NDArray) -> NDArray:
        """``v`` projected on the plane across ``U``, unit."""
        return _unit(v - (v @ self.U) * self.U, "direction")

    def pose(self, approach: str, variant: str | None, w: NDArray, depth: float,
             f: NDArray, width: float) -> HandPose:
        """The hand pose approaching along ``-w`` with the fingers along ``f``: the palm
        centre ``depth`` (m) from the centre along ``w``, the pre-grasp backed off along
        ``w``, away from the part."""
        T = object_T_hand_from_axes(self.c + depth * w, -w, f, self.wrist_to_palm)
        P = T.copy()
        P[:3, 3] += self.back * w
        return HandPose(approach, variant, T, P, -w, float(depth), float(width))

    def top_pose(self) -> HandPose:
        """From above, the fingers along the part's thinner lateral side (away from the
        robot)."""
        f = self.flat(self.fwd) if self.round_section else _toward(self.axes[self.lateral[0]],
                                                                   self.fwd)
        return self.pose("top", None, self.U, self.span(self.U, self.k_up), f,
                         2.0 * self.span(f, self.lateral[0]))

    def side_poses(self) -> list[HandPose]:
        """From the side, thumb up: the hand's side (and the robot's front when the part
        is symmetric)."""
        lateral, side_dir, fwd = self.lateral, self.side_dir, self.fwd
        chosen: list[tuple[NDArray, int | None]] = []
        if self.round_section:  # any lateral direction is a face: exactly the robot's
            chosen = [(self.flat(side_dir), None), (self.flat(-fwd), None)]
        elif self.symmetric:  # the faces closest to the hand's side and to the robot
            for target in (side_dir, -fwd):
                k = max(lateral, key=lambda k: abs(self.axes[k] @ target))
                w = _toward(self.axes[k], target)
                if not any(np.allclose(w, v) for v, _ in chosen):
                    chosen.append((w, k))
        else:
            # Eq. 33 approaches along the local y (the longer lateral axis), signed towards
            # the robot's half space on the hand's side.
            chosen = [(_toward(self.axes[lateral[1]], side_dir - fwd), lateral[1])]
        poses = []
        for w, k_w in chosen:
            k_f = None if k_w is None else (lateral[0] if k_w == lateral[1] else lateral[1])
            f = _cross(self.U, w) if self.hand == "right" else _cross(w, self.U)  # thumb up
            poses.append(self.pose("side", _variant(w, side_dir, fwd, self.hand), w,
                                   self.span(w, k_w), f, 2.0 * self.span(f, k_f)))
        return poses


def _toward(v: NDArray, target: NDArray) -> NDArray:
    """``v`` or ``-v``, whichever points to ``target``'s side."""
    return v if v @ target >= -1e-9 else -v


def _variant(w: NDArray, side_dir: NDArray, fwd: NDArray, hand: str) -> str:
    """Name a side approach by where the palm is, seen from the robot."""
    if abs(w @ side_dir) >= abs(w @ fwd):
        return hand if w @ side_dir > 0.0 else ("left" if hand == "right" else "right")
    return "front" if w @ fwd < 0.0 else "back"


