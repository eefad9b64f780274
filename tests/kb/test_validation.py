"""kb.validation: each check returns what it was given, coerced, or says what it wanted."""

import numpy as np
import pytest

from graspkb.kb.validation import check_points, check_positive, check_positive_int


def test_check_points_returns_float64_rows_and_the_same_array_when_it_can():
    pts = np.zeros((4, 3))
    assert check_points(pts) is pts  # no copy of a float64 (n, 3) array
    ints = check_points([[1, 2, 3]])
    assert ints.dtype == np.float64 and ints.tolist() == [[1.0, 2.0, 3.0]]
    assert check_points(np.empty((0, 3))).shape == (0, 3)  # min_points = 0 by default
    with_nan = check_points([[np.nan, 0.0, 0.0]], finite=False)
    assert np.isnan(with_nan[0, 0])


def test_check_points_messages():
    with pytest.raises(ValueError, match=r"^points must have shape \(n, 3\), got \(5, 2\)$"):
        check_points(np.zeros((5, 2)))
    with pytest.raises(ValueError, match=r"^cloud must have shape \(n, 3\), got \(3,\)$"):
        check_points([1.0, 2.0, 3.0], "cloud")
    with pytest.raises(ValueError, match="^a plane fit needs at least 3 points, got 2$"):
        check_points(np.zeros((2, 3)), min_points=3, what="a plane fit")
    with pytest.raises(ValueError, match="^points needs at least 1 point, got 0$"):
        check_points(np.empty((0, 3)), min_points=1)
    with pytest.raises(ValueError, match=r"^parts\[1\] must be finite, found NaN or inf; "
                                         r"drop them first"):
        check_points([[0.0, np.inf, 0.0]], "parts[1]")


def test_check_positive_and_positive_int():
    assert check_positive(0.5, "voxel") == 0.5
    assert check_positive_int(3.0, "k") == 3 and isinstance(check_positive_int(3.0, "k"), int)
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="^voxel must be a positive number in metres, got"):
            check_positive(bad, "voxel", " in metres")
    for bad in (0, -2, 2.5, True):
        with pytest.raises(ValueError, match="^k must be a positive integer, got"):
            check_positive_int(bad, "k")
