"""Aligning a grasp on its part: the synthesis step that makes a listed pose hold (issue 17).

The synthesis poses put the palm centre on the part's surface (core Eq. 35). Where a grasp
type holds the object — its fingertips' meeting point for pad and side opposition, just
below the knuckles for palm opposition (:meth:`~synthesis.hand.HandModel.grasp_centre`) —
depends on the type; :func:`align_grasp` shifts the hand in its own frame so that that point
coincides with the part centre, the execution offset the core paper's Section 6.2 found
necessary on the real robot, and then raises the pre-grasp and grasp poses together until
the open hand clears the table (the shift can undo the synthesis' table offset: a side pad
grasp's fingertips meet on the thumb side, so centring them lowers the little finger's side
of the hand by centimetres).

The planner applies it to every candidate (:func:`align_candidates`), so the grasp list's
``object_T_grasp`` and ``object_T_pregrasp`` are the aligned poses, and the simulation
executes exactly those (``lift`` includes the table raise). It used to be applied inside
the simulation, which then ran a pose the list did not hold (7.3 cm from it for the demo's
first grasp).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.kb.vocabulary import grasp as grasp_type
from graspkb.synthesis.hand import PALM_THICKNESS, HandModel

__all__ = ["align_candidates", "align_grasp", "alignment_shift", "lowest_points"]

SURFACE_MARGIN = 0.002  # m (times the hand's scale) between the hand's front and the part
_SHAPES: dict[tuple[str, float, str], dict[str, Any]] = {}


def alignment_shift(hand: HandModel, grasp: str, aperture: float,
                    centre: NDArray[np.float64],
                    holding: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """The translation (3,), hand frame, m, that puts the grasp type's holding point on
    the part centre.

    Parameters
    ----------
    hand : HandModel
    grasp : str
        Grasp type id.
    aperture : float
        The part's width across the grasp (m).
    centre : ndarray, shape (3,)
        The part centre in the hand frame of the unaligned grasp pose (m).
    holding : ndarray, shape (3,), optional
        ``hand.grasp_centre(grasp, aperture)`` when the caller has it already (a batch of
        candidates: :meth:`HandModel.grasp_centres`).
    """
    depth = float(-centre[1])
    holding = (hand.grasp_centre(grasp, aperture) if holding is None
               else np.asarray(holding, dtype=np.float64)).copy()
    # the front of the hand (palm, or the thumb's base capsule) on the part's surface; a
    # palm grasp keeps the part's near side clear of the thumb base, so the palm touches it
    margin = SURFACE_MARGIN * hand.scale
    if grasp_type(grasp).opposition == "palm":
        holding[1] = -(depth + PALM_THICKNESS * hand.scale / 2 + margin)
    else:  # fingertips meet at the centre, unless that would push the hand into the part
        holding[1] = min(holding[1], -(depth + hand.palm_clearance + margin))
    return centre - holding


def _shape_table(hand: HandModel, grasp: str) -> dict[str, Any]:
    """The open pre-shape's collision shapes in the hand frame, grouped by kind (cached:
    one forward kinematics per hand and grasp type)."""
    key = (hand.side, float(hand.scale), grasp)
    if key in _SHAPES:
        return _SHAPES[key]
    poses = hand.link_poses(hand.pregrasp_posture(grasp))
    table: dict[str, list] = {"box": [], "box_half": [], "capsule": [], "capsule_rl": [],
                              "sphere": [], "sphere_r": []}
    for link in hand.links:
        if link.shape == "none":
            continue
        T = poses[link.name] @ link.link_T_shape
        if link.shape == "box":
            table["box"].append(T)
            table["box_half"].append(np.asarray(link.size) / 2)
        elif link.shape == "capsule":
            table["capsule"].append(T)
            table["capsule_rl"].append(link.size)
        else:
            table["sphere"].append(T)
            table["sphere_r"].append(link.size[0])
    out = {k: np.asarray(v, dtype=np.float64).reshape((len(v),) + np.shape(v[0]) if v else (0,))
           for k, v in table.items()}
    _SHAPES[key] = out
    return out


def lowest_points(hand: HandModel, grasp: str, world_T_hands: ArrayLike) -> NDArray[np.float64]:
    """Lowest world z (m) of the open hand's collision shapes at wrist poses (n, 4, 4).

    The hand is in the grasp type's open pre-shape (the posture it approaches with).
    Returns shape (n,).

    Parameters
    ----------
    hand : HandModel
        The hand whose collision shapes are measured.
    grasp : str
        The grasp type (``"g1"`` ... ``"g33"``) whose open pre-shape is posed.
    world_T_hands : array_like, shape (n, 4, 4) or (4, 4)
        The wrist poses (metres, world frame).

    Returns
    -------
    ndarray, shape (n,)
        The lowest point's z (metres, world frame) per pose.
    """
    W = np.asarray(world_T_hands, dtype=np.float64).reshape(-1, 4, 4)
    t = _shape_table(hand, grasp)
    low = np.full(len(W), np.inf)
    row = W[:, 2, :]  # (n, 4): the world z row of each wrist pose
    if len(t["box"]):
        z = np.einsum("nj,kjl->nkl", row, t["box"])
        low = np.minimum(low, (z[..., 3] - np.einsum("nkl,kl->nk", np.abs(z[..., :3]),
                                                      t["box_half"])).min(axis=1))
    if len(t["capsule"]):
        z = np.einsum("nj,kjl->nkl", row, t["capsule"])
        r, length = t["capsule_rl"][:, 0], t["capsule_rl"][:, 1]
        low = np.minimum(low, (z[..., 3] - np.abs(z[..., 2]) * length / 2 - r).min(axis=1))
    if len(t["sphere"]):
        z = np.einsum("nj,kjl->nkl", row, t["sphere"])
        low = np.minimum(low, (z[..., 3] - t["sphere_r"]).min(axis=1))
    return low


def align_grasp(hand: str | HandModel, grasp: str, aperture: float,
                object_T_grasp: ArrayLike, object_T_pregrasp: ArrayLike,
                world_T_object: ArrayLike, *, part_centre: ArrayLike | None = None,
                depth: float | None = None, holding: ArrayLike | None = None
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """The aligned grasp and pre-grasp wrist poses of one grasp, and the table raise.

    Parameters
    ----------
    hand : {"right", "left"} or HandModel
    grasp : str
        Grasp type id.
    aperture : float
        Width of the part across the grasp (m).
    object_T_grasp, object_T_pregrasp : array_like, shape (4, 4)
        The synthesis poses (palm centre on the part's surface), object frame, m.
    world_T_object : array_like, shape (4, 4)
        The object frame in the world (table z = 0), for the table clearance.
    part_centre : array_like, shape (3,), optional
        The part centre in the object frame (m).
    depth : float, optional
        Palm centre to part centre along the approach (m); used instead of
        ``part_centre`` when given (a hand-written grasp), else ``aperture / 2`` when
        neither is.
    holding : array_like, shape (3,), optional
        The grasp type's holding point for this aperture (hand frame, m), when computed
        already; else :meth:`HandModel.grasp_centre` computes it.

    Returns
    -------
    object_T_grasp, object_T_pregrasp : ndarray, shape (4, 4)
        Aligned, object frame (m).
    raised : float
        How far (m, world z) both were raised so that the open hand clears the table by
        ``SIM_TABLE_CLEARANCE``; 0 when not.
    """
    hand = hand if isinstance(hand, HandModel) else _hand_model(hand)
    G = np.asarray(object_T_grasp, dtype=np.float64)
    P = np.asarray(object_T_pregrasp, dtype=np.float64)
    W = np.asarray(world_T_object, dtype=np.float64)
    if depth is not None:  # palm centre on the surface, part centre `depth` in front
        centre = hand.palm_centre + hand.palm_normal * depth
    elif part_centre is not None:
        grasp_T_object = np.linalg.inv(G)
        centre = grasp_T_object[:3, :3] @ np.asarray(part_centre, dtype=np.float64) \
            + grasp_T_object[:3, 3]
    else:
        centre = hand.palm_centre + hand.palm_normal * (aperture / 2)
    shift = np.eye(4)
    shift[:3, 3] = alignment_shift(hand, grasp, aperture, centre,
                                   None if holding is None else np.asarray(holding))
    G, P = G @ shift, P @ shift
    low = float(lowest_points(hand, grasp, np.stack([W @ P, W @ G])).min())
    raised = max(C.SIM_TABLE_CLEARANCE - low, 0.0)
    if raised > 0:
        up = W[:3, :3].T @ np.array([0.0, 0.0, raised])  # world +z in the object frame
        G, P = G.copy(), P.copy()
        G[:3, 3] += up
        P[:3, 3] += up
    return G, P, raised


@lru_cache(maxsize=2)
def _hand_model(side: str) -> HandModel:
    """One model per hand, so that its postures are designed once per process."""
    return HandModel(side)


def align_candidates(candidates: Iterable[Any], model: Any, hand: str | HandModel
                     ) -> list[Any]:
    """The candidates with their poses aligned on their parts (:func:`align_grasp`).

    Parameters
    ----------
    candidates : iterable of GraspCandidate
    model : ObjectModel
        The decomposition they were synthesised on: its parts' centres and its
        ``input_T_object`` (the world frame, table z = 0).
    hand : {"right", "left"} or HandModel

    Returns
    -------
    list of GraspCandidate
        Copies whose ``object_T_grasp`` and ``object_T_pregrasp`` are aligned and whose
        ``lift`` includes the table raise.
    """
    hand_model = hand if isinstance(hand, HandModel) else _hand_model(hand)
    centres = {p.region: np.asarray(p.superquadric.translation, dtype=np.float64)
               for p in model.parts if p.superquadric is not None}
    world_T_object = np.asarray(model.input_T_object, dtype=np.float64)
    candidates = list(candidates)
    # one batched forward kinematics for every candidate instead of one each (the same
    # numbers: HandModel.grasp_centres)
    holdings = hand_model.grasp_centres([c.grasp for c in candidates],
                                        [float(c.aperture) for c in candidates])
    out = []
    for i, c in enumerate(candidates):
        G, P, raised = align_grasp(hand_model, c.grasp, float(c.aperture), c.object_T_grasp,
                                   c.object_T_pregrasp, world_T_object,
                                   part_centre=centres.get(c.part), holding=holdings[i])
        out.append(replace(c, object_T_grasp=G, object_T_pregrasp=P,
                           lift=float(c.lift) + raised))
    return out
