"""Aligning a grasp on its part before it is executed (core Section 6.2).

The synthesis poses put the palm centre on the part's surface (core Eq. 35). Where a grasp
type holds the object (its fingertips' meeting point for pad and side opposition, just
below the knuckles for palm opposition) depends on the type; :func:`aligned_poses` shifts
the hand in its own frame so that that point coincides with the part centre, the execution
offset the core paper's Section 6.2 found necessary on the real robot, and raises both
poses until the open hand clears the table.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from graspkb.kb import constants as C
from graspkb.kb.vocabulary import grasp as grasp_type
from graspkb.synthesis.hand import PALM_THICKNESS, HandModel
from graspkb.synthesis.sim.spec import GraspSpec

if TYPE_CHECKING:
    from graspkb.synthesis.sim.objects import SimObject

__all__ = ["aligned_poses", "alignment_shift", "check_offsets", "lowest_point"]


def alignment_shift(spec: GraspSpec, obj: SimObject, hand: HandModel) -> NDArray[np.float64]:
    """The translation (3,), hand frame, m, that puts the grasp type's holding point on
    the part centre (see :func:`aligned_poses`)."""
    centre_obj = obj.part_centres.get(spec.part or "")
    if spec.depth is not None:  # palm centre on the surface, part centre `depth` in front
        centre = hand.palm_centre + hand.palm_normal * spec.depth
    elif centre_obj is not None:
        grasp_T_object = np.linalg.inv(spec.object_T_grasp)
        centre = grasp_T_object[:3, :3] @ centre_obj + grasp_T_object[:3, 3]
    else:
        centre = hand.palm_centre + hand.palm_normal * (spec.aperture / 2)
    depth = float(-centre[1])
    holding = hand.grasp_centre(spec.grasp, spec.aperture).copy()
    # the front of the hand (palm, or the thumb's base capsule) on the part's surface; a
    # palm grasp keeps the part's near side clear of the thumb base, so the palm touches it
    margin = 0.002 * hand.scale
    if grasp_type(spec.grasp).opposition == "palm":
        holding[1] = -(depth + PALM_THICKNESS * hand.scale / 2 + margin)
    else:  # fingertips meet at the centre, unless that would push the hand into the part
        holding[1] = min(holding[1], -(depth + hand.palm_clearance + margin))
    return centre - holding


def check_offsets(spec: GraspSpec, obj: SimObject, hand: HandModel) -> None:
    """Refuse a grasp whose pose is not of this object.

    Raises
    ------
    ValueError
        The alignment would move it more than ``SIM_MAX_POSE_OFFSET`` onto its part, or
        its pre-grasp lies that far from it (a grasp 100 m away would otherwise be
        re-centred on the part, and lift).
    """
    shift = float(np.linalg.norm(alignment_shift(spec, obj, hand)))
    if shift > C.SIM_MAX_POSE_OFFSET:
        raise ValueError(f"grasp {spec.rank} ({spec.grasp}) lies {shift:.3g} m from the centre "
                         f"of its part {spec.part!r}, more than the {C.SIM_MAX_POSE_OFFSET:g} m "
                         "execution aligns: its pose is not of this object (query it again)")
    approach = float(np.linalg.norm(spec.object_T_pregrasp[:3, 3]
                                    - spec.object_T_grasp[:3, 3]))
    if approach > C.SIM_MAX_POSE_OFFSET:
        raise ValueError(f"grasp {spec.rank} ({spec.grasp}): its pre-grasp lies {approach:.3g} "
                         f"m from the grasp, more than {C.SIM_MAX_POSE_OFFSET:g} m (the synthesis "
                         f"puts it {C.PREGRASP_DISTANCE:g} m back)")


def aligned_poses(spec: GraspSpec, obj: SimObject, hand: HandModel,
                  world_T_object: NDArray[np.float64]
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World pre-grasp and grasp wrist poses (4, 4) with the grasp type's holding point on
    the part centre, raised clear of the table."""
    world_T_grasp = world_T_object @ spec.object_T_grasp
    world_T_pre = world_T_object @ spec.object_T_pregrasp
    shift = np.eye(4)
    shift[:3, 3] = alignment_shift(spec, obj, hand)
    world_T_pre, world_T_grasp = world_T_pre @ shift, world_T_grasp @ shift
    # The shift can undo the synthesis' table offset (core Section 6.2): a side pad grasp's
    # fingertips meet on the thumb side, so centring them lowers the little finger's side
    # of the hand by centimetres. Raise both poses until the open hand clears the table.
    q_open = hand.pregrasp_posture(spec.grasp)
    low = min(lowest_point(hand, T, q_open) for T in (world_T_pre, world_T_grasp))
    if low < C.SIM_TABLE_CLEARANCE:
        world_T_pre, world_T_grasp = world_T_pre.copy(), world_T_grasp.copy()
        world_T_pre[2, 3] += C.SIM_TABLE_CLEARANCE - low
        world_T_grasp[2, 3] += C.SIM_TABLE_CLEARANCE - low
    return world_T_pre, world_T_grasp


def lowest_point(hand: HandModel, world_T_hand: NDArray[np.float64],
                 q: NDArray[np.float64]) -> float:
    """Lowest world z (m) of the hand's collision shapes in posture q (rad) at a wrist
    pose (4, 4)."""
    poses = hand.link_poses(q)
    low = np.inf
    for link in hand.links:
        if link.shape == "none":
            continue
        T = world_T_hand @ poses[link.name] @ link.link_T_shape
        if link.shape == "box":
            half = np.asarray(link.size) / 2
            z = T[2, 3] - float(np.abs(T[2, :3]) @ half)
        elif link.shape == "capsule":
            r, length = link.size
            z = T[2, 3] - abs(T[2, 2]) * length / 2 - r
        else:
            z = T[2, 3] - link.size[0]
        low = min(low, float(z))
    return low
