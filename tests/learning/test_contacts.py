"""learning.contacts: occupancy grid, nearest part, majority vote."""

from __future__ import annotations

import numpy as np
import pytest

from graspkb.learning.contacts import find_model, majority_part, occupancy_grid


def test_occupancy_grid_majority_label_and_nearest_part():
    # Voxel 1 cm. Points of part 0 around z = 0.5 cm, part 1 around z = 5.5 cm; one
    # stray part-1 point in the lower voxel is outvoted 3 to 1.
    pts = np.array([[0.002, 0.002, 0.005], [0.003, 0.002, 0.005], [0.004, 0.004, 0.004],
                    [0.005, 0.005, 0.005], [0.002, 0.002, 0.055]])
    grid = occupancy_grid(pts, [0, 0, 0, 1, 1], voxel=0.01)
    assert len(grid.centres) == 2
    label, dist = grid.nearest([[0.005, 0.005, 0.02], [0.0, 0.0, 0.09]])
    assert label.tolist() == [0, 1]
    # Distances to the voxel centres (0.5, 0.5, 0.5) cm and (0.5, 0.5, 5.5) cm.
    np.testing.assert_allclose(dist, [0.015, np.sqrt(0.005**2 * 2 + 0.035**2)])
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        occupancy_grid(np.zeros((3, 2)), [0, 0, 0])
    with pytest.raises(ValueError, match="voxel must be positive"):
        occupancy_grid(pts, [0] * 5, voxel=0.0)


def test_majority_vote_per_trial():
    # trial 0: part 1 weighs 3, part 0 weighs 2 -> 1; trial 1: only off-object (-1) -> -1;
    # trial 2: tie 2-2 -> the upper part, 0.
    groups = [0, 0, 0, 1, 2, 2]
    parts = [0, 1, 1, -1, 0, 1]
    weights = [2, 1, 2, 5, 2, 2]
    assert majority_part(groups, parts, weights, 3).tolist() == [1, -1, 0]


def test_find_model(tmp_path):
    (tmp_path / "mug.ply").write_text("ply\n")
    assert find_model(tmp_path, "mug").name == "mug.ply"
    with pytest.raises(FileNotFoundError, match="no model for object 'cup'"):
        find_model(tmp_path, "cup")
    with pytest.raises(FileNotFoundError, match="--models"):
        find_model(tmp_path / "nope", "cup")
