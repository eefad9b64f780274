import numpy as np
import pybullet as p
import pytest

from graspkb.synthesis.hand import HandModel
from graspkb.synthesis.urdf import hand_urdf, matrix_to_rpy, write_hand_urdf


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
