"""Eqs. 33-35 literally and the physical top / side poses built from them."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graspkb.kb.rotations import quat_xyzw_from_matrix as quat_xyzw
from graspkb.synthesis.poses import (
    grasp_poses,
    mirror_hand,
    object_T_hand_from_axes,
    paper_grasp_frame,
    paper_matrices,
)

D = 0.08  # ΔW_H


def test_eq35_matrices_are_as_printed():
    m = paper_matrices(np.eye(3), a2=0.03, a3=0.10, wrist_to_palm=D)
    assert np.array_equal(m["H_T_R"], [[0, 0, 1, 0], [0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]])
    assert np.array_equal(m["R_T_S"][:3, 3], [0, 0.03, -D])
    assert np.array_equal(m["R_T_T"][:3, :3], [[0, 1, 0], [-1, 0, 0], [0, 0, 1]])
    assert np.array_equal(m["R_T_T"][:3, 3], [0, 0.10, -D])
    assert np.array_equal(m["O_T_H"], np.eye(4))


def test_eq33_side_frame_by_hand():
    # H_T_R R_T_S: rotation H_T_R, translation H_T_R (0, a2, -d) = (-d, -a2, 0).
    T = paper_grasp_frame("side", np.eye(3), a2=0.03, a3=0.10, wrist_to_palm=D)
    expected = [[0, 0, 1, -D], [0, -1, 0, -0.03], [1, 0, 0, 0], [0, 0, 0, 1]]
    assert np.allclose(T, expected)


def test_eq34_top_frame_by_hand():
    # H_T_R Rot(R_T_T) = [[0,0,1],[1,0,0],[0,1,0]]; translation H_T_R (0, a3, -d) = (-d, -a3, 0).
    T = paper_grasp_frame("top", np.eye(3), a2=0.03, a3=0.10, wrist_to_palm=D)
    expected = [[0, 0, 1, -D], [1, 0, 0, -0.10], [0, 1, 0, 0], [0, 0, 0, 1]]
    assert np.allclose(T, expected)


def test_eq33_rotates_with_r_sq():
    R = Rotation.from_euler("ZYX", [0.4, 0.0, 0.0]).as_matrix()
    T = paper_grasp_frame("side", R, a2=0.03, a3=0.1, wrist_to_palm=D)
    base = paper_grasp_frame("side", np.eye(3), a2=0.03, a3=0.1, wrist_to_palm=D)
    assert np.allclose(T[:3, :3], R @ base[:3, :3])
    assert np.allclose(T[:3, 3], R @ base[:3, 3])


def _by(poses, approach, variant=None):
    return next(p for p in poses if p.approach == approach and p.variant == variant)


def test_box_top_and_side_equal_eqs_33_35():
    # Axis-aligned box: a1 = 0.02, a2 = 0.04, a3 = 0.06, centred at c.
    c = np.array([0.1, 0.0, 0.2])
    poses = grasp_poses(np.eye(3), [0.02, 0.04, 0.06], c, wrist_to_palm=D)
    assert [(p.approach, p.variant) for p in poses] == [("top", None), ("side", "right")]
    side = _by(poses, "side", "right")
    # Eq. 33 literally, shifted to the part centre.
    lit = paper_grasp_frame("side", np.eye(3), 0.04, 0.06, D)
    lit[:3, 3] += c
    assert np.allclose(side.object_T_grasp, lit)
    # Eq. 34 with the offset in the top frame: translation column (a3, 0, -d).
    top = _by(poses, "top")
    expected = np.array([[0, 0, 1, -D], [1, 0, 0, 0], [0, 1, 0, 0.06], [0, 0, 0, 1.0]])
    expected[:3, 3] += c
    assert np.allclose(top.object_T_grasp, expected)
    assert np.allclose(paper_grasp_frame("top", np.eye(3), 0.04, 0.06, D)[:3, :3],
                       top.object_T_grasp[:3, :3])


def test_palm_faces_the_part_and_sits_on_its_surface():
    c = np.array([0.0, 0.0, 0.1])
    for p in grasp_poses(np.eye(3), [0.03, 0.03, 0.1], c, wrist_to_palm=D):
        T = p.object_T_grasp
        palm = T[:3, 3] + D * T[:3, 2]
        normal = -T[:3, 1]
        to_centre = c - palm
        assert np.isclose(np.linalg.norm(to_centre), p.depth)
        assert np.allclose(normal, to_centre / np.linalg.norm(to_centre))
        assert np.allclose(p.approach_direction, normal)


def test_standing_cylinder_top_side_and_front():
    c = np.array([0.0, 0.0, 0.1])
    poses = grasp_poses(np.eye(3), [0.03, 0.03, 0.1], c, wrist_to_palm=D)
    assert [(p.approach, p.variant) for p in poses] == [
        ("top", None), ("side", "right"), ("side", "front")]
    top, right, front = poses
    # Top: palm centre (0, 0, 0.2), palm down, fingers along +x.
    assert np.allclose(top.object_T_grasp[:3, 3] + D * top.object_T_grasp[:3, 2], [0, 0, 0.2])
    assert np.allclose(-top.object_T_grasp[:3, 1], [0, 0, -1])
    # Right: palm centre at the -y surface, fingers horizontal +x, thumb up.
    assert np.allclose(right.object_T_grasp, [[0, 0, 1, -D], [0, -1, 0, -0.03],
                                              [1, 0, 0, 0.1], [0, 0, 0, 1]])
    # Front: palm centre on the robot's side (-x), palm facing +x, thumb up, fingers -y:
    # the right variant turned by -90 degrees about the vertical axis.
    Rz = Rotation.from_euler("z", -np.pi / 2).as_matrix()
    assert np.allclose(front.object_T_grasp[:3, :3], Rz @ right.object_T_grasp[:3, :3])
    assert np.allclose(front.object_T_grasp[:3, 3], [-0.03, D, 0.1])


def test_pregrasp_backs_off_along_the_approach():
    poses = grasp_poses(np.eye(3), [0.03, 0.03, 0.1], [0, 0, 0], pregrasp_distance=0.1)
    for p in poses:
        delta = p.object_T_pregrasp[:3, 3] - p.object_T_grasp[:3, 3]
        assert np.allclose(delta, -0.1 * p.approach_direction)
        assert np.allclose(p.object_T_pregrasp[:3, :3], p.object_T_grasp[:3, :3])
    assert np.allclose(poses[0].object_T_pregrasp[:3, 3], [-0.08, 0, 0.2])


def test_left_hand_is_the_mirror_image():
    right = grasp_poses(np.eye(3), [0.03, 0.03, 0.1], [0, 0, 0], hand="right")
    left = grasp_poses(np.eye(3), [0.03, 0.03, 0.1], [0, 0, 0], hand="left")
    assert [p.variant for p in left] == [None, "left", "front"]
    # The lateral grasps mirror each other through y = 0.
    assert np.allclose(left[1].object_T_grasp, mirror_hand(right[1].object_T_grasp))
    for p in left:
        assert np.isclose(np.linalg.det(p.object_T_grasp[:3, :3]), 1.0)
    # Left hand, side grasp: thumb (-x of the hand) up.
    assert np.allclose(-left[1].object_T_grasp[:3, 0], [0, 0, 1])


def test_rotated_box_side_uses_its_local_y():
    R = Rotation.from_euler("z", 0.3).as_matrix()
    poses = grasp_poses(R, [0.02, 0.05, 0.06], [0, 0, 0], wrist_to_palm=D)
    side = _by(poses, "side", "right")
    assert np.allclose(side.approach_direction, R[:, 1])  # from the -local-y face
    assert np.isclose(side.depth, 0.05) and np.isclose(side.width, 0.04)


def test_lying_part_top_uses_its_vertical_axis():
    # Local z horizontal (along world x), local x vertical.
    R = Rotation.from_euler("y", np.pi / 2).as_matrix()
    poses = grasp_poses(R, [0.02, 0.03, 0.1], [0, 0, 0], wrist_to_palm=D, symmetric=False)
    top = _by(poses, "top")
    assert np.allclose(top.approach_direction, [0, 0, -1])
    assert np.isclose(top.depth, 0.02)


def test_object_T_hand_from_axes_orthonormalises():
    T = object_T_hand_from_axes([0, 0, 0.1], [0, 0, -1], [1, 0, 0.2], wrist_to_palm=D)
    assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3))
    assert np.allclose(T[:3, 2], [1, 0, 0])


def test_quat_xyzw_matches_scipy():
    rng = np.random.default_rng(0)
    for R in Rotation.random(20, random_state=rng).as_matrix():
        q = quat_xyzw(R)
        assert np.allclose(Rotation.from_quat(q).as_matrix(), R)
        assert q[3] >= 0.0


def test_validators():
    with pytest.raises(ValueError, match=r"rotation \(R_sq\) must have shape \(3, 3\)"):
        paper_matrices(np.eye(2), 0.1, 0.1)
    with pytest.raises(ValueError, match="proper rotation"):
        paper_matrices(np.diag([1.0, 1.0, -1.0]), 0.1, 0.1)
    with pytest.raises(ValueError, match="a2 must be a finite non-negative"):
        paper_matrices(np.eye(3), -0.1, 0.1)
    with pytest.raises(ValueError, match="approach must be 'top' or 'side'"):
        paper_grasp_frame("bottom", np.eye(3), 0.1, 0.1)
    with pytest.raises(ValueError, match="scale must be three positive lengths"):
        grasp_poses(np.eye(3), [0.1, 0.0, 0.1], [0, 0, 0])
    with pytest.raises(ValueError, match="hand must be 'right' or 'left'"):
        grasp_poses(np.eye(3), [0.1, 0.1, 0.1], [0, 0, 0], hand="both")
    with pytest.raises(ValueError, match="view \\(horizontal part\\) must be a non-zero"):
        grasp_poses(np.eye(3), [0.1, 0.1, 0.1], [0, 0, 0], view=(0, 0, 1))


def test_round_part_is_approached_from_the_robot_directions():
    # A fitted cylinder's lateral axes are arbitrary (here turned 0.7 rad about z): with its
    # exponents given, the poses are those of the unturned cylinder.
    R = Rotation.from_euler("z", 0.7).as_matrix()
    turned = grasp_poses(R, [0.03, 0.03, 0.1], [0, 0, 0.1], eps=(0.1, 1.0))
    plain = grasp_poses(np.eye(3), [0.03, 0.03, 0.1], [0, 0, 0.1])
    assert [(p.approach, p.variant) for p in turned] == [(p.approach, p.variant) for p in plain]
    for a, b in zip(turned, plain, strict=True):
        assert np.allclose(a.object_T_grasp, b.object_T_grasp, atol=1e-9)
        assert np.isclose(a.width, b.width) and np.isclose(a.depth, b.depth)
    # Without the exponents the fit's own (turned) axes are used.
    assert not np.allclose(grasp_poses(R, [0.03, 0.03, 0.1], [0, 0, 0.1])[1].object_T_grasp,
                           plain[1].object_T_grasp)


def test_hand_spans_the_thinner_side_of_a_box():
    # a1 = 5 cm > a2 = 2 cm: the lateral axes swap roles, the side approach comes along x
    # (from the robot, palm on the 4 cm face) and the top grasp's fingers run along y.
    top, side = grasp_poses(np.eye(3), [0.05, 0.02, 0.06], [0, 0, 0], wrist_to_palm=D)
    assert side.variant == "front" and np.allclose(side.approach_direction, [1, 0, 0])
    assert np.isclose(side.depth, 0.05) and np.isclose(side.width, 0.04)
    assert np.allclose(np.abs(top.object_T_grasp[:3, 2]), [0, 1, 0])
    assert np.isclose(top.width, 0.04)


def test_snapped_to_the_world_a_tilted_fit_still_gives_a_palm_down_top_grasp():
    # A box fitted 20 degrees off upright (about y).
    R = Rotation.from_euler("y", np.deg2rad(20)).as_matrix()
    a, eps = np.array([0.02, 0.03, 0.05]), (0.1, 0.1)
    paper = grasp_poses(R, a, [0, 0, 0], approaches=("top",))[0]
    assert np.allclose(paper.approach_direction, -R[:, 2])  # the paper's frame tilts
    top = grasp_poses(R, a, [0, 0, 0], approaches=("top",), eps=eps)[0]
    assert np.allclose(top.approach_direction, [0, 0, -1])
    assert np.allclose(top.object_T_grasp[:3, 2] @ [0, 0, 1], 0.0)  # fingers horizontal
    # The palm centre is on the superquadric's surface straight above the centre.
    sq_local = R.T @ (top.object_T_grasp[:3, 3] + D * top.object_T_grasp[:3, 2])
    F = ((np.abs(sq_local[0]) / a[0]) ** 20 + (np.abs(sq_local[1]) / a[1]) ** 20) + \
        (np.abs(sq_local[2]) / a[2]) ** 20
    assert np.isclose(F, 1.0)
    side = grasp_poses(R, a, [0, 0, 0], approaches=("side",), eps=eps)[0]
    assert np.isclose(side.approach_direction[2], 0.0)  # horizontal
    assert np.allclose(side.object_T_grasp[:3, 0], [0, 0, 1])  # thumb up
