"""Everyday objects: sizes, resting pose, Eq. 6 region labels, export to OBJ and URDF."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from graspkb.datasets.objects import OBJECTS, make_object, region_bounds, region_labels


def test_catalogue_has_the_papers_objects_and_six_more():
    paper = {"bottle", "ladle", "mug", "rubik_cube", "sponge", "spray_bottle", "wiimote",
             "nunchuck", "wooden_cat"}
    assert paper <= set(OBJECTS)
    assert len(set(OBJECTS) - paper) >= 6


@pytest.mark.parametrize("name", OBJECTS)
def test_object_rests_on_the_table_centred(name):
    obj = make_object(name)
    lo, hi = obj.bounds
    assert lo[2] == pytest.approx(0.0, abs=1e-9)
    assert (lo[:2] + hi[:2]) / 2 == pytest.approx([0.0, 0.0], abs=1e-9)
    assert 0.02 < obj.extents.max() < 0.45  # real tabletop sizes, metres
    assert obj.mass > 0
    for task, table in obj.part_preferences.items():
        assert set(table) == set(obj.regions), task
        assert sum(table.values()) == pytest.approx(1.0)
    assert set(obj.grasp_preferences) == set(obj.regions)


def test_eq6_boundaries_by_hand():
    # 0.20 m long: quarters of 5 cm; 0.06 m: two halves; 0.04 m: one segment.
    assert region_bounds(0.0, 0.20) == {"top": pytest.approx((0.15, 0.20)),
                                        "middle": pytest.approx((0.05, 0.15)),
                                        "bottom": pytest.approx((0.0, 0.05))}
    assert region_bounds(0.0, 0.06) == {"top": pytest.approx((0.03, 0.06)),
                                        "bottom": pytest.approx((0.0, 0.03))}
    assert region_bounds(0.0, 0.04) == {"whole": (0.0, 0.04)}
    labels = region_labels([0.01, 0.049, 0.051, 0.149, 0.151], region_bounds(0.0, 0.20))
    assert labels.tolist() == ["bottom", "bottom", "middle", "middle", "top"]


def test_bottle_neck_is_its_top_part_when_standing():
    bottle = make_object("bottle")
    assert bottle.standing and bottle.major_axis == 2
    assert bottle.part("neck").region == "top"
    assert bottle.part("cap").region == "top"
    assert bottle.part("body").region == "middle"
    # The top region is the top quarter of the 0.21 m height: z >= 0.1575.
    assert bottle.regions["top"][0] == pytest.approx(0.75 * 0.21)


def test_mug_is_longer_across_than_tall_so_its_handle_is_the_top_region():
    mug = make_object("mug")
    assert mug.major_axis == 1  # y: body 8.2 cm + handle, height 9.5 cm (core Fig. 5)
    assert mug.part("handle").region == "top"
    assert mug.part("body").region == "middle"
    assert mug.part_preferences["pick_pour"]["top"] > mug.part_preferences["pick_pour"]["bottom"]


@pytest.mark.parametrize("name", OBJECTS)
def test_part_labels_agree_with_the_geometry(name):
    obj = make_object(name, seed=3)
    axis = obj.major_axis
    for part in obj.parts:
        pts, _ = trimesh.sample.sample_surface(part.mesh, 4000, seed=11)
        labels = obj.region_of(pts)
        span = np.ptp(part.mesh.vertices[:, axis]) / obj.extents[axis]
        if part.region == "whole":
            assert span >= 0.85, part.name
        else:
            shares = {r: np.mean(labels == r) for r in obj.regions}
            assert max(shares, key=shares.get) == part.region, (part.name, shares)


def test_seeded_instances_vary_deterministically():
    a, b, c = make_object("can", seed=1), make_object("can", seed=1), make_object("can", seed=2)
    nominal = make_object("can")
    assert np.allclose(a.extents, b.extents)
    assert not np.allclose(a.extents, c.extents)
    assert np.all(np.abs(a.extents / nominal.extents - 1) < 0.05)
    assert a.mass / nominal.mass == pytest.approx(a.volume / nominal.volume, rel=1e-6)


def test_hammer_centre_of_mass_sits_towards_its_steel_head():
    hammer = make_object("hammer")
    head_y = hammer.part("head").mesh.centroid[1]  # at -y: the wider end is the bottom
    assert head_y < hammer.center_mass[1] < 0
    assert np.all(np.linalg.eigvalsh(hammer.inertia) > 0)


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(ValueError, match="unknown object 'teapot'; valid objects: bottle"):
        make_object("teapot")
    assert make_object("wii-mote").name == "wiimote"


def test_impossible_sizes_are_refused():
    with pytest.raises(ValueError, match="objects must be between"):
        make_object("cereal_box", scale=20.0)
    with pytest.raises(ValueError, match="scale must be a positive finite number"):
        make_object("mug", scale=-1.0)
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        make_object("mug", seed=-3)


def test_obj_export_round_trips(tmp_path):
    mug = make_object("mug")
    path = mug.to_obj(tmp_path / "mug.obj", centered=True)
    loaded = trimesh.load(path, force="mesh", process=False)
    assert np.allclose(loaded.bounds, mug.bounds - mug.centroid, atol=1e-6)


def test_urdf_loads_in_pybullet_with_the_mass_and_convex_parts(tmp_path):
    pybullet = pytest.importorskip("pybullet")
    hammer = make_object("hammer")
    path = hammer.to_urdf(tmp_path / "hammer.urdf")
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(path), physicsClientId=client)
        assert pybullet.getDynamicsInfo(body, -1, physicsClientId=client)[0] == \
            pytest.approx(0.6, rel=1e-4)
        shapes = pybullet.getCollisionShapeData(body, -1, physicsClientId=client)
        assert len(shapes) == len(hammer.convex_pieces) == 3
        lo, hi = pybullet.getAABB(body, -1, physicsClientId=client)
        # pybullet pads AABBs by a few mm of collision margin.
        assert np.allclose(lo, hammer.bounds[0], atol=0.01)
        assert np.allclose(hi, hammer.bounds[1], atol=0.01)
    finally:
        pybullet.disconnect(client)
    with pytest.raises(ValueError, match="must end in .urdf"):
        hammer.to_urdf(tmp_path / "hammer.xml")


def test_every_urdf_stands_still_on_a_table(tmp_path):
    """Dropped 1 mm onto a plane, each object stays as it normally stands (tilt < 5 deg)."""
    pybullet = pytest.importorskip("pybullet")
    client = pybullet.connect(pybullet.DIRECT)
    try:
        pybullet.setGravity(0, 0, -9.81, physicsClientId=client)
        plane = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=client)
        pybullet.createMultiBody(0, plane, physicsClientId=client)
        for name in OBJECTS:
            obj = make_object(name)
            body = pybullet.loadURDF(str(obj.to_urdf(tmp_path / name / f"{name}.urdf")),
                                     basePosition=[0, 0, 0.001], physicsClientId=client)
            assert pybullet.getDynamicsInfo(body, -1, physicsClientId=client)[0] == \
                pytest.approx(obj.mass, rel=1e-4)
            for _ in range(240):  # 1 s at pybullet's 240 Hz
                pybullet.stepSimulation(physicsClientId=client)
            _, quat_xyzw = pybullet.getBasePositionAndOrientation(body, physicsClientId=client)
            up = np.reshape(pybullet.getMatrixFromQuaternion(quat_xyzw), (3, 3))[2, 2]
            assert np.degrees(np.arccos(min(1.0, up))) < 5.0, name
            pybullet.removeBody(body, physicsClientId=client)
    finally:
        pybullet.disconnect(client)


@pytest.mark.parametrize("name", OBJECTS)
def test_ground_truth_regions_are_named_as_decomposition_names_them(name):
    # Learning votes contacts into the decomposition's regions and compares them with the
    # logged ground truth, so both must call the same end top; for a lying object with a
    # clearly wider end (the hammer's head, the ladle's bowl, the screwdriver's handle)
    # that end is the bottom in both (decomposition.segmentation.wider_end).
    from graspkb.decomposition import decompose

    obj = make_object(name)
    pts = np.asarray(trimesh.sample.sample_surface(obj.mesh, 6000, seed=5)[0])
    model = decompose(pts)
    if model.major_axis != obj.major_axis:
        # Eq. 1 measures between two extreme POINTS: on a box's or a ball's flat or round
        # faces they can lie farther apart along another axis than along the longest
        # extent, so the slabs themselves differ (cube, ball, cereal box).
        assert name in ("rubik_cube", "cereal_box", "tennis_ball"), name
        return
    named = np.full(len(pts), "", dtype=object)
    for part in model.parts:
        named[part.indices] = part.region
    assert np.mean(named == obj.region_of(pts)) >= 0.95, (name, model.segmentation.reversed)
