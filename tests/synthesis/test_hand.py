import numpy as np
import pytest

from graspkb.kb import constants
from graspkb.kb.vocabulary import GRASP_IDS, grasp
from graspkb.synthesis.hand import HandModel, mean_squared_fingertip_distance


@pytest.fixture(scope="module")
def hand() -> HandModel:
    return HandModel("right")


def test_joint_layout_follows_the_shadow_hand(hand):
    names = hand.joint_names
    assert len(names) == 22
    assert names[:5] == ("thumb_rot", "thumb_abd", "thumb_hub", "thumb_mcp", "thumb_ip")
    assert names[5:9] == ("index_abd", "index_mcp", "index_pip", "index_dip")
    assert names[17:] == ("little_cmc", "little_abd", "little_mcp", "little_pip", "little_dip")
    assert hand.joint_limits["index_pip"] == (0.0, 1.571)
    assert hand.joint_limits["index_abd"] == (-0.349, 0.349)
    assert hand.wrist_to_palm == constants.HAND_WRIST_TO_PALM


def test_flat_hand_fingertips_by_hand(hand):
    tips = hand.fingertip_poses(hand.neutral_posture())
    # middle knuckle 0.0325 + 0.099 = 0.1315 above the wrist, then 0.045 + 0.025 + 0.026
    # of finger minus the 0.009 pad radius: tip sphere centre at z = 0.2185.
    np.testing.assert_allclose(tips["middle"][:3, 3], [0.011, 0.0, 0.2185], atol=1e-9)
    # every fingertip points along +z with its pad facing the palm side (-y)
    for f in ("index", "middle", "ring"):
        np.testing.assert_allclose(tips[f][:3, :3], np.eye(3), atol=1e-12)


def test_mcp_flexion_curls_towards_the_palm(hand):
    q = hand.as_vector({"index_mcp": np.pi / 2})
    tip = hand.fingertip_poses(q)["index"][:3, 3]
    # knuckle at (0.033, 0, 0.1275); the straight finger (0.087 to the tip centre) now
    # points along -y, the palm's normal.
    np.testing.assert_allclose(tip, [0.033, -0.087, 0.1275], atol=1e-9)


def test_batched_fk_equals_one_at_a_time(hand, rng):
    q = rng.uniform(hand.lower, hand.upper, size=(4, 3, 22))
    batched = hand.fingertip_poses(q)
    for i in range(4):
        for j in range(3):
            one = hand.fingertip_poses(q[i, j])
            for f in one:
                np.testing.assert_allclose(batched[f][i, j], one[f], atol=1e-12)


def test_left_hand_is_the_mirror_image(hand, rng):
    left = HandModel("left")
    q = rng.uniform(hand.lower, hand.upper, size=(5, 22))
    M = np.diag([-1.0, 1.0, 1.0])
    for f, T in hand.fingertip_poses(q).items():
        L = left.fingertip_poses(q)[f]
        np.testing.assert_allclose(L[:, :3, 3], T[:, :3, 3] @ M, atol=1e-12)
        np.testing.assert_allclose(L[:, :3, :3], M @ T[:, :3, :3] @ M, atol=1e-12)
    assert left.fingertip_poses(left.neutral_posture())["thumb"][0, 3] < 0


def test_grasp_posture_matches_the_aperture(hand):
    for gid in ("g1", "g11", "g24", "g27", "g16"):
        lo, hi = hand.min_aperture(gid), hand.max_aperture(gid)
        for width in np.linspace(lo + 0.005, hi - 0.005, 4):
            q = hand.grasp_posture(gid, width)
            assert abs(float(hand.aperture(gid, q)) - width) < 0.002
    # wider objects need a more open hand
    assert hand.grasp_posture("g3", 0.08)[6] < hand.grasp_posture("g3", 0.04)[6]


def test_postures_follow_the_taxonomy(hand):
    # tip pinch (g24): only thumb and index close; the other fingers do not move
    dq = hand.closing_synergy("g24")
    for f in ("middle", "ring", "little"):
        assert np.all(dq[list(hand.finger_joints[f])] == 0.0)
    assert np.any(dq[list(hand.finger_joints["index"])] > 0)
    assert hand.active_fingers("g24") == ("thumb", "index")
    # fixed hook (g15): the thumb takes no part
    assert "thumb" not in hand.active_fingers("g15")
    for gid in GRASP_IDS:
        q_open = hand.pregrasp_posture(gid)
        assert np.all(q_open >= hand.lower) and np.all(q_open <= hand.upper)
        assert hand.max_aperture(gid) > hand.min_aperture(gid)


def test_mean_squared_fingertip_distance_differs_between_types(hand):
    dv = {g: float(mean_squared_fingertip_distance(hand.fingertip_poses(
        hand.grasp_posture(g, 0.03)))) for g in ("g1", "g24", "g16", "g17")}
    assert len({round(v, 6) for v in dv.values()}) == 4
    # a wrap closes all fingers together: smaller spread than a tip pinch
    assert dv["g1"] < dv["g24"]


def test_mean_squared_fingertip_distance_by_hand():
    tips = {f: np.zeros(3) for f in ("thumb", "index", "middle", "ring", "little")}
    tips["thumb"] = np.array([0.1, 0.0, 0.0])
    # four thumb pairs at 0.1 m, three finger pairs at 0: D_v = 4 * 0.01 / 7
    assert mean_squared_fingertip_distance(tips) == pytest.approx(0.04 / 7)


def test_validators(hand):
    with pytest.raises(ValueError, match="side must be"):
        HandModel("middle")
    with pytest.raises(ValueError, match="scale must be"):
        HandModel("right", scale=0.0)
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 22\)"):
        hand.fingertip_poses(np.zeros(5))
    with pytest.raises(ValueError, match="unknown joint names"):
        hand.fingertip_poses({"index_knuckle": 0.1})
    with pytest.raises(ValueError, match="aperture must be"):
        hand.grasp_posture("g1", -0.01)
    with pytest.raises(ValueError, match="unknown grasp type"):
        hand.pregrasp_posture("g34")


def test_wraps_are_limited_by_the_thumb_base_and_the_knuckles(hand):
    # far side at most a finger radius past the index knuckle (0.1275 + 0.010), near side
    # clear of the thumb base (0.0325 + 0.029 + 0.010 + 0.003): 0.063 m
    assert hand.wrap_max_aperture == pytest.approx(0.063)
    assert hand.max_aperture("g3") == pytest.approx(0.063)
    assert hand.max_aperture("g27") > 0.1  # pad grasps are not wraps


def test_hand_sizes_come_from_the_constants():
    # kb.constants is the one source of the hand's sizes: the palm box and the fingers of
    # the model are the feasibility volume's (palm 8.8 x 2.2 x 9.5 cm, fingers 9.6 cm).
    for scale in (1.0, 1.1):
        hand = HandModel("right", scale)
        palm = next(link for link in hand.links if link.name == "palm")
        np.testing.assert_allclose(palm.size, np.array([constants.HAND_PALM_WIDTH,
                                                        constants.HAND_THICKNESS,
                                                        constants.HAND_PALM_LENGTH]) * scale)
        assert palm.link_T_shape[2, 3] == pytest.approx(hand.wrist_to_palm)  # centred there
        assert hand.tip_radius == pytest.approx(constants.FINGERTIP_RADIUS * scale)
    assert constants.HAND_FINGER_LENGTH == pytest.approx(0.096)
    hand = HandModel("right")
    tips = hand.link_poses(hand.neutral_posture())
    # straight index: knuckle to the fingertip pad's far end = the finger length
    knuckle = tips["index_knuckle"][2, 3]
    assert tips["index_tip"][2, 3] + hand.tip_radius - knuckle == pytest.approx(
        constants.HAND_FINGER_LENGTH)


def test_chains_name_the_links_they_join(hand):
    # each chain runs from the palm to the distal link, and distal_T_tip places the pad
    # 0.026 - 0.009 = 0.017 m along the index's distal phalanx
    chain = hand.chains["index"]
    assert chain.joints[0].parent == "palm" and chain.joints[-1].child == "index_distal"
    np.testing.assert_allclose(chain.distal_T_tip[:3, 3], [0.0, 0.0, 0.017], atol=1e-12)
    assert [j.name for c in hand.chains.values() for j in c.joints] == list(hand.joint_names)


def test_grasp_centres_batched_are_the_one_at_a_time_numbers_bit_for_bit():
    """The alignment computes every candidate's holding point in one batch; it must be the
    very numbers of a batch of one (a palm, a pad and a side grasp, both hands, apertures
    from closed to wider than the hand opens), and for a pad grasp the midpoint of the thumb
    pad and the VF2 pads of the closed posture."""
    widths = np.array([0.0, 0.004, 0.03, 0.05, 0.071, 0.12, 0.2])
    hand = HandModel("right")
    for w in (0.03, 0.05):
        poses = hand.link_poses(hand.grasp_posture("g27", w))  # quadpod: pad opposition
        vf2 = np.mean([poses[f"{f}_tip"][:3, 3] for f in grasp("g27").vf2], axis=0)
        assert np.allclose(hand.grasp_centre("g27", w), (poses["thumb_tip"][:3, 3] + vf2) / 2,
                           atol=1e-12)
    for side in ("right", "left"):
        hand = HandModel(side)
        for gid in ("g3", "g27", "g16"):
            one_by_one = np.array([hand.grasp_centre(gid, w) for w in widths])
            assert np.array_equal(hand.grasp_centres(gid, widths), one_by_one)
        mixed = ["g3", "g27", "g16", "g27", "g1", "g8", "g3"]  # one grasp type per width
        one_by_one = np.array([hand.grasp_centre(g, w) for g, w in zip(mixed, widths, strict=True)])
        assert np.array_equal(hand.grasp_centres(mixed, widths), one_by_one)
    with pytest.raises(ValueError, match="one grasp type per aperture, got 2 for 7"):
        hand.grasp_centres(["g3", "g27"], widths)
