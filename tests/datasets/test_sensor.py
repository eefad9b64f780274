"""The virtual depth sensor: clouds lie on the mesh within the structured-light noise."""

from __future__ import annotations

import numpy as np
import pytest

from graspkb.datasets._geometry import closest_point
from graspkb.datasets.objects import make_object
from graspkb.datasets.sensor import look_at, render, render_cloud


def test_noise_free_cloud_lies_on_the_mesh_in_the_world_frame():
    mug = make_object("mug")
    points, colors = render_cloud(mug, resolution=(160, 120))
    assert points.shape[1] == 3 and colors.dtype == np.uint8 and len(colors) == len(points)
    assert len(points) > 2000
    _, dist, _ = closest_point(mug.mesh, points[::10])
    assert dist.max() < 1e-9
    # Partial: the camera is on -x and above, so below the rim (9.5 cm) only the near half
    # of the wall (x < 0) and the 6 mm-thick handle are seen.
    assert points[:, 0].min() < -0.035
    assert points[points[:, 2] < 0.09, 0].max() < 0.01


def test_kinect_noise_is_depth_dependent_as_khoshelham_elberink():
    mug = make_object("mug")
    clean = render(mug, resolution=(160, 120))
    noisy = render(mug, resolution=(160, 120), noise="kinect", seed=1)
    camera = clean.cameras[0].position
    # sigma_Z = 1.425e-3 Z^2: at the 0.70 m of the default camera, 0.70 mm; the rounding to
    # disparity units (2.85e-3 Z^2 = 1.4 mm) adds a uniform error of 0.40 mm std.
    z = np.linalg.norm(noisy.points - camera, axis=1).mean()
    assert 0.6 < z < 0.8
    _, dist, _ = closest_point(mug.mesh, noisy.points[::5])
    sigma = np.hypot(1.425e-3 * z**2, 2.85e-3 * z**2 / np.sqrt(12))
    assert dist.max() < 6 * sigma
    assert 0.2 * sigma < np.sqrt(np.mean(dist**2)) < 1.2 * sigma
    # Farther away the error grows with Z^2: at twice the distance, about four times.
    far = render(mug, camera=[-1.3, 0.0, 0.6], resolution=(320, 240), noise="kinect", seed=2)
    z_far = np.linalg.norm(far.points - far.cameras[0].position, axis=1).mean()
    _, dist_far, _ = closest_point(mug.mesh, far.points[::20])
    ratio = np.sqrt(np.mean(dist_far**2)) / np.sqrt(np.mean(dist**2))
    assert ratio == pytest.approx((z_far / z) ** 2, rel=0.35)


def test_table_points_are_at_z_zero_and_labelled():
    cloud = render(make_object("bottle"), table=True)
    table = cloud.part == -1
    assert table.any() and (~table).any()
    assert np.allclose(cloud.points[table, 2], 0.0, atol=1e-9)
    assert np.all(cloud.points[~table, 2] > -1e-9)


def test_full_view_sees_all_around():
    mug = make_object("mug")
    points, _ = render_cloud(mug, view="full")
    assert points[:, 0].max() > 0.038 and points[:, 0].min() < -0.038
    assert points[:, 1].max() > mug.bounds[1, 1] - 0.005  # the handle's far end


def test_look_at_is_an_optical_frame():
    pose = look_at([-0.6, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert np.allclose(pose[:3, 2], [1, 0, 0])  # z forward
    assert np.allclose(pose[:3, 0], [0, -1, 0])  # x right (world -y seen from -x)
    assert np.allclose(pose[:3, 1], [0, 0, -1])  # y down
    assert np.isclose(np.linalg.det(pose[:3, :3]), 1.0)


def test_bad_arguments_are_refused():
    mug = make_object("mug")
    with pytest.raises(ValueError, match="view must be one of partial, full"):
        render_cloud(mug, view="side")
    with pytest.raises(ValueError, match="noise must be one of none, kinect"):
        render_cloud(mug, noise="gaussian")
    with pytest.raises(ValueError, match="resolution must be"):
        render_cloud(mug, resolution=(2, 2))
    with pytest.raises(ValueError, match="camera position must have shape"):
        render_cloud(mug, camera=[1.0, 2.0])
    with pytest.raises(ValueError, match="obj must be an EverydayObject"):
        render_cloud("mug")
    with pytest.raises(ValueError, match="view='full' orbits the object"):
        render_cloud(mug, view="full", camera_T_world=np.eye(4))
