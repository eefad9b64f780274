"""Feasibility rules: top on standing parts, side-only grasps, aperture, table, reach."""

from __future__ import annotations

import numpy as np
import pytest

from graspkb.kb import constants as C
from graspkb.synthesis.feasibility import (
    aperture_limits,
    check_aperture,
    check_candidate,
    check_reach,
    check_side_only,
    check_table,
    check_top_on_standing,
    hand_volume_points,
)
from graspkb.synthesis.poses import grasp_poses


def test_no_top_approach_to_middle_or_bottom_of_standing_object():
    assert check_top_on_standing("top", "middle", vertical=True).startswith(
        "top approach to the middle part of a standing object")
    assert check_top_on_standing("top", "bottom", vertical=True) is not None
    assert check_top_on_standing("top", "top", vertical=True) is None
    assert check_top_on_standing("side", "middle", vertical=True) is None
    assert check_top_on_standing("top", "middle", vertical=False) is None


def test_medium_wrap_and_adducted_thumb_are_side_only():
    assert "limited to side approaches" in check_side_only("top", "g3")
    assert check_side_only("top", "g4") is not None
    assert check_side_only("side", "g3") is None
    assert check_side_only("top", "g1") is None


def test_aperture_rule_uses_the_grasp_range():
    lo, hi = aperture_limits("g1")
    assert 0.0 <= lo < hi
    assert check_aperture("g1", (lo + hi) / 2) is None
    assert "exceeds the g1 (large diameter) aperture" in check_aperture("g1", hi + 0.01)
    # Pinches need thin parts: a tip pinch holds at most MAX_APERTURE_PINCH.
    assert aperture_limits("g24")[1] <= C.MAX_APERTURE_PINCH < hi
    assert "exceeds the g24 (tip pinch) aperture 5.0 cm" in check_aperture("g24", 0.06)
    # lengths that round alike at one decimal get two ("8.5 cm is below the closure 8.5 cm")
    from graspkb.synthesis.feasibility import _two_lengths_cm

    assert _two_lengths_cm(0.0848, 0.0852) == ("8.48", "8.52")
    assert _two_lengths_cm(0.082, 0.085) == ("8.2", "8.5")
    assert _two_lengths_cm(0.08480, 0.08484) == ("8.480", "8.484")


def test_reach_rule_needs_the_part_top_above_the_fingertip_radius():
    from graspkb.synthesis.hand import HandModel

    r = HandModel("right").tip_radius  # 9 mm
    assert check_reach("top", 0.005) == (
        "part top 5.0 mm above the table, below the fingertips' 9 mm radius: they cannot "
        "reach its sides from the top")
    assert check_reach("top", r) is None and check_reach("top", 0.02) is None
    assert check_reach("side", 0.005) is None  # the table rule judges side grasps
    # in check_candidate, after rule 1 and before the others (a coin lying on the table)
    top = grasp_poses(np.eye(3), [0.012, 0.012, 0.001], [0, 0, 0], approaches=("top",),
                      symmetric=False)[0]
    T = np.eye(4)
    T[2, 3] = 0.001
    common = dict(approach="top", region="whole", vertical=False, grasp_id="g24",
                  width=top.width, object_T_grasp=top.object_T_grasp,
                  object_T_pregrasp=top.object_T_pregrasp, input_T_object=T)
    assert check_candidate(**common, part_top=0.002).startswith("part top 2.0 mm")
    assert check_candidate(**common) != check_candidate(**common, part_top=0.002)


def test_hand_volume_points_span_palm_and_fingers():
    pts = hand_volume_points(np.eye(4), wrist_to_palm=0.08)
    assert pts.shape == (90, 3)
    assert np.isclose(pts[:, 0].min(), -C.HAND_PALM_WIDTH / 2)
    assert np.isclose(pts[:, 2].max(), 0.08 + C.HAND_PALM_LENGTH / 2 + C.HAND_FINGER_LENGTH)
    assert np.isclose(pts[:, 1].max(), C.HAND_THICKNESS)


def test_table_rule_on_a_low_side_grasp():
    # A side grasp centred 2 cm above the table: the palm (8.8 cm wide, vertical) goes below.
    (side,) = grasp_poses(np.eye(3), [0.03, 0.05, 0.02], [0, 0, 0], approaches=("side",),
                          symmetric=False)
    pts = hand_volume_points(side.object_T_grasp)
    input_T_object = np.eye(4)
    input_T_object[2, 3] = 0.02
    reason = check_table(pts, input_T_object)
    assert reason == f"hand goes {(C.HAND_PALM_WIDTH / 2 - 0.02) * 100:.1f} cm below the table"
    input_T_object[2, 3] = 0.05
    assert check_table(pts, input_T_object) is None


def test_validators():
    with pytest.raises(ValueError, match=r"object_T_hand must have shape \(4, 4\)"):
        hand_volume_points(np.eye(3))
    with pytest.raises(ValueError, match="unknown grasp type 'g34'"):
        check_aperture("g34", 0.01)


def test_batched_pose_check_words_each_pose_as_the_single_one():
    from graspkb.decomposition import Superquadric
    from graspkb.synthesis.feasibility import check_pose, check_poses

    poses = grasp_poses(np.eye(3), [0.03, 0.05, 0.02], [0, 0, 0], symmetric=True)
    assert [(p.approach, p.variant) for p in poses] == [("top", None), ("side", "right"),
                                                        ("side", "front")]
    # a box where the top pre-grasp's fingers are (10 cm up, 10 cm along +x)
    box = Superquadric(np.array([0.03, 0.03, 0.02]), (0.1, 0.1), np.array([0.1, 0.0, 0.13]))
    G = [p.object_T_grasp for p in poses]
    P = [p.object_T_pregrasp for p in poses]
    input_T_object = np.eye(4)
    for height, expected in ((0.05, ("collides", None, None)),
                             (0.03, ("collides", "below", "below"))):
        input_T_object[2, 3] = height  # the part's centre this high above the table
        batched = check_poses(G, P, input_T_object, [("top", box)])
        single = [check_pose(g, q, input_T_object, [("top", box)])
                  for g, q in zip(G, P, strict=True)]
        assert batched == single
        for reason, word in zip(batched, expected, strict=True):
            assert (reason is None) if word is None else (word in reason)
    assert batched[0].startswith("hand collides with the top part (")
    assert batched[0].endswith(" of 90 hand points) at the pre-grasp")
    assert batched[1] == "hand goes 1.4 cm below the table at the grasp"
    assert check_poses([], [], input_T_object) == []


def test_the_rules_come_in_one_order_standing_reach_side_only_pose_aperture():
    from graspkb.kb import constants as C
    from graspkb.kb.vocabulary import GRASP_IDS
    from graspkb.synthesis.feasibility import judge_grasps

    side_only = GRASP_IDS.index(sorted(C.SIDE_ONLY_GRASPS)[0])
    other = next(i for i, g in enumerate(GRASP_IDS) if g not in C.SIDE_ONLY_GRASPS)
    below = "hand goes 1.0 cm below the table at the grasp"
    v = judge_grasps(approach="top", region="top", vertical=False, width=5.0,
                     pose_reason=below)
    assert "limited to side approaches" in v.reason(side_only)   # rule 2 before 4-5
    assert v.reason(other) == below                              # rules 4-5 before 3
    assert not v.feasible.any()
    v = judge_grasps(approach="top", region="middle", vertical=True, width=5.0,
                     pose_reason=below, part_top=0.001)
    assert v.reason(side_only).startswith("top approach to the middle part")  # rule 1 first
    v = judge_grasps(approach="top", region="top", vertical=False, width=5.0,
                     pose_reason=below, part_top=0.001)
    assert "cannot reach its sides" in v.reason(side_only)       # rule 6 before 2
    v = judge_grasps(approach="side", region="top", vertical=True, width=5.0,
                     pose_reason=None)
    assert "exceeds" in v.reason(other) and v.reason(side_only) is not None  # rule 3
    assert not v.feasible.any()
