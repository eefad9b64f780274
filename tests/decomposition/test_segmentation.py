import numpy as np
import pytest

from graspkb.decomposition.segmentation import major_axis, segment_gmm, segment_major_axis


def _box_grid(lx, ly, lz, n=11):
    """Regular grid filling an axis-aligned box centred at the origin (corners included)."""
    axes = [np.linspace(-s / 2, s / 2, n) for s in (lx, ly, lz)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def test_box_020_three_parts_at_quarters():
    # L = 0.20 m >= 0.07: B_t = B_b = 0.05 m -> top z >= 0.05, bottom z <= -0.05 (Eqs. 3-6).
    pts = _box_grid(0.03, 0.04, 0.20)
    seg = segment_major_axis(pts)
    assert seg.major_axis == 2 and seg.regions == ("top", "middle", "bottom")
    assert seg.length == pytest.approx(0.20)
    assert seg.bounds == pytest.approx((-0.05, 0.05))
    z = pts[:, 2]
    # grid z levels: -0.10, -0.08, ..., 0.10 -> top 0.06..0.10 (3 levels), middle -0.04..0.04
    # (5 levels), bottom -0.10..-0.06 (3 levels); 121 points per level.
    assert [len(i) for i in seg.indices] == [3 * 121, 5 * 121, 3 * 121]
    assert z[seg.region("top")].min() == pytest.approx(0.06)
    assert z[seg.region("bottom")].max() == pytest.approx(-0.06)
    assert np.all(np.abs(z[seg.region("middle")]) < 0.05)


def test_box_006_two_halves():
    # 0.05 <= L = 0.06 < 0.07: B_t = L/2 = 0.03 -> top z >= 0, bottom z < 0.
    pts = _box_grid(0.06, 0.02, 0.03, n=7)  # x levels -0.03, -0.02, ..., 0.03
    seg = segment_major_axis(pts)
    assert seg.major_axis == 0 and seg.regions == ("top", "bottom")
    x = pts[:, 0]
    assert np.all(x[seg.region("top")] >= 0) and np.all(x[seg.region("bottom")] < 0)
    assert [len(i) for i in seg.indices] == [4 * 49, 3 * 49]  # x = 0 goes to the top


def test_box_004_whole_with_central_band():
    # L = 0.04 < 0.05: one part; graspable band |y| <= L/4 = 0.01 about the centroid.
    pts = _box_grid(0.02, 0.04, 0.03, n=5)  # y levels -0.02, -0.01, 0, 0.01, 0.02
    seg = segment_major_axis(pts)
    assert seg.major_axis == 1 and seg.regions == ("whole",)
    assert len(seg.indices[0]) == len(pts)
    assert len(seg.graspable) == 3 * 25
    assert np.all(np.abs(pts[seg.graspable, 1]) <= 0.01 + 1e-12)


def test_eq1_uses_extreme_points_not_coordinate_range():
    # x has the largest coordinate range (0.10) but the y extreme points are 0.120 apart
    # (sqrt(0.09^2 + 0.08^2)), so Eq. 1 picks y; z's extremes are 0.082 apart.
    pts = np.array([
        [-0.05, 0.0, 0.0], [0.05, 0.0, 0.0],
        [0.0, -0.045, -0.04], [0.0, 0.045, 0.04],
        [0.0, 0.0, -0.041], [0.0, 0.0, 0.041],
    ])
    axis, mags, _, _ = major_axis(pts)
    assert np.ptp(pts, axis=0).argmax() == 0
    assert axis == 1
    assert mags == pytest.approx([0.10, np.hypot(0.09, 0.08), 0.082])
    seg = segment_major_axis(pts)
    # L = y range 0.09 -> B = 0.0225: top y >= 0.0225 is only the point (0, 0.045, 0.04).
    assert seg.region("top").tolist() == [3] and seg.region("bottom").tolist() == [2]


def test_tie_goes_to_z():
    pts = _box_grid(0.1, 0.1, 0.1, n=3)
    assert major_axis(pts)[0] == 2


def test_segment_major_axis_rejects_bad_shape():
    with pytest.raises(ValueError, match=r"shape \(n, 3\), got \(4, 2\)"):
        segment_major_axis(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="NaN or inf"):
        segment_major_axis(np.array([[0.0, np.nan, 0.0]]))


def _three_blobs(rng, n=300):
    centres = np.array([[0, 0, 0.1], [0, 0, 0.0], [0, 0, -0.1]])
    return np.concatenate([c + 0.01 * rng.standard_normal((n, 3)) for c in centres])


def test_gmm_recovers_three_blobs_in_order(rng):
    pts = _three_blobs(rng)
    seg = segment_gmm(pts, k=3, random_state=0)
    assert seg.regions == ("top", "middle", "bottom") and seg.major_axis == 2
    assert [sorted(i.tolist()) for i in seg.indices] == [
        list(range(0, 300)), list(range(300, 600)), list(range(600, 900))]
    assert seg.bounds == pytest.approx((0.1, 0.0, -0.1), abs=0.003)


def test_gmm_bic_chooses_three_and_subsample_labels_all(rng):
    pts = _three_blobs(rng, n=2000)
    seg = segment_gmm(pts, k="bic", max_points=500, random_state=1)
    assert len(seg.regions) == 3
    assert sum(len(i) for i in seg.indices) == 6000
    assert sorted(seg.region("bottom").tolist()) == list(range(4000, 6000))


def test_gmm_two_and_one_cluster_names(rng):
    pts = _three_blobs(rng)[:600]
    assert segment_gmm(pts, k=2).regions == ("top", "bottom")
    assert segment_gmm(pts, k=1).regions == ("whole",)


def test_gmm_rejects_bad_k(rng):
    pts = _three_blobs(rng)
    with pytest.raises(ValueError, match=r"k must be in 1\.\.3"):
        segment_gmm(pts, k=4)
    with pytest.raises(ValueError, match="'bic'"):
        segment_gmm(pts, k="aic")
    with pytest.raises(ValueError, match="need at least 3 points, got 2; use a smaller k"):
        segment_gmm(pts[:2], k=3)
    with pytest.raises(ValueError, match="fewer distinct points"):
        segment_gmm(np.zeros((10, 3)), k=2)
