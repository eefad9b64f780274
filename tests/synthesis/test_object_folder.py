"""``synthesis.object_folder``: objects of a folder (the YCB packaging), as they rest."""

import numpy as np
import pytest

from graspkb.synthesis.object_folder import folder_scene, read_object_folder, resting_poses


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """Two objects: a 4 x 6 x 10 cm brick as a URDF (model.urdf + its mesh), and a 5 cm
    cube as a bare mesh; a folder without an object is ignored."""
    import trimesh

    root = tmp_path_factory.mktemp("objects")
    (root / "brick").mkdir()
    trimesh.creation.box(extents=(0.04, 0.06, 0.10)).export(root / "brick" / "brick.obj")
    (root / "brick" / "model.urdf").write_text(
        '<?xml version="1.0"?><robot name="brick"><link name="base"><inertial>'
        '<mass value="0.1"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" '
        'izz="1e-3"/></inertial><visual><geometry><mesh filename="brick.obj"/></geometry>'
        '</visual><collision><geometry><mesh filename="brick.obj"/></geometry></collision>'
        "</link></robot>")
    (root / "cube").mkdir()
    trimesh.creation.box(extents=(0.05, 0.05, 0.05)).export(root / "cube" / "cube.stl")
    (root / "notes").mkdir()
    return root


def test_a_folder_holds_urdfs_and_meshes(folder, tmp_path):
    objects = read_object_folder(folder)
    assert [(o.name, o.source.name) for o in objects] == [("brick", "model.urdf"),
                                                        ("cube", "cube.stl")]
    assert np.allclose(objects[0].mesh.extents, [0.04, 0.06, 0.10])
    with pytest.raises(ValueError, match="holds no object subfolder"):
        read_object_folder(tmp_path)


def test_a_brick_rests_on_a_face_and_its_instance_lies_on_the_table(folder):
    brick = read_object_folder(folder)[0]
    rests = resting_poses(brick, drops=6, seed=0)
    assert sum(n for _, n in rests) == 6 and len(rests) <= 6  # on one of its six faces
    for R, _ in rests:  # a face down: the world's up is a body axis
        up = R.T @ [0.0, 0.0, 1.0]
        assert np.max(np.abs(up)) == pytest.approx(1.0, abs=0.02)
    sc = folder_scene(brick, rests, 0)
    low = (np.asarray(brick.mesh.vertices) @ sc.world_T_body[:3, :3].T
           + sc.world_T_body[:3, 3])[:, 2].min()
    assert low == pytest.approx(0.0, abs=1e-9)
    assert len(sc.points) > 100 and sc.points[:, 2].min() > -0.01
    assert sc.points[:, 2].max() < 0.11


def test_evaluate_takes_a_folder_of_objects(folder):
    from graspkb.synthesis.evaluation import evaluate, format_report

    report = evaluate([str(folder)], instances=1, methods=("power_side",))
    assert list(report["per_object"]) == ["brick", "cube"] and len(report["trials"]) == 2
    brick, cube = report["trials"]
    assert brick["simulation"]["mass"] == pytest.approx(0.1)  # the URDF's
    assert brick["simulation"]["simulated_object"] == "URDF"
    assert cube["simulation"]["simulated_object"] == "mesh (V-HACD convex decomposition)"
    assert "brick" in format_report(report)


def test_a_bundled_object_under_the_folders_protocol_rests_as_it_fell():
    from graspkb.synthesis.object_folder import bundled_scene

    sc = bundled_scene("can", 0)
    mesh = sc.obj.mesh  # the instance's own shape (EverydayObject), placed as it rests
    low = (np.asarray(mesh.vertices) @ sc.world_T_body[:3, :3].T + sc.world_T_body[:3, 3])
    assert low[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    assert sc.seed == bundled_scene("can", 0).seed and len(sc.points) > 100
