import json
from dataclasses import replace

import numpy as np
import pytest

from graspkb.kb import constants as C
from graspkb.synthesis.alignment import align_grasp
from graspkb.synthesis.sim.controller import grip_strength
from graspkb.synthesis.sim.result import Attempt, result_json
from graspkb.synthesis.sim.runner import execute
from graspkb.synthesis.sim.spec import GraspSpec
from tests.synthesis.shapes import BOX, box_urdf, standing_pose, top_grasp, write_grasp_list


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    return box_urdf(tmp_path_factory.mktemp("box") / "box.urdf")


def test_top_power_grasp_lifts_the_box(box):
    attempts = execute([top_grasp()], box, world_T_body=standing_pose())
    (a,) = attempts
    assert isinstance(a, Attempt)
    assert a.success, a.reason
    assert a.lift_height >= C.SIM_SUCCESS_LIFT
    assert sum(force > 0 for force in a.contacts.values()) >= 2
    assert a.to_dict()["grasp"] == "g3"


def test_top_power_grasp_lifts_the_bundled_cereal_box():
    from graspkb import datasets

    obj = datasets.make_object("cereal_box")
    w, _, h = (float(e) for e in obj.extents)  # 0.07 m across the fingers, 0.27 m tall
    R = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # palm down, fingers +x
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.array([0.0, 0.0, h / 2]) - C.HAND_WRIST_TO_PALM * R[:, 2]
    pre = T.copy()
    pre[2, 3] += 0.10
    world_T_centre = np.eye(4)
    world_T_centre[2, 3] = h / 2  # grasp poses in a frame at the box centre
    T, pre, _ = align_grasp("right", "g11", w, T, pre, world_T_centre, depth=h / 2)
    grasp = {"grasp": "g11", "approach": "top", "part": "top", "object_T_grasp": T,
             "object_T_pregrasp": pre, "aperture": w, "depth": h / 2}
    (a,) = execute([grasp], obj, world_T_object=world_T_centre)
    assert a.success, a.reason
    assert a.lift_height > C.SIM_SUCCESS_LIFT


def test_the_executed_wrist_is_the_listed_one_and_the_result_says_how_the_hand_closed(box):
    # execute runs the listed poses, no shift of its own: the wrist that closed is the
    # listed object_T_grasp to 1 mm and 0.5 degrees; the result keeps it and every joint
    from graspkb.synthesis.hand import HandModel

    grasp = top_grasp("g14")
    (a,) = execute([grasp], box, world_T_body=standing_pose())
    listed, closed = grasp["object_T_grasp"], a.closed.object_T_wrist
    assert np.linalg.norm(closed[:3, 3] - listed[:3, 3]) < 0.001
    cos = (np.trace(listed[:3, :3].T @ closed[:3, :3]) - 1.0) / 2.0
    assert np.degrees(np.arccos(min(cos, 1.0))) < 0.5
    entry = json.loads(json.dumps(a.to_dict()))["closed"]
    assert np.allclose(entry["object_T_wrist"], closed)
    names = HandModel("right").joint_names
    assert list(entry["joints"]) == list(names) and len(names) >= 20
    # a tripod's thumb flexed away from its open pre-shape
    q_open = dict(zip(names, HandModel("right").pregrasp_posture("g14"), strict=True))
    assert max(abs(entry["joints"][n] - q_open[n]) for n in names) > 0.1


def test_the_lift_waits_for_the_grip_to_converge(box):
    # A tripod (g14) takes the handover paper's set-points (Eq. 6.1): on the 0.2 kg box,
    # g = 2.5 * 0.2 * 9.81 / 0.8 = 6.13 N for the thumb and g / 2 = 3.07 N for the index
    # and middle. The lift begins only once each presses 90 % of its set-point.
    (a,) = execute([top_grasp("g14")], box, world_T_body=standing_pose())
    assert a.success, a.reason
    g = C.GRIP_SAFETY * 0.2 * 9.81 / min(C.SIM_HAND_FRICTION, C.SIM_OBJECT_FRICTION)
    assert g == pytest.approx(6.13, abs=0.01)
    f = a.lift_contacts
    assert f["thumb"] >= C.GRIP_CONVERGED * g
    assert f["index"] >= C.GRIP_CONVERGED * g / 2 and f["middle"] >= C.GRIP_CONVERGED * g / 2
    assert f["ring"] == f["little"] == 0.0  # not part of a tripod
    assert a.to_dict()["lift_contacts"]["thumb"] == pytest.approx(f["thumb"], abs=1e-4)


def test_grasp_far_from_the_object_fails_and_the_next_is_tried(box):
    far = top_grasp(offset=(0.0, 0.5, 0.0))
    attempts = execute([far, {**top_grasp(), "rank": 2}], box, world_T_body=standing_pose())
    assert [a.success for a in attempts] == [False, True]
    assert attempts[0].reason.startswith("no finger reached")
    assert attempts[0].failure == "no finger reached the object"
    assert attempts[0].disturbance is None and not attempts[0].success_b
    assert attempts[0].lift_height == 0.0
    doc = result_json(attempts, task="pick_lift")
    assert doc["graspkb"] == "execution-result" and doc["success"]
    json.dumps(doc)
    # what was simulated: the URDF's 0.2 kg, its inertia, the friction coefficients
    sim = doc["simulation"]
    assert sim["simulated_object"] == "URDF" and sim["mass"] == pytest.approx(0.2)
    assert sim["inertia_from"].startswith("trimesh, the URDF's collision geometry")
    assert sim["friction"] == {"object": 0.8, "hand": 1.0, "table": 0.5, "spinning": 0.002,
                               "rolling": 0.0001}


def test_results_are_deterministic_for_a_seed(box):
    kwargs = dict(world_T_body=standing_pose(), seed=3, noise=0.004)
    a = execute([top_grasp("g11")], box, **kwargs)[0]
    b = execute([top_grasp("g11")], box, **kwargs)[0]
    assert (a.success, a.lift_height, a.contacts, a.slip) == (
        b.success, b.lift_height, b.contacts, b.slip)


def test_grip_strength_is_eq_6_1():
    # g = 2/3 * 6 + 1/3 * (3 + 3) = 6 N
    assert grip_strength({"thumb": 6.0, "index": 3.0, "middle": 3.0}) == pytest.approx(6.0)


def test_bad_input(box, tmp_path):
    with pytest.raises(ValueError, match="no grasps to execute"):
        execute([], box)
    with pytest.raises(ValueError, match="attempts must be >= 1"):
        execute([top_grasp()], box, attempts=0)
    with pytest.raises(FileNotFoundError, match="object file not found"):
        execute([top_grasp()], str(tmp_path / "missing.obj"))
    with pytest.raises(ValueError, match="unknown object 'teapot'"):
        execute([top_grasp()], "teapot")
    with pytest.raises(ValueError, match="lacks grasp/object_T_pregrasp"):
        GraspSpec.from_any({"grasp": "g1"}, 1)
    with pytest.raises(ValueError, match=r"object_T_grasp must be a finite \(4, 4\) pose"):
        GraspSpec.from_any({**top_grasp(), "object_T_grasp": np.eye(3)}, 1)


# ----------------------------------------------------------------------------- CLI


def test_cli_execute_writes_the_result_for_feedback(tmp_path, capsys):
    from graspkb.synthesis.cli import main

    # a box URDF whose frame is on the table (box centre 0.06 m up), as bundled objects
    standing = box_urdf(tmp_path / "box.urdf")
    text = standing.read_text().replace(
        "<collision>", f'<collision><origin xyz="0 0 {BOX[2] / 2}"/>').replace(
        "<inertial>", f'<inertial><origin xyz="0 0 {BOX[2] / 2}"/>')
    standing.write_text(text)
    grasps = write_grasp_list(tmp_path / "grasps.json", [top_grasp()])
    status = main(["execute", str(standing), "--grasps", str(grasps), "--json",
                   str(tmp_path / "result.json"), "--attempts", "1"])
    out = capsys.readouterr().out
    assert status == 0, out
    assert "success after 1 attempt(s)" in out
    doc = json.loads((tmp_path / "result.json").read_text())
    assert doc["graspkb"] == "execution-result" and doc["task"] == "pick_lift"
    assert doc["hand"] == "right"  # the grasp list's, the hand replay uses again
    assert doc["attempts"][0]["grasp"] == "g3" and doc["attempts"][0]["success"] is True
    # the result replays: the same grasp on the same object, again a success
    assert main(["replay", str(tmp_path / "result.json")]) == 0
    assert "lifted" in capsys.readouterr().out


def test_cli_execute_warns_when_the_hand_is_not_the_grasp_lists(box, tmp_path, caplog):
    from graspkb.synthesis.cli import main

    grasps = write_grasp_list(tmp_path / "grasps.json", [top_grasp()])  # a right-hand list
    out = tmp_path / "result.json"
    with caplog.at_level("WARNING", logger="graspkb.synthesis.commands.sim"):
        assert main(["execute", str(box), "--grasps", str(grasps), "--hand", "left",
                     "--attempts", "1", "--json", str(out)]) == 0
    assert "computed for the right hand; the left hand meets them mirrored" in caplog.text
    assert json.loads(out.read_text())["hand"] == "left"  # what executed, for replay


def test_cli_execute_bad_input_exits_2(box, tmp_path, capsys):
    from graspkb.synthesis.cli import main

    not_a_list = tmp_path / "x.json"
    not_a_list.write_text(json.dumps({"graspkb": "something-else"}))
    assert main(["execute", str(box), "--grasps", str(not_a_list)]) == 2
    assert "not a graspkb grasp list" in capsys.readouterr().err
    grasps = write_grasp_list(tmp_path / "grasps.json", [top_grasp()])
    assert main(["execute", str(tmp_path / "nothing.ply"), "--grasps", str(grasps)]) == 2
    assert "not found" in capsys.readouterr().err
    for argv in (["execute", str(box), "--grasps", str(grasps), "--attempts", "0"],
                 ["evaluate", "--instances", "0"]):
        with pytest.raises(SystemExit) as exc:  # argparse's usage error, exit 2
            main(argv)
        assert exc.value.code == 2
        assert f"argument {argv[-2]}: expected an integer >= 1, got '0'" in \
            capsys.readouterr().err
    assert main(["replay", str(tmp_path / "missing.json")]) == 2
    capsys.readouterr()
    # --scale rescales a cloud's coordinates, nothing else
    assert main(["execute", str(box), "--grasps", str(grasps), "--scale", "0.001"]) == 2
    assert "--scale applies to a point-cloud file; a mesh, a URDF or a bundled object is " \
           "simulated in metres" in capsys.readouterr().err
    assert main(["execute", "mug", "--task", "pick_lift", "--scale", "0.001"]) == 2
    assert "--scale applies to a point-cloud file" in capsys.readouterr().err


def test_gui_without_display_falls_back_to_headless(box, monkeypatch, caplog):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    far = top_grasp(offset=(0.0, 0.5, 0.0))
    attempts = execute([far], box, world_T_body=standing_pose(), gui=True)
    assert len(attempts) == 1
    assert "no display" in caplog.text


def _simulated(obj):
    """Dynamics pybullet simulates for a SimObject: total mass (kg), inertia diagonal of
    the base (kg m^2), the base's lateral friction."""
    from graspkb.synthesis.sim.scene import connect

    bullet = connect()
    try:
        uid = obj.create(bullet)
        info = bullet.getDynamicsInfo(uid, -1)
        mass = sum(bullet.getDynamicsInfo(uid, k)[0] for k in range(-1, bullet.getNumJoints(uid)))
        return mass, np.sort(info[2]), info[1]
    finally:
        bullet.disconnect()


def test_mesh_object_is_decomposed_and_weighed_and_its_inertia_is_the_meshs(tmp_path):
    import trimesh

    from graspkb.synthesis.sim.objects import load_object

    mesh = trimesh.creation.box(extents=(0.05, 0.05, 0.10))  # centred at the origin
    mesh.export(tmp_path / "brick.obj")
    obj = load_object(tmp_path / "brick.obj")
    assert obj.convex_parts and obj.urdf is None
    # 0.05 * 0.05 * 0.10 m^3 at the bulk density: 0.0625 kg
    assert obj.mass == pytest.approx(2.5e-4 * C.SIM_OBJECT_DENSITY, rel=1e-6)
    # raised onto the table: its lowest point (z = -0.05) ends 1 mm above z = 0
    assert obj.world_T_body[2, 3] == pytest.approx(0.051)
    # a solid box's inertia, m / 12 (b^2 + c^2): 2.6e-5 about z, 6.5e-5 about x and y,
    # what pybullet simulates (its own estimate of a mesh shape is a box around it)
    m = obj.mass
    box = np.sort([m / 12 * (0.05**2 + 0.10**2)] * 2 + [m / 12 * (2 * 0.05**2)])
    mass, inertia, friction = _simulated(obj)
    assert mass == pytest.approx(m, rel=1e-6)
    assert inertia == pytest.approx(box, rel=1e-4)
    assert friction == C.SIM_OBJECT_FRICTION
    physics = obj.physics()
    assert physics["simulated_object"] == "mesh (V-HACD convex decomposition)"
    assert physics["mass_from"] == "the mesh's volume (250 cm^3) x 250 kg/m^3"
    assert physics["friction"]["object"] == C.SIM_OBJECT_FRICTION


def test_a_bundled_object_is_simulated_with_its_urdfs_mass_and_inertia():
    from graspkb import datasets
    from graspkb.synthesis.sim.objects import load_object

    everyday = datasets.make_object("mug")
    mass, inertia, _ = _simulated(load_object(everyday))
    assert mass == pytest.approx(everyday.mass, rel=1e-5)
    assert inertia == pytest.approx(np.linalg.eigvalsh(everyday.inertia), rel=1e-3)


def test_the_controller_weighs_every_link(tmp_path):
    # a 0.2 kg box with a fixed 0.3 kg block: the set-points are for 0.5 kg
    from graspkb.synthesis.hand import HandModel
    from graspkb.synthesis.sim.scene import Simulation

    text = box_urdf(tmp_path / "two.urdf").read_text().replace("</robot>", (
        '<link name="block"><inertial><mass value="0.3"/><inertia ixx="1e-4" ixy="0" '
        'ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial><collision><geometry><box '
        'size="0.02 0.02 0.02"/></geometry></collision></link><joint name="fix" '
        'type="fixed"><parent link="box"/><child link="block"/><origin xyz="0 0 0.07"/>'
        "</joint></robot>"))
    (tmp_path / "two.urdf").write_text(text)
    from graspkb.synthesis.sim.objects import load_object

    sim = Simulation(HandModel("right"))
    try:
        sim.reset(load_object(tmp_path / "two.urdf", world_T_body=standing_pose()))
        assert sim.object_mass() == pytest.approx(0.5)
    finally:
        sim.close()


def test_cloud_object_is_built_from_superquadrics(rng):
    from graspkb.synthesis.sim.objects import load_object

    # points on a 6 x 6 x 12 cm box standing on the table
    u = rng.uniform(-1.0, 1.0, size=(3000, 3))
    face = rng.integers(0, 3, 3000)
    u[np.arange(3000), face] = np.sign(u[np.arange(3000), face])
    points = u * [0.03, 0.03, 0.06] + [0.0, 0.0, 0.06]
    obj = load_object(points)
    assert len(obj.convex_parts) >= 1 and obj.part_centres
    lo, hi = C.SIM_OBJECT_MASS_RANGE
    assert lo <= obj.mass <= hi
    assert obj.physics()["simulated_object"] == "fitted superquadrics"
    assert obj.inertia is not None and np.all(np.linalg.eigvalsh(obj.inertia) > 0)
    lowest = min(float((v @ obj.world_T_body[:3, :3].T + obj.world_T_body[:3, 3])[:, 2].min())
                 for v in obj.convex_parts)
    assert lowest == pytest.approx(0.001, abs=1e-6)


# ----------------------------------------------------------------------------- poses far away


def _box_model():
    """The 4.5 x 4.5 x 12 cm box as a decomposition: one part 'whole', centred in its frame."""
    from types import SimpleNamespace

    from graspkb.decomposition.superquadric import Superquadric

    sq = Superquadric(np.array(BOX) / 2, (0.1, 0.1))
    return SimpleNamespace(parts=(SimpleNamespace(region="whole", superquadric=sq),),
                           input_T_object=standing_pose())


def test_a_grasp_far_from_its_part_is_refused(box):
    # 100 m from its part is not a grasp of this object, it is another object's (or
    # frame's) pose: refused before any simulation
    grasp = top_grasp(offset=(100.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"grasp 1 \(g3\) lies 100 m from the centre of its "
                                         r"part 'whole', more than 0.3 m: its pose is not of "
                                         r"this object"):
        execute([grasp], box, model=_box_model())
    pre_far = top_grasp()
    pre_far["object_T_pregrasp"] = pre_far["object_T_grasp"].copy()
    pre_far["object_T_pregrasp"][0, 3] += 2.0  # 2 m from the grasp instead of 0.1 m
    with pytest.raises(ValueError, match=r"grasp 1 \(g3\): its pre-grasp lies 2 m from"):
        execute([pre_far], box, model=_box_model())


def _mug_candidates():
    from graspkb.decomposition import decompose
    from graspkb.synthesis.evaluation import scene
    from graspkb.synthesis.planning.query import synthesize

    model = decompose(scene("mug", 0).points, random_state=0)
    return model, synthesize(model, None, task="pick_lift")


def test_the_offset_bound_spares_real_candidates():
    # The mug of the evaluation (instance 0): every feasible candidate's palm centre lies
    # within half the bound of its part's centre
    from graspkb.kb.constants import SIM_MAX_POSE_OFFSET
    from graspkb.synthesis.hand import HandModel

    model, candidates = _mug_candidates()
    centres = {p.region: p.superquadric.translation for p in model.parts if p.superquadric}
    palm = HandModel("right").palm_centre
    distances = [np.linalg.norm(c.object_T_grasp[:3, :3] @ palm + c.object_T_grasp[:3, 3]
                                - centres[c.part]) for c in candidates]
    assert len(distances) > 20 and max(distances) < SIM_MAX_POSE_OFFSET / 2


def test_listed_candidates_hold_their_part_centre_at_the_grasp_types_holding_point():
    # The planner aligns: the grasp type's holding point (HandModel.grasp_centre) sits on
    # the part centre across the palm (hand x) and along the fingers (hand z); along the
    # palm normal (hand y) the hand stops at the part's surface. A raise off the table
    # (lift) moves both along the world's vertical, which is the mug's z.
    from graspkb.synthesis.hand import HandModel

    model, candidates = _mug_candidates()
    hand = HandModel("right")
    centres = {p.region: p.superquadric.translation for p in model.parts if p.superquadric}
    checked = 0
    for c in candidates:
        holding = hand.grasp_centre(c.grasp, c.aperture)
        G = c.object_T_grasp
        centre = centres[c.part] + [0.0, 0.0, c.lift]  # lifted with the hand
        in_hand = G[:3, :3].T @ (centre - G[:3, 3])
        if c.lift == 0.0:
            assert in_hand[[0, 2]] == pytest.approx(holding[[0, 2]], abs=1e-9), c
            checked += 1
    assert checked >= 10


# ----------------------------------------------------------------------------- result, record


def _attempt(spec, success=True):
    return Attempt(rank=spec.rank, grasp=spec.grasp, approach=spec.approach, part=spec.part,
                   primitive=None, variant=None, success=success, lift_height=0.09,
                   contacts=dict.fromkeys(("thumb", "index", "middle", "ring", "little"), 1.0),
                   grip_strength=2.0, slip=0.0, wall_time=1.0, sim_time=3.0, reason="lifted",
                   spec=spec)


def test_the_result_holds_what_was_executed():
    spec = GraspSpec.from_any(top_grasp(), 1)
    doc = result_json([_attempt(spec)], task="pick_lift", obj="box.urdf", hand="right",
                      world_T_object=standing_pose(), model=_box_model(), seed=3,
                      grasps_sha256="ab" * 32)
    doc = json.loads(json.dumps(doc))  # as the file holds it
    entry = doc["attempts"][0]
    again = GraspSpec.from_any(entry, 1)  # replay's spec: the very poses, bit for bit
    assert np.array_equal(again.object_T_grasp, spec.object_T_grasp)
    assert np.array_equal(again.object_T_pregrasp, spec.object_T_pregrasp)
    assert again.aperture == BOX[0] and again.depth == BOX[2] / 2 and again.part == "whole"
    assert doc["seed"] == 3 and doc["world_T_object"][2][3] == BOX[2] / 2
    assert doc["grasps_sha256"] == "ab" * 32
    (part,) = doc["model"]["parts"]
    assert part["region"] == "whole" and part["superquadric"]["a3"] == BOX[2] / 2
    # an attempt without its spec (a hand-built Attempt) writes no poses
    assert "object_T_grasp" not in replace(_attempt(spec), spec=None).to_dict()


def test_the_stored_model_reads_back_exactly():
    from scipy.spatial.transform import Rotation

    from graspkb.decomposition.superquadric import Superquadric
    from graspkb.synthesis.sim.result import model_from_grasp_list, model_to_dict

    R = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix()
    model = _box_model()
    model.parts[0].superquadric = Superquadric(np.array([0.02, 0.03, 0.05]), (0.3, 0.8),
                                               np.zeros(3), R)
    doc = json.loads(json.dumps({"object": model_to_dict(model),
                                 "world_T_object": standing_pose().tolist()}))
    back = model_from_grasp_list(doc)
    # the rotation matrix itself, not its Euler angles (~1e-16 off, and contacts follow)
    assert np.array_equal(back.parts[0].superquadric.rotation, R)
    assert back.parts[0].region == "whole"


def test_recorder_writes_a_folder_frames_beside_a_png_or_a_gif(tmp_path):
    from PIL import Image

    from graspkb.synthesis.sim.recorder import Recorder

    def written(path):
        rec = Recorder(path)
        rec.frames = [Image.new("RGB", (8, 6), (k, 0, 0)) for k in range(3)]
        rec.write()
        return rec

    folder = written(tmp_path / "frames")  # no suffix: a folder, created
    assert sorted(p.name for p in (tmp_path / "frames").iterdir()) == [
        "frame_0000.png", "frame_0001.png", "frame_0002.png"]
    assert folder.summary() == f"3 frames to {tmp_path / 'frames'}/ (frame_0000.png ... " \
                               "frame_0002.png)"
    (tmp_path / "there.gif").mkdir()  # an existing folder, whatever its name
    written(tmp_path / "there.gif")
    assert len(list((tmp_path / "there.gif").glob("frame_*.png"))) == 3
    png = written(tmp_path / "x.png")
    assert (tmp_path / "x_0002.png").is_file() and not (tmp_path / "x.png").exists()
    assert png.summary() == f"3 frames beside {tmp_path / 'x.png'}: x_0000.png ... x_0002.png"
    gif = written(tmp_path / "a.gif")
    assert Image.open(tmp_path / "a.gif").n_frames == 3
    assert gif.summary() == f"{tmp_path / 'a.gif'} (3 frames)"


def test_check_cloud_matches_refuses_another_cloud(tmp_path):
    from graspkb.decomposition import save_cloud
    from graspkb.synthesis.sim.objects import check_cloud_matches

    model = _box_model()
    points = model.parts[0].superquadric.sample_surface(500) + [0.0, 0.0, BOX[2] / 2]
    save_cloud(tmp_path / "same.ply", points)
    check_cloud_matches(tmp_path / "same.ply", model)  # on the parts: no error
    save_cloud(tmp_path / "other.ply", points + [0.05, 0.0, 0.0])  # 5 cm aside
    with pytest.raises(ValueError, match=r"other.ply is not the cloud grasps.json was "
                                         r"computed on \(same.ply\): its points lie"):
        check_cloud_matches(tmp_path / "other.ply", model, str(tmp_path / "same.ply"),
                            what="grasps.json")


def test_check_cloud_matches_takes_the_hash_and_the_scale(tmp_path):
    import hashlib

    from graspkb.decomposition import save_cloud
    from graspkb.synthesis.sim.objects import check_cloud_matches

    model = _box_model()
    points = model.parts[0].superquadric.sample_surface(500) + [0.0, 0.0, BOX[2] / 2]
    cloud = save_cloud(tmp_path / "c.ply", points)
    digest = hashlib.sha256(cloud.read_bytes()).hexdigest()
    check_cloud_matches(cloud, model, str(cloud), n_points=500, sha256=digest)
    # the same name, rewritten with another cloud (5 cm aside): the hash tells
    save_cloud(cloud, points + [0.05, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"c.ply is not the cloud grasps.json was computed "
                                         r"on \(the file changed since\): its points lie"):
        check_cloud_matches(cloud, model, str(cloud), what="grasps.json", sha256=digest)
    # a byte-identical file passes on its hash alone, unread (here: on no parts at all)
    save_cloud(cloud, points)
    check_cloud_matches(cloud, None, sha256=digest)
    # another file of the cloud, in millimetres: read at the list's scale it is on the parts
    mm = save_cloud(tmp_path / "mm.pcd", points * 1000.0)
    check_cloud_matches(mm, model, n_points=500, sha256=digest, scale=0.001)
    with pytest.raises(ValueError, match=r"mm.pcd is not the cloud .* its points lie .* "
                                         r"\(in millimetres\? add --scale 0.001\)$"):
        check_cloud_matches(mm, model, n_points=500, sha256=digest)
    with pytest.raises(ValueError, match=r"mm.pcd \(read at scale 0.01\) is not the cloud"):
        check_cloud_matches(mm, model, sha256=digest, scale=0.01)


@pytest.mark.parametrize(("edit", "message"), [
    ({"aperture": [1]}, 'grasp 1: "aperture" must be a number (m), got [1]'),
    ({"aperture": -0.01}, 'grasp 1: "aperture" must be a width >= 0 (m), got -0.01'),
    ({"depth": {}}, 'grasp 1: "depth" must be a number (m), got {}'),
    ({"depth": float("nan")}, 'grasp 1: "depth" must be finite, got nan'),
    ({"rank": "2"}, "grasp 1: \"rank\" must be an integer >= 1, got '2'"),
    ({"rank": True}, 'grasp 1: "rank" must be an integer >= 1, got True'),
    ({"part": ["whole"]}, "grasp 1: \"part\" must be text, got ['whole']"),
    ({"features": {"width": "wide"}}, "grasp 1: \"features.width\" must be a number (m), got "
                                      "'wide'"),
    ({"object_T_grasp": {}}, "grasp 1: object_T_grasp must be a (4, 4) pose of numbers, got {}"),
    ({"object_T_grasp": [[1, 2]]}, "grasp 1: object_T_grasp must be a finite (4, 4) pose, got "
                                   "shape (1, 2)"),
])
def test_a_malformed_grasp_spec_is_one_line(edit, message):
    with pytest.raises(ValueError) as exc:
        GraspSpec.from_any({**top_grasp(), **edit}, 1)
    assert str(exc.value) == message


@pytest.mark.parametrize(("obj", "message"), [
    ([1], '"object" must be an object with a "parts" list, got list [1]'),
    ({"parts": "abc"}, "\"object\".parts must be a list of parts, got str 'abc'"),
    ({"parts": [1]}, '"object".parts[0] must be an object with region and superquadric'),
    ({"parts": [{"region": "whole", "superquadric": {"a1": 0.1}}]},
     "\"object\": part 'whole' has a malformed superquadric ('a2')"),
])
def test_a_malformed_stored_model_is_one_line(obj, message):
    from graspkb.synthesis.sim.result import model_from_grasp_list

    with pytest.raises(ValueError) as exc:
        model_from_grasp_list({"object": obj, "world_T_object": standing_pose().tolist()})
    assert str(exc.value).startswith(message)
    assert model_from_grasp_list({"object": None, "world_T_object": standing_pose()}) is None


# ----------------------------------------------------------------------------- criterion B


def test_criterion_b_pushes_the_held_box_along_the_six_axes(box):
    # g3 on the 0.2 kg box passes A, then holds against 0.2 * 9.81 = 1.96 N along each axis
    (a,) = execute([top_grasp("g3")], box, world_T_body=standing_pose())
    assert a.success and a.success_b and a.failure is None, a.reason
    assert list(a.disturbance) == ["+x", "-x", "+y", "-y", "+z", "-z"]
    assert max(a.disturbance.values()) < C.SIM_DISTURBANCE_MAX_MOVE
    assert "held against 1.96 N along +-x, +-y, +-z" in a.reason
    doc = json.loads(json.dumps(result_json([a])))
    assert doc["success_b"] is True and len(doc["attempts"][0]["disturbance"]) == 6
    sim = doc["simulation"]
    assert sim["criterion_b"] == {"force": pytest.approx(0.2 * 9.81), "force_per_weight": 1.0,
                                  "directions": ["+x", "-x", "+y", "-y", "+z", "-z"],
                                  "time_each": 1.0, "max_move": 0.02}
    assert sim["criterion_a"] == {"lift": 0.1, "lift_time": 0.5, "hold_time": 2.0,
                                  "min_rise": 0.05, "min_fingers": 2}


def test_a_grasp_that_passes_a_can_fail_b_and_says_along_which_axis(box):
    # the tripod lifts the box (A) but lets it slide 3 cm under its weight along +y
    (a,) = execute([top_grasp("g14")], box, world_T_body=standing_pose())
    assert a.success and not a.success_b
    assert a.failure == "failed the disturbance along +y"
    assert list(a.disturbance) == ["+x", "-x", "+y"]  # the pushes stop at the first failure
    assert a.disturbance["+y"] >= C.SIM_DISTURBANCE_MAX_MOVE
    assert "failed the disturbance along +y: moved 0.0" in a.reason


def test_execute_can_stop_at_the_first_success_under_b(box):
    attempts = execute([top_grasp("g14"), {**top_grasp("g3"), "rank": 2}], box,
                       world_T_body=standing_pose(), criterion="B")
    assert [(a.success, a.success_b) for a in attempts] == [(True, False), (True, True)]
    with pytest.raises(ValueError, match="criterion must be 'A' or 'B', got 'C'"):
        execute([top_grasp()], box, criterion="C")


def test_failure_reasons_name_the_phase():
    from graspkb.synthesis.sim.attempt import FAILURES, approach_failure, criterion_a

    still = np.eye(4)
    pushed = np.eye(4)
    pushed[0, 3] = 0.023  # 2.3 cm aside
    tipped = np.eye(4)
    tipped[:3, :3] = [[1, 0, 0], [0, 0.5, -0.866025], [0, 0.866025, 0.5]]  # 60 deg about x
    assert approach_failure(still, still) is None
    assert approach_failure(still, pushed) == "pushed during the approach: moved 0.023 m"
    assert approach_failure(still, tipped) == \
        "tipped over during the approach: tilted 60 deg (moved 0.000 m)"
    two = dict.fromkeys(("thumb", "index"), 2.0) | dict.fromkeys(("middle", "ring", "little"), 0.0)
    one = {**two, "index": 0.0}
    assert criterion_a(0.09, 0.095, two, None) == (True, "lifted 0.090 m, held by thumb, index",
                                                   None)
    # had not risen 5 cm when the lift ended: the lift
    assert criterion_a(0.002, 0.01, two, None)[2] == "slipped during the lift"
    # up 9.5 cm when the hold began, then down: the hold
    ok, reason, failure = criterion_a(0.004, 0.095, two, None)
    assert (ok, failure) == (False, "dropped during the hold")
    assert reason == "dropped during the hold: 0.095 m up when the hold began, rose 0.004 m " \
                     "of 0.10 m"
    assert criterion_a(0.09, 0.095, one, None)[2] == "dropped during the hold"  # one finger
    # the approach pushed it: that is the cause named
    assert criterion_a(0.002, 0.0, two, "pushed during the approach: moved 0.023 m")[2] == \
        "pushed during the approach"
    assert set(FAILURES) >= {"no finger reached the object", "slipped during the lift",
                             "dropped during the hold", "failed the disturbance"}


def test_a_urdfs_placeholder_inertia_is_replaced_by_its_geometrys(tmp_path):
    # The YCB packaging gives every object ixx = iyy = izz = 1e-3 kg m^2; the box's own
    # (0.2 kg, 4.5 x 4.5 x 12 cm) is m/12 (b^2 + c^2): 2.7e-4 about x and y, 6.8e-5 about z
    from graspkb.synthesis.sim.objects import load_object

    text = box_urdf(tmp_path / "box.urdf").read_text()
    text = text.split("<inertia ")[0] + '<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" ' \
        'iyz="0" izz="1e-3"/>' + text.split("<inertia ")[1].split("/>", 1)[1]
    (tmp_path / "box.urdf").write_text(text)
    m, (x, y, z) = 0.2, BOX
    expected = np.sort([m / 12 * (y * y + z * z), m / 12 * (x * x + z * z),
                        m / 12 * (x * x + y * y)])
    obj = load_object(tmp_path / "box.urdf")
    mass, inertia, _ = _simulated(obj)
    assert mass == pytest.approx(0.2)
    assert inertia == pytest.approx(expected, rel=1e-6)
    assert obj.physics()["inertia_from"].startswith("trimesh, the URDF's collision geometry")
