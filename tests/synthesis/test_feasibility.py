"""Feasibility rules: top on standing parts, side-only grasps, aperture, table."""

from __future__ import annotations

import numpy as np
import pytest

from kb import constants as C
from synthesis.feasibility import (
    aperture_limits,
    check_aperture,
    check_side_only,
    check_table,
    check_top_on_standing,
    hand_volume_points,
)
from synthesis.poses import grasp_poses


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
