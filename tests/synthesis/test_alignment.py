"""``synthesis.alignment``: the planner's shift of a grasp onto its part, and the table."""

import numpy as np
import pytest

from graspkb.kb import constants as C
from graspkb.synthesis.alignment import align_grasp, lowest_points
from graspkb.synthesis.hand import HandModel


def _side_grasp(height):
    """Palm facing +x onto a block's -x face at `height` (m), fingers along +y, thumb up."""
    R = np.column_stack([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.array([-0.02, 0.0, height]) - C.HAND_WRIST_TO_PALM * R[:, 2]
    pre = T.copy()
    pre[0, 3] -= C.PREGRASP_DISTANCE
    return T, pre


def test_lowest_points_follow_the_wrist():
    # the same open hand 1 cm higher has its lowest point 1 cm higher, whatever the grasp
    hand = HandModel("right")
    T, _ = _side_grasp(0.05)
    up = T.copy()
    up[2, 3] += 0.01
    for grasp in ("g1", "g3", "g14", "g27"):
        low, high = lowest_points(hand, grasp, np.stack([T, up]))
        assert high - low == pytest.approx(0.01, abs=1e-12)


def test_an_aligned_side_grasp_clears_the_table_and_says_how_far_it_was_raised():
    # A side pinch on a block 3 cm tall (centre 1.5 cm up): centred on it, the open hand
    # would reach below the table; both poses go up together until it clears it by
    # SIM_TABLE_CLEARANCE.
    hand = HandModel("right")
    T, pre = _side_grasp(0.015)
    centre = np.array([0.0, 0.0, 0.015])
    G, P, raised = align_grasp(hand, "g9", 0.04, T, pre, np.eye(4), part_centre=centre)
    assert raised > 0.0
    low = lowest_points(hand, "g9", np.stack([G, P]))
    assert low.min() == pytest.approx(C.SIM_TABLE_CLEARANCE, abs=1e-12)
    assert np.allclose(P[:3, 3] - G[:3, 3], pre[:3, 3] - T[:3, 3])  # the same approach
    assert np.allclose(G[:3, :3], T[:3, :3])  # a translation only
    # without the raise, the holding point of g9 is on the centre across the palm (hand x)
    # and along the fingers (hand z)
    in_hand = G[:3, :3].T @ (centre + [0.0, 0.0, raised] - G[:3, 3])
    assert in_hand[[0, 2]] == pytest.approx(hand.grasp_centre("g9", 0.04)[[0, 2]], abs=1e-12)
