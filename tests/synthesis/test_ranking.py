"""Score factors and the rank-pool weight."""

from __future__ import annotations

import numpy as np
import pytest

from graspkb.synthesis.ranking import (
    aperture_fit,
    approach_term,
    lever_term,
    rank_pool_weight,
    score,
)


def test_rank_pool_weight_is_beta_posterior_mean_over_half():
    assert rank_pool_weight(0, 0) == 1.0
    assert rank_pool_weight(2, 0) == pytest.approx((3 / 4) / 0.5)  # 1.5
    assert rank_pool_weight(0, 2) == pytest.approx((1 / 4) / 0.5)  # 0.5
    assert rank_pool_weight(3, 1) == pytest.approx((4 / 6) / 0.5)
    assert rank_pool_weight(1, 0) > rank_pool_weight(0, 0) > rank_pool_weight(0, 1)


def test_score_is_the_product():
    assert score({"part": 0.5, "grasp": 0.2, "approach": 0.6, "rank_pool": 1.5}) == \
        pytest.approx(0.5 * 0.2 * 0.6 * 1.5)


def test_approach_term_per_task():
    assert approach_term("top") == 0.5
    assert approach_term("top", "pick_place") > approach_term("side", "pick_place")
    assert approach_term("side", "pick_pour") > approach_term("top", "pick_pour")


def test_aperture_fit_penalises_side_pad_grasps_of_wide_parts():
    # FIT_SIDE_PAD_WIDTH = (3.5, 6.5) cm, FIT_MIN = 0.3: linear in between
    assert aperture_fit("g27", "side", 0.035) == 1.0
    assert aperture_fit("g27", "side", 0.05) == pytest.approx(1 - 0.5 * 0.7)
    assert aperture_fit("g13", "side", 0.08) == pytest.approx(0.3)
    assert aperture_fit("g16", "side", 0.065) == pytest.approx(0.3)  # side opposition
    # palm opposition (wraps) and top approaches keep full weight
    assert aperture_fit("g3", "side", 0.06) == 1.0
    assert aperture_fit("g27", "top", 0.08) == 1.0


def test_lever_term_is_linear_to_the_floor():
    # FIT_LEVER_LENGTH = 0.2 m, FIT_MIN = 0.3: 1 - d / 0.2 * 0.7
    assert lever_term(0.0) == 1.0
    assert lever_term(0.1) == pytest.approx(0.65)
    assert lever_term(0.5) == pytest.approx(0.3)


def test_validators():
    with pytest.raises(ValueError, match="distance must be a finite length >= 0"):
        lever_term(float("nan"))
    with pytest.raises(ValueError, match="width must be a finite length >= 0"):
        aperture_fit("g27", "side", -0.01)
    with pytest.raises(ValueError, match="outcome counts must be >= 0"):
        rank_pool_weight(-1, 0)
    with pytest.raises(ValueError, match="Beta prior parameters must be > 0"):
        rank_pool_weight(1, 0, prior=(0.0, 1.0))
    with pytest.raises(ValueError, match="factor 'part' must be a finite number >= 0"):
        score({"part": -0.1})
    with pytest.raises(ValueError, match="unknown task 'juggle'"):
        approach_term("top", "juggle")
    with pytest.raises(ValueError, match="unknown approach 'bottom'"):
        approach_term("bottom")


def test_vectorised_fit_and_pool_weights_equal_the_scalar_ones():
    from graspkb.kb.vocabulary import GRASP_IDS
    from graspkb.synthesis.ranking import (
        aperture_fit,
        aperture_fit_all,
        rank_pool_weight,
        rank_pool_weights,
    )

    for approach in ("top", "side"):
        for width in (0.02, 0.05, 0.09):
            assert aperture_fit_all(approach, width).tolist() == pytest.approx(
                [aperture_fit(g, approach, width) for g in GRASP_IDS])
    # side pad grasps at 5 cm: 0.65 (the doctest); the palm grasps keep 1
    side = dict(zip(GRASP_IDS, aperture_fit_all("side", 0.05), strict=True))
    assert side["g27"] == pytest.approx(0.65) and side["g3"] == 1.0
    s, f = np.array([0.0, 2.0, 0.5]), np.array([0.0, 0.0, 1.5])
    assert rank_pool_weights(s, f).tolist() == pytest.approx(
        [rank_pool_weight(a, b) for a, b in zip(s, f, strict=True)])
    assert rank_pool_weights(s, f)[2] == pytest.approx(1.5 / 4.0 / 0.5)
    with pytest.raises(ValueError, match="finite and >= 0"):
        rank_pool_weights([-1.0], [0.0])
