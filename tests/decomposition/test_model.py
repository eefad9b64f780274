import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graspkb.decomposition import ObjectModel, decompose
from graspkb.decomposition.superquadric import Superquadric, fit_superquadric


def _bottle():
    """Cylinder body (radius 4 cm, height 14 cm, z 0..0.14) and a neck (z 0.14..0.20)."""
    body = Superquadric([0.04, 0.04, 0.07], (0.1, 1.0), [0, 0, 0.07]).sample_surface(2400, 1)
    neck = Superquadric([0.015, 0.015, 0.03], (0.1, 1.0), [0, 0, 0.17]).sample_surface(600, 2)
    return np.vstack([body, neck])


def test_decompose_bottle_major_axis():
    pts = _bottle()
    model = decompose(pts)
    assert isinstance(model, ObjectModel)
    assert model.regions == ("top", "middle", "bottom") and model.vertical
    assert model.major_axis == 2 and model.frame == "axis"
    # Object frame: origin at the centroid, axes world-aligned.
    np.testing.assert_allclose(model.points.mean(axis=0), 0, atol=1e-12)
    np.testing.assert_allclose(model.world_points, pts, atol=1e-12)
    # Length 0.20 m -> top quarter z >= 0.15 m in the world: the neck only, a cylinder.
    top = model.part("top")
    assert np.all(pts[top.indices, 2] >= 0.15 - 1e-12)
    assert top.primitive == "cylinder" and top.fitted
    assert top.superquadric.scale[:2] == pytest.approx([0.015, 0.015], rel=0.05)
    assert model.primitives == tuple(p.primitive for p in model.parts)
    assert set(model.timings) >= {"frame", "segmentation", "fit", "total"}
    assert sum(p.n_points for p in model.parts) == len(pts)


def test_parts_fitted_in_one_batch_equal_separate_fits():
    # decompose fits the bottle's three parts in one batch; each equals the fit of that
    # part's object-frame points alone (same seed), with the same support plane: the
    # table top z = 0 (the bottle's lowest point), in the object frame.
    model = decompose(_bottle())
    world_t = np.asarray(model.input_T_object)
    table = (world_t[2, :3], -world_t[2, 3])
    for part in model.parts:
        alone = fit_superquadric(model.points[part.indices], support=table)
        np.testing.assert_allclose(part.superquadric.scale, alone.scale, rtol=1e-6)
        np.testing.assert_allclose(part.superquadric.eps, alone.eps, rtol=1e-6)
        np.testing.assert_allclose(part.superquadric.translation, alone.translation,
                                   atol=1e-9)


def _lowest(model, part, up=-1.0):
    """The lowest (up = 1: highest) world z of a part's superquadric (m)."""
    world_t = np.asarray(model.input_T_object)
    return world_t[2, 3] + up * part.superquadric.support(up * world_t[2, :3])


def test_parts_stay_above_the_table():
    # The evaluation's hammer, instance 0: a 2.4 cm tall view from the sensor, cut by the
    # world axes into slabs. Without the table, the fit of the middle slab (the handle
    # and part of the head, seen from above and one side) reaches 4 cm into the table and
    # is 6.7 cm tall; with it, every part stays above z = 0 (to 1 mm) and is at most 10 %
    # taller than the hammer's highest point.
    from graspkb.synthesis.evaluation import scene

    pts = scene("hammer", 0, 0).points
    height = float(pts[:, 2].max())
    free = decompose(pts, table=False)
    assert free.table_z is None
    middle = free.part("middle")
    assert _lowest(free, middle) < -0.03
    assert _lowest(free, middle, up=1.0) - _lowest(free, middle) > 2.5 * height
    model = decompose(pts)
    assert model.table_z == 0.0  # the cloud's lowest point is on the table, z >= 0
    for part in model.parts:
        assert _lowest(model, part) >= -1e-3, part.region
        assert _lowest(model, part, up=1.0) - _lowest(model, part) <= 1.1 * height
    # A cloud far above the table (held up, or in another frame) gets no support plane:
    # the same fits as without it, 0.5 m higher.
    raised = decompose(pts + [0.0, 0.0, 0.5])
    assert raised.table_z is None
    for part, alone in zip(raised.parts, free.parts, strict=True):
        np.testing.assert_allclose(part.superquadric.scale, alone.superquadric.scale,
                                   rtol=1e-6)


def test_decompose_lying_object_pca_frame():
    pts = _bottle() @ Rotation.from_euler("ZYX", [0.3, 1.2, 0.0]).as_matrix().T
    model = decompose(pts, frame="pca", method="gmm", k=2)
    assert model.regions == ("top", "bottom")
    assert not model.vertical  # tilted 1.2 rad (69 deg) from vertical
    np.testing.assert_allclose(model.world_points, pts, atol=1e-12)
    assert np.linalg.det(model.input_T_object[:3, :3]) == pytest.approx(1.0)



def _lying_hammer(yaw):
    """Handle 24 x 2.6 x 2.2 cm along x (x -0.12..0.12), head 2.5 x 10 x 2.5 cm across its
    +x end, lying on the table; turned by ``yaw`` about the vertical."""
    handle = Superquadric([0.12, 0.013, 0.011], (0.1, 0.1), [0, 0, 0.0125]).sample_surface(
        2000, 1)
    head = Superquadric([0.0125, 0.05, 0.0125], (0.1, 0.1), [0.1325, 0, 0.0125]
                        ).sample_surface(1500, 2)
    return np.vstack([handle, head]) @ Rotation.from_euler("z", yaw).as_matrix().T


@pytest.mark.parametrize("yaw", [0.0, np.pi, 0.7, -2.4])
def test_a_lying_object_names_its_wider_end_bottom_whatever_its_yaw(yaw):
    # Length 0.27 m (three parts); the head end's lateral spread (10 cm) is ~4x the
    # handle end's (2.6 cm), so the head is `bottom` and the handle's end `top` however
    # the object is turned; the paper's naming alone would follow the yaw (top = the end
    # on the major axis' positive side).
    pts = _lying_hammer(yaw)
    model = decompose(pts)
    assert model.regions == ("top", "middle", "bottom") and not model.vertical
    head_dir = Rotation.from_euler("z", yaw).as_matrix()[:, 0]  # handle -> head, world
    along = model.world_points @ head_dir  # from the handle's centre; ends -0.12, 0.145
    bottom, top = model.part("bottom").indices, model.part("top").indices
    # The slabs are quarters along a world axis: along the object (yaw 0, pi) the head end
    # from 0.079 m and the handle end to -0.054 m; turned, slanted slabs at the same ends.
    assert along[bottom].min() > 0.075 and along[top].max() < -0.035
    axis = np.asarray(model.input_T_object)[:3, model.major_axis]
    # reversed exactly when the head is on the positive side of the segmentation axis
    assert model.segmentation.reversed == bool(axis @ head_dir > 0)


def test_lying_objects_with_alike_ends_and_standing_ones_keep_the_papers_naming():
    from graspkb.decomposition.segmentation import wider_end

    up = np.array([0.0, 0.0, 1.0])
    bar = Superquadric([0.12, 0.02, 0.015], (0.1, 0.1), [0, 0, 0.015]).sample_surface(3000, 3)
    assert wider_end(bar - bar.mean(axis=0), 0, up) == 0  # ends alike
    model = decompose(bar)
    assert not model.segmentation.reversed
    assert model.world_points[model.part("top").indices, 0].min() > 0.05  # + end is top
    # A standing object (height > half its length) is not lying, however unlike its ends.
    tall = _lying_hammer(0.0) * [1.0, 1.0, 12.0]  # 30 cm tall, 27 cm long
    assert wider_end(tall - tall.mean(axis=0), 0, up) == 0
    # A major axis across the long direction decides nothing.
    flat = _lying_hammer(0.0)
    assert wider_end(flat - flat.mean(axis=0), 1, up) == 0

def test_small_object_is_whole_with_graspable_band():
    cube = Superquadric([0.02, 0.02, 0.02], (0.1, 0.1)).sample_surface(1500, 0)
    model = decompose(cube, prior="box")
    (part,) = model.parts
    assert part.region == "whole" and part.primitive == "cube"
    z = model.points[part.graspable, model.major_axis]
    assert np.all(np.abs(z - model.points[:, model.major_axis].mean()) <= 0.01 + 1e-9)
    assert 0 < len(part.graspable) < len(part.indices)


def test_too_few_points_part_is_kept_unfitted():
    # Body z 0..0.14 plus 8 points of an antenna at z 0.19..0.20: length 0.20 m, so the
    # top quarter (z >= 0.15) holds only those 8.
    body = Superquadric([0.04, 0.04, 0.07], (0.1, 1.0), [0, 0, 0.07]).sample_surface(2400, 1)
    rng = np.random.default_rng(0)
    antenna = np.c_[rng.uniform(-0.003, 0.003, (8, 2)), np.linspace(0.19, 0.20, 8)]
    model = decompose(np.vstack([body, antenna]))
    top = model.part("top")
    assert not top.fitted and top.superquadric is None and top.primitive is None
    assert "8 points, fewer than the 20" in top.reason
    assert model.part("bottom").fitted


def test_decompose_rejects_bad_input():
    pts = _bottle()
    with pytest.raises(ValueError, match="unknown method 'kmeans'; use one of"):
        decompose(pts, method="kmeans")
    with pytest.raises(ValueError, match="unknown frame"):
        decompose(pts, frame="world")
    with pytest.raises(ValueError, match="unknown prior 'cone'"):
        decompose(pts, prior="cone")
    with pytest.raises(ValueError, match="planar"):
        decompose(np.c_[pts[:, :2], np.zeros(len(pts))])
    with pytest.raises(ValueError, match="collinear"):
        decompose(np.outer(np.linspace(0, 1, 50), [0, 0, 1]))
    with pytest.raises(ValueError, match="identical"):
        decompose(np.ones((50, 3)))
    with pytest.raises(ValueError, match=r"k must be in 1\.\.3"):
        decompose(pts, method="gmm", k=5)
    with pytest.raises(ValueError, match="no 'middle' part"):
        decompose(pts, method="gmm", k=2).part("middle")


def test_json_plot_and_glb_through_the_cli(tmp_path, capsys):
    import json

    import trimesh

    from graspkb.decomposition.io import save_cloud
    from graspkb.synthesis.cli import main

    cloud = tmp_path / "bottle.ply"
    save_cloud(cloud, _bottle())
    out_json, out_png, out_glb = (tmp_path / n for n in ("m.json", "m.png", "m.glb"))
    status = main(["decompose", str(cloud), "--json", str(out_json), "--plot", str(out_png),
                   "--export", str(out_glb)])
    assert status == 0
    out = capsys.readouterr().out
    assert "major axis z (vertical)" in out and "parts above the table z = 0.000" in out
    rows = out.splitlines()[2:]
    assert [r.split()[0] for r in rows] == ["top", "middle", "bottom"]
    assert rows[0].split()[2] == "cylinder"
    data = json.loads(out_json.read_text())
    part = data["parts"][0]
    sq = part["superquadric"]
    assert part["region"] == "top" and sq["primitive"] == "cylinder"
    assert {"a1", "e2", "psi", "cx", "volume", "rotation", "margin"} <= set(sq)
    assert np.asarray(sq["rotation"]).shape == (3, 3)
    assert data["table_z"] == 0.0
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    scene = trimesh.load(out_glb)
    assert len(scene.geometry) == 4  # the points and three superquadric meshes
    assert main(["decompose", str(cloud), "--no-table", "--json", str(out_json)]) == 0
    assert "table" not in capsys.readouterr().out
    assert json.loads(out_json.read_text())["table_z"] is None


def test_cli_warns_of_a_cloud_off_the_table_frame(tmp_path, caplog):
    # the standing / lying call reads z as up: a cloud 0.8 m up (a camera's frame) is warned
    from graspkb.decomposition.io import save_cloud
    from graspkb.synthesis.cli import main

    cloud = save_cloud(tmp_path / "up.ply", _bottle() + [0.0, 0.0, 0.8])
    with caplog.at_level("WARNING", logger="graspkb.decomposition.io"):
        assert main(["decompose", str(cloud)]) == 0
    assert "the cloud's lowest point is 0.800 m above the table top" in caplog.text


def test_cli_user_errors_exit_2(tmp_path, capsys):
    from graspkb.synthesis.cli import main

    assert main(["decompose", str(tmp_path / "missing.ply")]) == 2
    cloud = tmp_path / "c.npy"
    np.save(cloud, _bottle())
    assert main(["decompose", str(cloud), "--method", "gmm", "--k", "x"]) == 2
    assert "--k must be an integer 1..3 or 'bic'" in capsys.readouterr().err


@pytest.mark.parametrize("order", ["C", "F"])
def test_decompose_leaves_the_callers_cloud_alone(order):
    """A read-only cloud in either memory order goes through untouched (an in-place centring
    of a Fortran-ordered cloud once moved the caller's points and zeroed the frame's
    origin), and the object frame maps the model's points back onto the input."""
    from graspkb.datasets import make_object, render_cloud

    pts, _ = render_cloud(make_object("bottle"), view="partial", resolution=(160, 120),
                          seed=0)
    cloud = np.array(pts + [0.3, -0.2, 0.0], order=order)
    cloud.setflags(write=False)
    before = cloud.copy()
    model = decompose(cloud)
    assert np.array_equal(cloud, before)
    back = model.points @ model.input_T_object[:3, :3].T + model.input_T_object[:3, 3]
    assert back.shape == cloud.shape and np.allclose(back, cloud, atol=1e-12)
    # the origin is the centroid of the cloud: 0.3 m, -0.2 m off the world's
    assert np.allclose(model.input_T_object[:3, 3], before.mean(axis=0), atol=1e-12)
