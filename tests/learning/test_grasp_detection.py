"""learning.grasp_detection: Eqs. 25-26 and the Gaussian classifier on hand-built hands."""

from __future__ import annotations

import numpy as np
import pytest

from graspkb.learning.grasp_detection import (
    GaussianGraspClassifier,
    PsiGraspClassifier,
    evaluate_detectors,
    grasp_features,
    mean_squared_distance,
    pair_distances,
)

# Fingertips on a line, 1 cm apart: thumb 0, index 1, middle 2, ring 3, little 4 cm.
LINE = np.array([[0.01 * i, 0.0, 0.0] for i in range(5)])


def test_pair_distances_in_the_papers_order():
    # t-i, t-m, t-r, t-l, i-m, m-r, r-l
    np.testing.assert_allclose(pair_distances(LINE[None])[0],
                               [0.01, 0.02, 0.03, 0.04, 0.01, 0.01, 0.01])


def test_dv_eq25_by_hand():
    # (1 + 4 + 9 + 16 + 1 + 1 + 1) cm^2 / 7 = 33/7 cm^2.
    assert mean_squared_distance(LINE[None])[0] == pytest.approx(33 / 7 * 1e-4)
    assert mean_squared_distance(LINE.reshape(1, 15))[0] == pytest.approx(33 / 7 * 1e-4)
    assert grasp_features(LINE[None]).shape == (1, 22)
    with pytest.raises(ValueError, match=r"shape \(n, 15\) or \(n, 5, 3\)"):
        mean_squared_distance(np.zeros((2, 14)))


def test_psi_is_the_mean_dv_and_nearest_wins_eq26():
    # Scaled copies of LINE: D_v scales with s^2. g1 from s = 1 and 3 (D_v 1 and 9 units of
    # 33/7 cm^2 -> psi = 5 units), g9 from s = 4 (16 units).
    X = np.stack([LINE * s for s in (1, 3, 4)])
    clf = PsiGraspClassifier().fit(X, ["g1", "g1", "g9"])
    unit = 33 / 7 * 1e-4
    assert clf.classes_.tolist() == ["g1", "g9"]
    np.testing.assert_allclose(clf.psi_, [5 * unit, 16 * unit])
    # s^2 = 10 is nearer 5 than 16 (|10-5| = 5 < 6); s^2 = 11 is nearer 16.
    assert clf.predict(np.stack([LINE * np.sqrt(10), LINE * np.sqrt(11)])).tolist() == [
        "g1", "g9"]
    rebuilt = PsiGraspClassifier.from_moments(["g1", "g9"], [2, 1], [10 * unit, 16 * unit])
    np.testing.assert_allclose(rebuilt.psi_, clf.psi_)


def _two_shapes(rng, n):
    """Same D_v, different shape: fingers along the wrist x axis, or along y."""
    along_y = LINE[:, [1, 0, 2]]
    X = np.concatenate([LINE + rng.normal(0, 1e-3, (n, 5, 3)),
                        along_y + rng.normal(0, 1e-3, (n, 5, 3))])
    return X, np.array(["g2"] * n + ["g3"] * n)


def test_gaussian_separates_what_psi_cannot(rng):
    X, y = _two_shapes(rng, 20)
    Xt, yt = _two_shapes(rng, 20)
    strong = GaussianGraspClassifier().fit(X, y)
    psi = PsiGraspClassifier().fit(X, y)
    assert np.mean(strong.predict(Xt) == yt) == 1.0
    assert np.mean(psi.predict(Xt) == yt) < 0.75  # the two have the same D_v
    proba = strong.predict_proba(Xt)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)


def test_gaussian_from_summed_moments_equals_one_fit(rng):
    X, y = _two_shapes(rng, 10)
    whole = GaussianGraspClassifier().fit(X, y)
    a = GaussianGraspClassifier.moments(X[::2], y[::2])
    b = GaussianGraspClassifier.moments(X[1::2], y[1::2])
    assert a[0].tolist() == b[0].tolist() == ["g2", "g3"]
    summed = GaussianGraspClassifier.from_moments(a[0], *(u + v for u, v in zip(a[1:], b[1:],
                                                                               strict=True)))
    np.testing.assert_allclose(summed.means_, whole.means_)
    np.testing.assert_allclose(summed.covariances_, whole.covariances_, atol=1e-15)
    np.testing.assert_allclose(summed.psi_, whole.psi_)


def test_gaussian_validation():
    with pytest.raises(ValueError, match="shrinkage"):
        GaussianGraspClassifier(shrinkage=2.0).fit(LINE[None], ["g1"])
    with pytest.raises(ValueError, match="unknown grasp type 'g0'"):
        GaussianGraspClassifier().fit(LINE[None], ["g0"])
    with pytest.raises(ValueError, match=r"y must have shape \(1,\)"):
        PsiGraspClassifier().fit(LINE[None], ["g1", "g2"])


def test_evaluate_on_held_out_subjects(rng):
    X, y = _two_shapes(rng, 12)
    subjects = np.tile(["s1", "s2", "s3", "s4"], 6)
    acc = evaluate_detectors(X, y, subjects, test_fraction=0.25, random_state=0)
    assert len(acc.test_subjects) == 1 and acc.n_test == 6 and acc.n_train == 18
    assert acc.strong == 1.0
    single = evaluate_detectors(X, y, ["s1"] * len(y))
    assert single.psi is None and single.strong is None
