"""learning.stable: stable-grasp detection on constructed force traces."""

from __future__ import annotations

import numpy as np
import pytest

from graspkb.learning.stable import StableGraspDetector, stable_grasp_runs


def _trace():
    """Four trials of 50 frames at 100 Hz; fingers thumb, index, middle, ring, little."""
    n = 50
    trial = np.repeat(np.arange(4), n)
    t = np.tile(np.arange(n) / 100.0, 4)
    f = np.zeros((4 * n, 5))
    f[10:36, [0, 1]] = 1.0             # trial 0: thumb + index, frames 10-35 (0.25 s)
    f[n + 10:n + 40, [1, 2]] = 1.0     # trial 1: index + middle, no thumb
    f[2 * n + 5:2 * n + 11, [0, 2]] = 1.0   # trial 2: 0.05 s (too short), then
    f[2 * n + 20:2 * n + 46, [0, 2]] = 1.0  #          frames 20-45 (0.25 s)
    f[3 * n + 0:3 * n + 50, 0] = 1.0   # trial 3: thumb alone
    return trial, t, f


def test_stable_runs_on_a_constructed_trace():
    trial, t, f = _trace()
    result = StableGraspDetector(force_threshold=0.5, min_fingers=2,
                                 min_duration=0.2).detect(trial, t, f)
    assert result.trials.tolist() == [0, 2] and result.without.tolist() == [1, 3]
    assert np.flatnonzero(result.mask[:50]).tolist() == list(range(10, 36))
    assert np.flatnonzero(result.mask[100:150]).tolist() == list(range(20, 46))
    assert not result.mask[50:100].any() and not result.mask[150:].any()
    np.testing.assert_allclose(result.start, [0.10, 0.20])
    np.testing.assert_allclose(result.stop, [0.35, 0.45])


def test_threshold_and_duration_matter():
    trial, t, f = _trace()
    # Forces of exactly 1 N are not above a 1 N threshold.
    assert stable_grasp_runs(trial, t, f, force_threshold=1.0).trials.size == 0
    # With 0.3 s needed no run qualifies (the longest lasts 0.25 s).
    assert stable_grasp_runs(trial, t, f, min_duration=0.3).trials.size == 0
    # Three fingers needed: none of the two-finger grasps counts.
    assert stable_grasp_runs(trial, t, f, min_fingers=3).trials.size == 0


def test_validation():
    with pytest.raises(ValueError, match="at least two fingers"):
        stable_grasp_runs([0], [0.0], np.ones((1, 5)), min_fingers=1)
    with pytest.raises(ValueError, match=r"forces \(n, 5\)"):
        stable_grasp_runs([0], [0.0], np.ones((1, 4)))
