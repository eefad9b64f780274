import json

import numpy as np
import pytest

from kb import constants as C
from synthesis.execution import Attempt, GraspSpec, execute, grip_strength, result_json

BOX = (0.045, 0.045, 0.12)  # m: a narrow box standing on the table


def _box_urdf(path, size=BOX, mass=0.2):
    x, y, z = size
    ixx, iyy, izz = (mass / 12 * (b * b + c * c) for b, c in ((y, z), (x, z), (x, y)))
    path.write_text(
        f'<?xml version="1.0"?><robot name="box"><link name="box"><inertial>'
        f'<mass value="{mass}"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" '
        f'izz="{izz}"/></inertial><collision><geometry><box size="{x} {y} {z}"/></geometry>'
        f"</collision></link></robot>")
    return path


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    return _box_urdf(tmp_path_factory.mktemp("box") / "box.urdf")


def _standing():
    T = np.eye(4)
    T[2, 3] = BOX[2] / 2
    return T


def _top_grasp(grasp="g3", offset=(0.0, 0.0, 0.0)):
    """Palm down on the top face (palm normal -z), fingers along +x, thumb towards +y."""
    R = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.array([0.0, 0.0, BOX[2] / 2]) - C.HAND_WRIST_TO_PALM * R[:, 2]
    T[:3, 3] += offset
    pre = T.copy()
    pre[2, 3] += 0.10
    return {"rank": 1, "grasp": grasp, "approach": "top", "part": "whole",
            "object_T_grasp": T, "object_T_pregrasp": pre, "aperture": BOX[0],
            "depth": BOX[2] / 2}


def test_top_power_grasp_lifts_the_box(box):
    attempts = execute([_top_grasp()], box, world_T_body=_standing())
    (a,) = attempts
    assert isinstance(a, Attempt)
    assert a.success, a.reason
    assert a.lift_height >= C.SIM_SUCCESS_LIFT
    assert sum(force > 0 for force in a.contacts.values()) >= 2
    assert a.to_dict()["grasp"] == "g3"


def test_top_power_grasp_lifts_the_bundled_cereal_box():
    datasets = pytest.importorskip("datasets")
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
    grasp = {"grasp": "g11", "approach": "top", "part": "top", "object_T_grasp": T,
             "object_T_pregrasp": pre, "aperture": w, "depth": h / 2}
    (a,) = execute([grasp], obj, world_T_object=world_T_centre)
    assert a.success, a.reason
    assert a.lift_height > C.SIM_SUCCESS_LIFT


def test_the_lift_waits_for_the_grip_to_converge(box):
    # A tripod (g14) takes the handover paper's set-points (Eq. 6.1): on the 0.2 kg box,
    # g = 2.5 * 0.2 * 9.81 / 0.8 = 6.13 N for the thumb and g / 2 = 3.07 N for the index
    # and middle. The lift begins only once each presses 90 % of its set-point.
    (a,) = execute([_top_grasp("g14")], box, world_T_body=_standing())
    assert a.success, a.reason
    g = C.GRIP_SAFETY * 0.2 * 9.81 / min(C.SIM_HAND_FRICTION, C.SIM_OBJECT_FRICTION)
    assert g == pytest.approx(6.13, abs=0.01)
    f = a.lift_contacts
    assert f["thumb"] >= C.GRIP_CONVERGED * g
    assert f["index"] >= C.GRIP_CONVERGED * g / 2 and f["middle"] >= C.GRIP_CONVERGED * g / 2
    assert f["ring"] == f["little"] == 0.0  # not part of a tripod
    assert a.to_dict()["lift_contacts"]["thumb"] == pytest.approx(f["thumb"], abs=1e-4)


def test_grasp_far_from_the_object_fails_and_the_next_is_tried(box):
    far = _top_grasp(offset=(0.0, 0.5, 0.0))
    attempts = execute([far, {**_top_grasp(), "rank": 2}], box, world_T_body=_standing())
    assert [a.success for a in attempts] == [False, True]
    assert attempts[0].reason.startswith("no finger reached")
    assert attempts[0].lift_height == 0.0
    doc = result_json(attempts, task="pick_lift")
    assert doc["graspkb"] == "execution-result" and doc["success"]
    json.dumps(doc)


def test_results_are_deterministic_for_a_seed(box):
    kwargs = dict(world_T_body=_standing(), seed=3, noise=0.004)
    a = execute([_top_grasp("g11")], box, **kwargs)[0]
    b = execute([_top_grasp("g11")], box, **kwargs)[0]
    assert (a.success, a.lift_height, a.contacts, a.slip) == (
        b.success, b.lift_height, b.contacts, b.slip)


def test_grip_strength_is_eq_6_1():
    # g = 2/3 * 6 + 1/3 * (3 + 3) = 6 N
    assert grip_strength({"thumb": 6.0, "index": 3.0, "middle": 3.0}) == pytest.approx(6.0)


def test_bad_input(box, tmp_path):
    with pytest.raises(ValueError, match="no grasps to execute"):
        execute([], box)
    with pytest.raises(ValueError, match="attempts must be >= 1"):
        execute([_top_grasp()], box, attempts=0)
    with pytest.raises(FileNotFoundError, match="object file not found"):
        execute([_top_grasp()], str(tmp_path / "missing.obj"))
    with pytest.raises(ValueError, match="unknown object 'teapot'"):
        execute([_top_grasp()], "teapot")
    with pytest.raises(ValueError, match="lacks grasp/object_T_pregrasp"):
        GraspSpec.from_any({"grasp": "g1"}, 1)
    with pytest.raises(ValueError, match=r"object_T_grasp must be a finite \(4, 4\) pose"):
        GraspSpec.from_any({**_top_grasp(), "object_T_grasp": np.eye(3)}, 1)


# ----------------------------------------------------------------------------- CLI


def _grasp_list(path, grasps):
    doc = {"graspkb": "grasp-list", "version": 1, "cloud": None, "task": "pick_lift",
           "hand": "right", "world_T_object": _standing().tolist(), "object": {"parts": []},
           "grasps": [{**g, "score": 0.5, "grasp_name": "medium wrap", "primitive": "box",
                       "object_T_grasp": np.asarray(g["object_T_grasp"]).tolist(),
                       "object_T_pregrasp": np.asarray(g["object_T_pregrasp"]).tolist()}
                      for g in grasps]}
    path.write_text(json.dumps(doc))
    return path


def test_cli_execute_writes_the_result_for_feedback(tmp_path, capsys):
    from synthesis.cli import main

    # a box URDF whose frame is on the table (box centre 0.06 m up), as bundled objects
    standing = _box_urdf(tmp_path / "box.urdf")
    text = standing.read_text().replace(
        "<collision>", f'<collision><origin xyz="0 0 {BOX[2] / 2}"/>').replace(
        "<inertial>", f'<inertial><origin xyz="0 0 {BOX[2] / 2}"/>')
    standing.write_text(text)
    grasps = _grasp_list(tmp_path / "grasps.json", [_top_grasp()])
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
    from synthesis.cli import main

    grasps = _grasp_list(tmp_path / "grasps.json", [_top_grasp()])  # a right-hand list
    out = tmp_path / "result.json"
    with caplog.at_level("WARNING", logger="synthesis.commands.sim"):
        assert main(["execute", str(box), "--grasps", str(grasps), "--hand", "left",
                     "--attempts", "1", "--json", str(out)]) == 0
    assert "computed for the right hand; the left hand meets them mirrored" in caplog.text
    assert json.loads(out.read_text())["hand"] == "left"  # what executed, for replay


def test_cli_execute_bad_input_exits_2(box, tmp_path, capsys):
    from synthesis.cli import main

    not_a_list = tmp_path / "x.json"
    not_a_list.write_text(json.dumps({"graspkb": "something-else"}))
    assert main(["execute", str(box), "--grasps", str(not_a_list)]) == 2
    assert "not a graspkb grasp list" in capsys.readouterr().err
    grasps = _grasp_list(tmp_path / "grasps.json", [_top_grasp()])
    assert main(["execute", str(tmp_path / "nothing.ply"), "--grasps", str(grasps)]) == 2
    assert "not found" in capsys.readouterr().err
    assert main(["execute", str(box), "--grasps", str(grasps), "--attempts", "0"]) == 2
    assert "--attempts must be >= 1" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "missing.json")]) == 2
    capsys.readouterr()
    # --scale rescales a cloud that is queried here, nothing else
    assert main(["execute", str(box), "--grasps", str(grasps), "--scale", "0.001"]) == 2
    assert "with --grasps the grasp list holds the object" in capsys.readouterr().err
    assert main(["execute", "mug", "--task", "pick_lift", "--scale", "0.001"]) == 2
    assert "--scale applies to a point-cloud file" in capsys.readouterr().err


def test_gui_without_display_falls_back_to_headless(box, monkeypatch, caplog):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    far = _top_grasp(offset=(0.0, 0.5, 0.0))
    attempts = execute([far], box, world_T_body=_standing(), gui=True)
    assert len(attempts) == 1
    assert "no display" in caplog.text


def test_mesh_object_is_decomposed_and_weighed(tmp_path):
    import trimesh

    from synthesis.execution import load_object

    mesh = trimesh.creation.box(extents=(0.05, 0.05, 0.10))  # centred at the origin
    mesh.export(tmp_path / "brick.obj")
    obj = load_object(tmp_path / "brick.obj")
    assert obj.convex_parts and obj.urdf is None
    # 0.05 * 0.05 * 0.10 m^3 at the bulk density
    assert obj.mass == pytest.approx(2.5e-4 * C.SIM_OBJECT_DENSITY, rel=1e-6)
    # raised onto the table: its lowest point (z = -0.05) ends 1 mm above z = 0
    assert obj.world_T_body[2, 3] == pytest.approx(0.051)


def test_cloud_object_is_built_from_superquadrics(rng):
    from synthesis.execution import load_object

    # points on a 6 x 6 x 12 cm box standing on the table
    u = rng.uniform(-1.0, 1.0, size=(3000, 3))
    face = rng.integers(0, 3, 3000)
    u[np.arange(3000), face] = np.sign(u[np.arange(3000), face])
    points = u * [0.03, 0.03, 0.06] + [0.0, 0.0, 0.06]
    obj = load_object(points)
    assert len(obj.convex_parts) >= 1 and obj.part_centres
    lo, hi = C.SIM_OBJECT_MASS_RANGE
    assert lo <= obj.mass <= hi
    lowest = min(float((v @ obj.world_T_body[:3, :3].T + obj.world_T_body[:3, 3])[:, 2].min())
                 for v in obj.convex_parts)
    assert lowest == pytest.approx(0.001, abs=1e-6)
