import numpy as np
import pybullet as p
import pytest

from graspkb.kb.rotations import rpy_from_matrix as matrix_to_rpy
from graspkb.kb.urdf import UrdfShape, add_joint, add_link, urdf_robot, urdf_text, write_urdf
from graspkb.synthesis.hand import HandModel
from graspkb.synthesis.urdf import hand_urdf, write_hand_urdf


@pytest.fixture
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


def _load(side, client, tmp_path):
    path = write_hand_urdf(side, directory=tmp_path)
    uid = p.loadURDF(str(path), useFixedBase=True, physicsClientId=client)
    info = [p.getJointInfo(uid, i, physicsClientId=client)
            for i in range(p.getNumJoints(uid, physicsClientId=client))]
    return uid, info


@pytest.mark.parametrize("side", ["right", "left"])
def test_urdf_loads_with_the_model_joints_and_limits(side, client, tmp_path):
    hand = HandModel(side)
    uid, info = _load(side, client, tmp_path)
    revolute = {j[1].decode(): j for j in info if j[2] == p.JOINT_REVOLUTE}
    assert set(revolute) == set(hand.joint_names) and len(revolute) == 22
    for name, (lo, hi) in hand.joint_limits.items():
        assert revolute[name][8] == pytest.approx(lo) and revolute[name][9] == pytest.approx(hi)
    links = {j[12].decode() for j in info}
    assert {f"{f}_tip" for f in ("thumb", "index", "middle", "ring", "little")} <= links


@pytest.mark.parametrize("side", ["right", "left"])
def test_pybullet_kinematics_match_the_hand_model(side, client, tmp_path, rng):
    hand = HandModel(side)
    uid, info = _load(side, client, tmp_path)
    joints = {j[1].decode(): j[0] for j in info}
    tips = {j[12].decode(): j[0] for j in info if j[12].decode().endswith("_tip")}
    for _ in range(5):
        q = rng.uniform(hand.lower, hand.upper)
        for name, value in zip(hand.joint_names, q, strict=True):
            p.resetJointState(uid, joints[name], value, physicsClientId=client)
        fk = hand.fingertip_poses(q)
        for link, index in tips.items():
            state = p.getLinkState(uid, index, computeForwardKinematics=True,
                                   physicsClientId=client)
            finger = link[: -len("_tip")]
            assert np.linalg.norm(np.array(state[4]) - fk[finger][:3, 3]) < 1e-3
            R = np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            np.testing.assert_allclose(R, fk[finger][:3, :3], atol=1e-4)


def test_matrix_to_rpy_round_trip(rng):
    from scipy.spatial.transform import Rotation

    for R in Rotation.random(20, random_state=1).as_matrix():
        r, pch, y = matrix_to_rpy(R)
        back = Rotation.from_euler("xyz", [r, pch, y]).as_matrix()  # URDF: fixed-axis XYZ
        np.testing.assert_allclose(back, R, atol=1e-9)


def test_friction_validator():
    with pytest.raises(ValueError, match="friction must be"):
        hand_urdf(HandModel(), friction=-1.0)


def test_writer_escapes_names_and_formats_numbers_to_the_documents_digits(tmp_path):
    import xml.etree.ElementTree as ET

    robot = urdf_robot('a<b & "c"')
    T = np.eye(4)
    T[:3, 3] = [1 / 3, -0.0, 2.0]
    add_link(robot, "l&1", mass=0.5, inertia=[1e-3, 2e-3, 3e-3], inertial_T=T,
             visuals=[UrdfShape("box", {"size": (0.1, 0.2, 0.3)}, T,
                                material=("grey", (0.5, 0.5, 120 / 255, 1.0)))],
             contact={"lateral_friction": 0.8}, digits=4)
    add_joint(robot, "j", "revolute", "l&1", "l2", np.eye(4), axis=(0, 0, 1),
              limit={"lower": -1.0, "upper": 1.0, "effort": 2.0, "velocity": 3.0}, digits=4)
    text = urdf_text(robot)
    assert text.startswith('<?xml version="1.0"?>\n<robot name="a&lt;b &amp; &quot;c&quot;">')
    root = ET.fromstring(text.split("\n", 1)[1])
    assert root.get("name") == 'a<b & "c"' and root.find("link").get("name") == "l&1"
    origin = root.find("link/inertial/origin")
    assert origin.get("xyz") == "0.3333 0 2" and origin.get("rpy") == "0 0 0"  # never -0
    assert root.find("link/inertial/inertia").attrib == {
        "ixx": "0.001", "ixy": "0", "ixz": "0", "iyy": "0.002", "iyz": "0", "izz": "0.003"}
    assert root.find("link/visual/geometry/box").get("size") == "0.1 0.2 0.3"
    assert root.find("link/visual/material/color").get("rgba") == "0.5 0.5 0.471 1"
    assert root.find("link/contact/lateral_friction").get("value") == "0.8"
    assert root.find("joint/limit").attrib == {"lower": "-1", "upper": "1", "effort": "2",
                                               "velocity": "3"}
    path = write_urdf(tmp_path / "r.urdf", robot)
    assert path.read_text() == text and list(tmp_path.iterdir()) == [path]


def test_hand_urdf_has_the_models_numbers(tmp_path):
    import xml.etree.ElementTree as ET

    hand = HandModel("left", 1.1)
    root = ET.fromstring(hand_urdf(hand).split("\n", 1)[1])
    joints = {j.get("name"): j for j in root.iter("joint")}
    assert len(joints) == 22 + 5  # revolute + fixed fingertip joints
    pip = next(j for j in hand.joints if j.name == "index_pip")
    xyz = [float(v) for v in joints["index_pip"].find("origin").get("xyz").split()]
    np.testing.assert_allclose(xyz, pip.parent_T_joint[:3, 3], atol=1e-9)  # 9 digits
    assert joints["index_pip"].find("limit").get("upper") == "1.571"
