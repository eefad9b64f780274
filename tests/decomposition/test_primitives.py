import pytest

from graspkb.decomposition.primitives import classify_primitive, scale_pattern
from graspkb.kb.vocabulary import PRIMITIVES

# Scales that realise each scale rule of DESIGN.md (ratios 1.0 / 1.5 / 2.0).
_SCALES = {
    "all_differ": (0.02, 0.03, 0.06),
    "two_alike": (0.03, 0.03, 0.06),
    "all_alike": (0.03, 0.03, 0.03),
    "not_all_alike": (0.02, 0.03, 0.06),
    "any": (0.02, 0.03, 0.06),
}


@pytest.mark.parametrize("prim", PRIMITIVES, ids=lambda p: p.id)
def test_each_prototype_is_named(prim):
    pid, margin = classify_primitive(_SCALES[prim.scales], prim.eps)
    assert pid == prim.id
    assert margin > 0


def test_scale_patterns_at_the_1_2_ratio():
    assert scale_pattern((1.0, 1.2, 1.2)) == "all_alike"
    assert scale_pattern((1.0, 1.21, 1.21)) == "two_alike"
    assert scale_pattern((1.0, 1.15, 1.3)) == "two_alike"  # not transitive
    assert scale_pattern((1.0, 1.3, 1.7)) == "all_differ"


def test_box_group_split_by_scales():
    assert classify_primitive((0.05, 0.05, 0.05), (0.2, 0.15))[0] == "cube"
    assert classify_primitive((0.05, 0.05, 0.1), (0.2, 0.15))[0] == "cuboid"
    assert classify_primitive((0.03, 0.05, 0.1), (0.2, 0.15))[0] == "box"
    assert classify_primitive((0.05, 0.052, 0.055), (0.9, 1.1))[0] == "sphere"
    assert classify_primitive((0.05, 0.05, 0.1), (0.9, 1.1))[0] == "ellipsoid"


def test_margin_is_distance_difference():
    # (0.3, 0.3) is equidistant (0.283) from (0.1, 0.1) and (0.5, 0.5): margin 0, ambiguous.
    pid, margin = classify_primitive((0.02, 0.03, 0.06), (0.3, 0.3))
    assert pid in ("box", "rounded_box") and margin == pytest.approx(0.0, abs=1e-12)
    # (0.1, 0.8): cylinder at 0.2, rounded box at hypot(0.4, 0.3) = 0.5 -> margin 0.3.
    pid, margin = classify_primitive((0.02, 0.03, 0.06), (0.1, 0.8))
    assert pid == "cylinder" and margin == pytest.approx(0.3)


def test_classify_rejects_bad_input():
    with pytest.raises(ValueError, match="three positive numbers"):
        classify_primitive((0.1, 0.0, 0.1), (1, 1))
    with pytest.raises(ValueError, match=r"two positive numbers \(e1, e2\)"):
        classify_primitive((0.1, 0.1, 0.1), (1, 1, 1))
