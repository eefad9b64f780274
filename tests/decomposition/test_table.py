"""The table plane: RANSAC, the table check, removal and levelling, on constructed scenes
whose right answer is known."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graspkb.decomposition.cleaning import clean_cloud
from graspkb.decomposition.table import remove_table, segment_plane, table_frame, table_problem


def test_segment_plane_finds_the_table_within_1mm_and_1deg(rng, angle_deg, table_scene):
    table, box = table_scene(rng)
    plane, inliers = segment_plane(np.vstack([table, box]), 0.004)
    assert angle_deg(plane[:3], [0, 0, 1]) < 1.0
    assert abs(plane[3]) < 0.001
    assert plane[2] > 0  # deterministic sign: largest component positive
    assert inliers[:len(table)].mean() > 0.99  # +-4 mm holds 99.9 % of 1 mm noise


def test_remove_table_keeps_the_box(rng, table_scene):
    table, box = table_scene(rng)
    keep, plane = remove_table(np.vstack([table, box]), 0.004)
    assert plane[2] > 0.999  # normal up, towards the object
    assert keep[:len(table)].mean() < 0.002
    high = box[:, 2] > 0.006  # clear of the table band
    assert keep[len(table):][high].all()


def test_tilted_table_is_found(rng, angle_deg, table_scene):
    table, box = table_scene(rng)
    world_R_table = Rotation.from_euler("ZYX", [0.4, 0.3, -0.5]).as_matrix()  # ~33 deg tilt
    offset = np.array([0.2, -0.1, 0.7])
    pts = np.vstack([table, box]) @ world_R_table.T + offset
    keep, plane = remove_table(pts, 0.004, random_state=1)
    normal = world_R_table[:, 2]
    assert angle_deg(plane[:3], normal) < 1.0
    assert plane[:3] @ normal > 0  # oriented to the box side
    assert abs(plane[:3] @ offset + plane[3]) < 0.001  # the offset point lies on the plane
    assert keep[len(table):][box[:, 2] > 0.006].all()
    assert keep[:len(table)].mean() < 0.002


def test_table_frame_from_above_and_bad_input():
    # A sensor straight above the points: the view has no horizontal part, the input's x
    # axis is kept; the plane z = 0.3 with the normal down (object below the sensor).
    plane = np.array([0.0, 0.0, -1.0, 0.3])  # -z + 0.3 = 0, object side z < 0.3
    pts = np.array([[0.01, 0.0, 0.25], [-0.01, 0.0, 0.25], [0.0, 0.01, 0.26],
                    [0.0, -0.01, 0.26]])
    T = table_frame(plane, pts, sensor=[0.0, 0.0, 0.0])
    world = pts @ T[:3, :3].T + T[:3, 3]
    np.testing.assert_allclose(world[:, 2], [0.05, 0.05, 0.04, 0.04], atol=1e-12)
    np.testing.assert_allclose(T[:3, 0], [1.0, 0.0, 0.0], atol=1e-12)  # input x stays x
    np.testing.assert_allclose(T[:3, 3] @ [0, 0, 1], 0.3, atol=1e-12)  # the sensor 0.3 m up
    with pytest.raises(ValueError, match="plane must be 4 finite numbers"):
        table_frame([0, 0, 0, 1], pts)
    with pytest.raises(ValueError, match="level needs table"):
        clean_cloud(pts, level=True)


def test_axis_constraint_picks_the_table_over_a_larger_wall(rng, angle_deg, table_scene):
    table, _ = table_scene(rng, n_table=3000)
    wall = np.column_stack([np.full(6000, 0.3), rng.uniform(-0.3, 0.3, (6000, 2))])
    pts = np.vstack([table, wall])
    free, _ = segment_plane(pts, 0.004)
    assert angle_deg(free[:3], [1, 0, 0]) < 1.0  # the wall dominates
    up, _ = segment_plane(pts, 0.004, axis=[0, 0, 1], max_angle=np.radians(10))
    assert angle_deg(up[:3], [0, 0, 1]) < 1.0 and up[2] > 0


def test_segment_plane_errors():
    line = np.outer(np.linspace(0, 1, 50), [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="collinear or coincident"):
        segment_plane(line)
    with pytest.raises(ValueError, match="needs at least 3 points, got 2"):
        segment_plane(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="threshold must be a positive number"):
        segment_plane(np.eye(3), threshold=0)
    with pytest.raises(ValueError, match="max_angle needs axis"):
        segment_plane(np.eye(3), max_angle=0.1)
    with pytest.raises(ValueError, match="max_tilt needs up"):
        remove_table(np.eye(3), max_tilt=0.1)


def test_remove_table_with_up_and_min_height(rng, table_scene):
    table, box = table_scene(rng)
    below = rng.uniform([-0.3, -0.3, -0.5], [0.3, 0.3, -0.1], (9000, 3))  # a floor, many
    pts = np.vstack([table, box, below])
    # Without `up`, the crowded floor side would win; `up` says where the object is.
    keep, plane = remove_table(pts, 0.004, up=[0, 0, 1], max_tilt=np.radians(10))
    assert plane[2] > 0.999
    assert not keep[len(table) + len(box):].any()
    keep_high, _ = remove_table(pts, 0.004, up=[0, 0, 1], min_height=0.05)
    box_keep = keep_high[len(table):len(table) + len(box)]
    # Height above the plane z = 0 (found within 1 mm) is z: 5 cm splits the box.
    assert box_keep[box[:, 2] > 0.051].all() and not box_keep[box[:, 2] < 0.049].any()
    assert not keep_high[:len(table)].any()


def test_table_problem_tells_a_table_from_faces_and_slices(rng, table_scene):
    table, box = table_scene(rng)
    pts = np.vstack([table, box])
    assert table_problem(pts, [0.0, 0.0, 1.0, 0.0], 0.004) == ""
    # the box alone (its table removed): its front face x = -0.05, the box behind it
    assert "beyond its footprint on 0 of 4 sides" in table_problem(box, [1.0, 0, 0, 0.05],
                                                                     0.004)
    # its top z = 0.08 with the normal up: every point off it lies below
    assert "more of the points off it lie below it than above (1" in table_problem(
        box, [0.0, 0.0, 1.0, -0.08], 0.004)
    # a slice through the middle, x = 0: half the box on each side of it, under one footprint
    assert "points lie on both sides of it under the object" in table_problem(
        box, [1.0, 0.0, 0.0, 0.0], 0.004)
    # the table holding the box at its very edge (the table only on -x of it) is not taken
    edge = table[table[:, 0] < -0.05]
    assert "on 3 of 4 sides" in table_problem(np.vstack([edge, box]), [0, 0, 1, 0], 0.004)
