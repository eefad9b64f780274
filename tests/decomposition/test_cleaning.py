"""Cleaning steps on constructed clouds whose right answer is known."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graspkb.decomposition.cleaning import (
    CleaningOptions,
    clean_cloud,
    crop_box,
    mirror_complete,
    remove_nonfinite,
    remove_radius_outliers,
    remove_statistical_outliers,
    remove_table,
    saturation_filter,
    segment_plane,
    table_frame,
    table_problem,
    to_object_frame,
    voxel_downsample,
)


def box_surface(rng, n, lo, hi):
    """n points uniformly on the faces of the axis-aligned box [lo, hi] (not area-weighted,
    which does not matter here)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pts = rng.uniform(lo, hi, size=(n, 3))
    axis = rng.integers(0, 3, n)
    side = rng.integers(0, 2, n).astype(bool)
    pts[np.arange(n), axis] = np.where(side, hi[axis], lo[axis])
    return pts


def table_scene(rng, n_table=6000, n_box=2000, noise=0.001):
    """A 0.6 m x 0.6 m table z = 0 with 1 mm noise and a 10 x 6 x 8 cm box standing on it
    (its bottom face hidden on the table, so drawn 5 mm up and dropped)."""
    table = np.column_stack([rng.uniform(-0.3, 0.3, (n_table, 2)),
                             rng.normal(0.0, noise, n_table)])
    box = box_surface(rng, n_box, [-0.05, -0.03, 0.0], [0.05, 0.03, 0.08])
    box = box[box[:, 2] > 0.0]  # no hidden bottom face
    return table, box


def angle_deg(u, v):
    return np.degrees(np.arccos(np.clip(abs(u @ v) / np.linalg.norm(u) / np.linalg.norm(v),
                                        -1, 1)))


# ------------------------------------------------------------------ simple filters


def test_remove_nonfinite():
    pts = np.array([[0, 0, 0], [np.nan, 0, 0], [0, np.inf, 0], [1, 2, 3.0]])
    np.testing.assert_array_equal(remove_nonfinite(pts), [True, False, False, True])


def test_voxel_downsample_centroids_and_colours():
    pts = np.array([[0.0, 0, 0], [0.002, 0, 0], [0.011, 0, 0], [0.0, 0.006, 0.006]])
    cols = np.array([[0, 0, 0], [10, 20, 31], [200, 200, 200], [1, 1, 1]], dtype=np.uint8)
    out, out_cols = voxel_downsample(pts, 0.005, cols)
    # Voxels of 5 mm from the minimum corner (0, 0, 0): the first two points share one.
    order = np.lexsort(out.T[::-1])
    np.testing.assert_allclose(out[order], [[0.0, 0.006, 0.006], [0.001, 0, 0],
                                            [0.011, 0, 0]])
    np.testing.assert_array_equal(out_cols[order], [[1, 1, 1], [5, 10, 16], [200, 200, 200]])


def test_voxel_downsample_is_order_free_and_bounded(rng):
    pts = rng.uniform(0, 0.1, (20000, 3))
    out, cols = voxel_downsample(pts, 0.01)
    assert cols is None
    assert len(out) == 1000  # 10 x 10 x 10 voxels, all occupied
    shuffled, _ = voxel_downsample(pts[rng.permutation(len(pts))], 0.01)
    np.testing.assert_allclose(np.sort(out, axis=0), np.sort(shuffled, axis=0), atol=1e-12)


def test_voxel_downsample_validation():
    with pytest.raises(ValueError, match="voxel must be a positive number"):
        voxel_downsample(np.zeros((3, 3)), 0.0)
    with pytest.raises(ValueError, match=r"points must have shape \(n, 3\), got \(3, 2\)"):
        voxel_downsample(np.zeros((3, 2)), 0.01)
    with pytest.raises(ValueError, match="NaN or inf; drop them first"):
        voxel_downsample(np.full((3, 3), np.nan), 0.01)
    with pytest.raises(ValueError, match=r"colors must have shape \(3, 3\)"):
        voxel_downsample(np.zeros((3, 3)), 0.01, colors=np.zeros((2, 3)))


def test_statistical_outliers_drop_the_far_points(rng):
    inliers = rng.normal(0, 0.02, (2000, 3))
    far = np.array([[1.0, 0, 0], [0, -1.0, 0], [0.5, 0.5, 0.5]])
    keep = remove_statistical_outliers(np.vstack([inliers, far]), k=10, std_ratio=3.0)
    assert not keep[-3:].any()
    assert keep[:-3].mean() > 0.97


def test_statistical_outliers_validation():
    with pytest.raises(ValueError, match="needs at least 21 points, got 5"):
        remove_statistical_outliers(np.zeros((5, 3)), k=20)
    with pytest.raises(ValueError, match="k must be a positive integer"):
        remove_statistical_outliers(np.zeros((5, 3)), k=0)
    with pytest.raises(ValueError, match="std_ratio must be a positive number"):
        remove_statistical_outliers(np.zeros((5, 3)), k=2, std_ratio=-1)


def test_radius_outliers_count_neighbours():
    pts = np.array([[0.0, 0, 0], [0.005, 0, 0], [0.009, 0, 0], [0.03, 0, 0]])
    # Within 1 cm: point 0 has 2 others, 1 has 2, 2 has 2, 3 has none.
    np.testing.assert_array_equal(remove_radius_outliers(pts, 0.01, 2),
                                  [True, True, True, False])
    np.testing.assert_array_equal(remove_radius_outliers(pts, 0.01, 3), [False] * 4)
    with pytest.raises(ValueError, match="radius must be a positive number"):
        remove_radius_outliers(pts, 0.0, 1)
    with pytest.raises(ValueError, match="min_neighbors must be a positive integer"):
        remove_radius_outliers(pts, 0.01, 1.5)


def test_crop_box_includes_its_boundary():
    pts = np.array([[0.0, 0, 0], [1.0, 1, 1], [1.0001, 0, 0], [-0.5, 0.5, 0.5]])
    np.testing.assert_array_equal(crop_box(pts, (0, 1, 0, 1, 0, 1)), [True, True, False, False])
    with pytest.raises(ValueError, match="each min <= max"):
        crop_box(pts, (1, 0, 0, 1, 0, 1))
    with pytest.raises(ValueError, match=r"bounds must be \(xmin, xmax"):
        crop_box(pts, (0, 1, 0, 1))


# ------------------------------------------------------------------ saturation (Eq. 6.2)


def test_saturation_filter_drops_a_grey_hand():
    rng = np.random.default_rng(3)
    grey_hand = rng.uniform(0, 0.02, (200, 3))
    red_object = rng.uniform(0, 0.02, (200, 3)) + [0.1, 0, 0]
    pts = np.vstack([grey_hand, red_object])
    # Grey: S = 0. Red (200, 50, 50): S = (150 + 150 + 0) / 3 = 100 > 25.
    cols = np.vstack([np.full((200, 3), 120), np.tile([200, 50, 50], (200, 1))])
    keep = saturation_filter(pts, cols, radius=0.005, threshold=25)
    np.testing.assert_array_equal(keep, [False] * 200 + [True] * 200)


def test_saturation_is_averaged_over_the_radius_neighbourhood():
    pts = np.array([[0.0, 0, 0], [0.0005, 0, 0]])
    cols = np.array([[130, 100, 100], [160, 100, 100]])
    # Own saturations: (30 + 30 + 0) / 3 = 20 and (60 + 60) / 3 = 40.
    # Alone (r small), the first is below mu = 25; with both within r, S = 30 for both.
    np.testing.assert_array_equal(saturation_filter(pts, cols, 0.0001, 25), [False, True])
    np.testing.assert_array_equal(saturation_filter(pts, cols, 0.001, 25), [True, True])
    np.testing.assert_array_equal(saturation_filter(pts, cols, 0.001, 30), [False, False])


def test_saturation_filter_validation():
    with pytest.raises(ValueError, match=r"colors must have shape \(2, 3\)"):
        saturation_filter(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="threshold must be >= 0"):
        saturation_filter(np.zeros((2, 3)), np.zeros((2, 3)), threshold=-1)


# ------------------------------------------------------------------ planes and tables


def test_segment_plane_finds_the_table_within_1mm_and_1deg(rng):
    table, box = table_scene(rng)
    plane, inliers = segment_plane(np.vstack([table, box]), 0.004)
    assert angle_deg(plane[:3], [0, 0, 1]) < 1.0
    assert abs(plane[3]) < 0.001
    assert plane[2] > 0  # deterministic sign: largest component positive
    assert inliers[:len(table)].mean() > 0.99  # +-4 mm holds 99.9 % of 1 mm noise


def test_remove_table_keeps_the_box(rng):
    table, box = table_scene(rng)
    keep, plane = remove_table(np.vstack([table, box]), 0.004)
    assert plane[2] > 0.999  # normal up, towards the object
    assert keep[:len(table)].mean() < 0.002
    high = box[:, 2] > 0.006  # clear of the table band
    assert keep[len(table):][high].all()


def test_tilted_table_is_found(rng):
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


def _camera_view(points, position, target):
    """World points in the frame of a camera at ``position`` looking at ``target`` (x right,
    y down, z along the view, as depth sensors export)."""
    from graspkb.datasets.sensor import look_at

    world_T_camera = look_at(position, target)
    return (points - world_T_camera[:3, 3]) @ world_T_camera[:3, :3]


def test_level_brings_a_camera_frame_scene_back_to_the_table_frame(rng):
    table, box = table_scene(rng)
    # The camera 0.6 m in front of the box (on -x) and 0.45 m up, looking down at it: its
    # foot on the table is (-0.6, 0, 0) and its view along +x, so the table frame is the
    # world frame moved by +0.6 m in x.
    cam = np.array([-0.6, 0.0, 0.45])
    pts = _camera_view(np.vstack([table, box]), cam, [0.0, 0.0, 0.04])
    result = clean_cloud(pts, table=True, level=True)
    # every point, table and box, within 2 mm of where it belongs (the plane's fit error
    # over the 0.6 m table)
    T = result.world_T_input
    world = np.vstack([table, box])
    np.testing.assert_allclose(pts @ T[:3, :3].T + T[:3, 3], world + [0.6, 0.0, 0.0],
                               atol=0.002)
    # what is kept is the box above the table band, now 0.6 m in front of the origin
    assert result.points[:, 2].min() > 0.0
    assert len(result.points) > 0.95 * np.count_nonzero(box[:, 2] > 0.006)
    np.testing.assert_allclose(result.points.min(axis=0)[:2], [0.55, -0.03], atol=0.003)
    np.testing.assert_allclose(result.points.max(axis=0), [0.65, 0.03, 0.08], atol=0.003)
    # the transform maps the camera to 0.45 m above the origin
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [0.0, 0.0, 0.45], atol=0.002)
    assert result.steps[-1].name == "level" and "0.450 m above the table" in \
        result.steps[-1].detail


def test_level_warns_when_the_sensor_is_under_the_plane(rng, caplog):
    # The same scene with the sensor given below the table: the plane cannot be the table
    table, box = table_scene(rng)
    with caplog.at_level("WARNING", logger="graspkb.decomposition.cleaning"):
        clean_cloud(np.vstack([table, box]), table=True, level=True, sensor=[0.0, 0.0, 0.5])
    assert not caplog.records
    with caplog.at_level("WARNING", logger="graspkb.decomposition.cleaning"):
        clean_cloud(np.vstack([table, box]), table=True, level=True,
                    sensor=[0.0, 0.0, -0.5])
    assert "the sensor lies 0.500 m below the plane taken for the table" in caplog.text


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


def test_axis_constraint_picks_the_table_over_a_larger_wall(rng):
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


# ------------------------------------------------------------------ frames and completion


def test_to_object_frame_world_axes(rng):
    pts = rng.normal([1.0, 2.0, 3.0], 0.01, (100, 3))
    obj, input_T_object = to_object_frame(pts)
    np.testing.assert_allclose(obj.mean(axis=0), 0, atol=1e-12)
    np.testing.assert_allclose(input_T_object[:3, :3], np.eye(3))
    np.testing.assert_allclose(input_T_object[:3, 3], pts.mean(axis=0))


def test_to_object_frame_pca_axes(rng):
    # A 20 x 6 x 1 cm slab along a known direction.
    local = rng.uniform([-0.1, -0.03, -0.005], [0.1, 0.03, 0.005], (5000, 3))
    world_R_slab = Rotation.from_euler("ZYX", [0.7, -0.2, 0.3]).as_matrix()
    pts = local @ world_R_slab.T + [0.5, 0.0, 0.2]
    obj, input_T_object = to_object_frame(pts, axes="pca")
    rotation = input_T_object[:3, :3]
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    for j in range(3):  # major, middle, minor axes recovered up to sign
        assert angle_deg(rotation[:, j], world_R_slab[:, j]) < 2.0
    for j in range(2):  # deterministic sign: largest component positive
        assert rotation[np.argmax(np.abs(rotation[:, j])), j] > 0
    back = obj @ rotation.T + input_T_object[:3, 3]
    np.testing.assert_allclose(back, pts, atol=1e-12)
    spread = obj.std(axis=0)
    assert spread[0] > spread[1] > spread[2]
    with pytest.raises(ValueError, match="axes must be 'world' or 'pca'"):
        to_object_frame(pts, axes="obb")


def test_mirror_complete_a_half_cylinder():
    # The visible half (x >= 0) of a cylinder of radius 3 cm, 20 cm tall, seen from +x, on
    # a symmetric grid so that its principal axes are exactly x, y, z.
    angle, z = np.meshgrid(np.linspace(-np.pi / 2, np.pi / 2, 60), np.linspace(0, 0.2, 50))
    angle, z = angle.ravel(), z.ravel()
    pts = np.column_stack([0.03 * np.cos(angle), 0.03 * np.sin(angle), z])
    cols = np.tile([10, 20, 30], (3000, 1))
    full, full_cols = mirror_complete(pts, camera_position=[1.0, 0.0, 0.1], colors=cols)
    assert full.shape == (6000, 3) and full_cols.shape == (6000, 3)
    np.testing.assert_array_equal(full[:3000], pts)
    cx = pts[:, 0].mean()  # about 2R/pi = 1.9 cm: the plane x = cx faces the camera
    assert cx == pytest.approx(0.06 / np.pi, abs=0.001)
    np.testing.assert_allclose(full[3000:, 0], 2 * cx - pts[:, 0], atol=1e-9)
    np.testing.assert_allclose(full[3000:, 1:], pts[:, 1:], atol=1e-9)
    np.testing.assert_array_equal(full_cols[3000:], cols)


def test_mirror_complete_errors():
    with pytest.raises(ValueError, match="camera_position must be a finite 3-vector"):
        mirror_complete(np.eye(3), [0, 0])
    with pytest.raises(ValueError, match="collinear"):
        mirror_complete(np.outer(np.arange(5.0), [1, 0, 0]), [0, 1, 0])


# ------------------------------------------------------------------ pipeline


def test_clean_cloud_reports_each_step(rng):
    table, box = table_scene(rng)
    pts = np.vstack([table, box, [[np.nan, 0, 0], [5.0, 5.0, 5.0]]])
    result = clean_cloud(pts, crop=(-1, 1, -1, 1, -1, 1), voxel=0.003, table=True,
                         outliers=True, options=CleaningOptions(plane_threshold=0.004))
    names = [s.name for s in result.steps]
    assert names == ["non-finite", "crop", "voxel", "table", "outliers"]
    assert result.steps[0].removed == 1 and result.steps[1].removed == 1
    assert angle_deg(result.plane[:3], [0, 0, 1]) < 1.0
    # What is left is the box: within its bounds (the voxel centroids of its faces).
    assert np.all(result.points[:, 2] > 0.004)
    assert np.all(np.abs(result.points[:, 0]) <= 0.05 + 1e-9)
    with pytest.raises(ValueError, match="the crop step removed every point"):
        clean_cloud(pts, crop=(2, 3, 2, 3, 2, 3))


def test_remove_table_with_up_and_min_height(rng):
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


def test_too_few_points_errors():
    with pytest.raises(ValueError, match="voxel_downsample needs at least 1 point, got 0"):
        voxel_downsample(np.zeros((0, 3)), 0.01)
    with pytest.raises(ValueError, match="pca'\\) needs at least 3 points, got 2"):
        to_object_frame(np.zeros((2, 3)), axes="pca")
    with pytest.raises(ValueError, match="mirror_complete needs at least 3 points"):
        mirror_complete(np.zeros((2, 3)), [1, 0, 0])


def test_voxel_too_small_for_the_extent():
    with pytest.raises(ValueError, match="too small for a cloud 1e\\+06 m across"):
        voxel_downsample(np.array([[0.0, 0, 0], [1e6, 0, 0]]), 1e-12)


# ------------------------------------------------------------------ is it a table?


def test_table_problem_tells_a_table_from_faces_and_slices(rng):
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


def _can_on_table(rng, n_table, half, sigma):
    """A 4 cm-radius, 10 cm-tall can wall (5000 points) on a square table of ``half`` m
    half-width with Gaussian z-noise ``sigma`` (the table at z = 0)."""
    t = rng.uniform(0.0, 2 * np.pi, 5000)
    can = np.column_stack([0.04 * np.cos(t), 0.04 * np.sin(t), rng.uniform(0.0, 0.1, 5000)])
    table = np.column_stack([rng.uniform(-half, half, (n_table, 2)),
                             rng.normal(0.0, sigma, n_table)])
    return can, table


@pytest.mark.parametrize("sigma", [0.003, 0.004])
def test_a_table_with_kinect_class_noise_is_found(rng, sigma, caplog):
    # 3 and 4 mm of noise put 10 and 21 % of the 40 000 table points outside the +-5 mm band,
    # half of them below it and all over the table; they are noise, not the object cut
    # through (the check used to keep this table with a warning, and refuse --level).
    can, table = _can_on_table(rng, 40000, 0.5, sigma)
    pts = np.vstack([can, table])
    with caplog.at_level("WARNING", logger="graspkb.decomposition.cleaning"):
        result = clean_cloud(pts, table=True)
    assert not caplog.records
    assert result.plane is not None and result.plane[2] > 0.9999
    assert abs(result.plane[3]) < 0.001
    # What is kept: the can above the band (95 %), and of the table's noise above it (4.8 and
    # 10.6 % of its points) only that inside the can's footprint, the 8 cm can grown by
    # 1 cm a side: 0.01 of the 1 m^2 table, 400 points (the noise elsewhere, beyond the
    # band but within 4 sigma of the table, is the table's, not the object's).
    n_noise = {0.003: 0.048, 0.004: 0.106}[sigma] * 400
    assert len(result.points) == pytest.approx(0.95 * len(can) + n_noise, rel=0.02)
    # outside the footprint nothing: the table's noise beyond 8 sigma is 40 000 x 6e-16
    outside = np.abs(result.points[:, :2]).max(axis=1) > 0.05
    assert np.count_nonzero(outside) == 0
    # --level takes the same plane: the sensor 0.6 m in front of the can, 0.45 m up (its
    # view, towards the kept points' centroid, turned by the noise kept: 6 mm at 0.6 m)
    level = clean_cloud(pts, table=True, level=True, sensor=[-0.6, 0.0, 0.45])
    np.testing.assert_allclose(level.world_T_input[:3, 3], [0.6, 0.0, 0.0], atol=0.01)
    assert "sensor 0.450 m above the table" in level.steps[-1].detail


def test_a_floor_below_the_table_is_not_taken_for_it(rng, caplog):
    # 20 000 floor points 0.75 m under a 30 000-point table: below the table, but farther
    # than the can's 10 cm, so they do not make the table "the object's top" (which they
    # did, and the floor then passed as the table, keeping the table without a warning).
    can, table = _can_on_table(rng, 30000, 0.3, 0.001)
    floor = np.column_stack([rng.uniform(-1.0, 1.0, (20000, 2)),
                             -0.75 + rng.normal(0.0, 0.001, 20000)])
    pts = np.vstack([can, table, floor])
    assert table_problem(pts, [0.0, 0.0, 1.0, 0.0]) == ""
    with caplog.at_level("WARNING", logger="graspkb.decomposition.cleaning"):
        result = clean_cloud(pts, table=True)
    assert not caplog.records
    assert abs(result.plane[3]) < 0.001  # z = 0, not the floor's z = -0.75
    assert result.points[:, 2].min() > 0.005
    assert len(result.points) == pytest.approx(0.95 * len(can), rel=0.02)


def test_a_cloud_without_its_table_keeps_its_points(rng, caplog):
    # The box standing on z = 0 with its table already removed: --remove-table must not take
    # one of its faces for the table (it used to drop the front face and, with --level, turn
    # the box by 90 degrees).
    _, box = table_scene(rng)
    with caplog.at_level("WARNING", logger="graspkb.decomposition.cleaning"):
        result = clean_cloud(box, table=True)
    assert "no table plane found" in caplog.text and len(caplog.records) == 1
    assert result.steps[-1].name == "table" and result.steps[-1].removed == 0
    assert result.plane is None and len(result.points) == len(box)
    with pytest.raises(ValueError, match="clean --level: no table plane found; the dominant "
                                         "plane .* is not a table under the object"):
        clean_cloud(box, table=True, level=True)


def test_level_finds_a_tight_table_behind_a_larger_face(rng):
    # Cropped 2 cm around a 10 x 6 x 8 cm box seen by a camera in front of it (-x) and above:
    # each face it sees holds more points than the table band, so the dominant plane is a
    # face; the table is the third.
    table, _ = table_scene(rng, n_table=20000)
    table = table[np.all(np.abs(table[:, :2]) <= [0.07, 0.05], axis=1)]  # ~ 780 points
    box = box_surface(rng, 6000, [-0.05, -0.03, 0.0], [0.05, 0.03, 0.08])
    box = box[(box[:, 2] > 0.0) & ((box[:, 0] == -0.05) | (box[:, 2] == 0.08))]  # ~ 2 x 1000
    assert len(table) < 0.5 * len(box)
    cam = np.array([-0.6, 0.0, 0.45])
    pts = _camera_view(np.vstack([table, box]), cam, [0.0, 0.0, 0.04])
    result = clean_cloud(pts, table=True, level=True)
    T = result.world_T_input
    np.testing.assert_allclose(T[:3, 3], [0.0, 0.0, 0.45], atol=0.003)  # the camera, 45 cm up
    assert result.points[:, 2].min() > 0.0 and result.points[:, 2].max() == pytest.approx(
        0.08, abs=0.003)


def test_a_voxel_near_the_cloud_size_is_refused(rng):
    _, box = table_scene(rng)
    assert len(clean_cloud(box, voxel=0.02).points) >= 30  # 10 x 6 x 8 cm in 2 cm cells
    with pytest.raises(ValueError, match=r"the voxel step \(0.1 m\) left \d+ of \d+ points, "
                                         r"fewer than 30, for a cloud 0.1 m across"):
        clean_cloud(box, voxel=0.1)
