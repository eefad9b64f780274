"""The pybullet world of one attempt: client, table, object, hand (issue 7).

A :class:`Simulation` owns one physics client (a
:class:`pybullet_utils.bullet_client.BulletClient`, which names the client in every call)
and builds a fresh world per attempt: fixed step ``SIM_TIME_STEP``, deterministic
overlapping pairs (so a seed fixes the outcome), the table plane, the object, and the hand
(URDF of :mod:`synthesis.urdf`) held by a fixed constraint that drives its free base.
Joints are looked up by name. pybullet is imported here (and in the object and recorder
modules) only.
"""

from __future__ import annotations

import logging
import os
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from graspkb.kb import constants as C
from graspkb.kb.rotations import transform_from_pq
from graspkb.kb.vocabulary import FINGERS
from graspkb.synthesis.hand import HandModel

__all__ = ["Buildable", "Simulation", "bullet_pose", "connect", "display_available",
           "read_pose"]

log = logging.getLogger(__name__)

SETTLE_STEPS = 24  # steps the object settles on the table before the hand appears


class Buildable(Protocol):
    """What :meth:`Simulation.reset` builds: :class:`~synthesis.sim.objects.SimObject`
    (named here by its one method, so that the scene does not import the objects)."""

    def create(self, bullet: Any) -> int:
        """Create the body in a client; returns its unique id.

        Parameters
        ----------
        bullet : BulletClient
            The physics client.

        Returns
        -------
        int
            The body's unique id in ``bullet``.
        """
        ...


def display_available(gui: bool) -> bool:
    """Whether a pybullet window can open: ``gui`` and a display; warns when it cannot.

    Parameters
    ----------
    gui : bool
        Whether a window was asked for.

    Returns
    -------
    bool
        True when ``gui`` and a display (``DISPLAY`` or ``WAYLAND_DISPLAY``) is set.
    """
    if gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        log.warning("--gui requested but no display is available; running headless")
        return False
    return gui


def connect(gui: bool = False) -> Any:
    """A new physics client: a BulletClient (GUI when asked for and possible, else DIRECT).

    The client disconnects when it is garbage-collected, or on ``disconnect()``.

    Parameters
    ----------
    gui : bool, optional
        Open a window (when a display is available).

    Returns
    -------
    BulletClient
        The connected physics client.
    """
    import pybullet
    from pybullet_utils.bullet_client import BulletClient

    class Client(BulletClient):
        # BulletClient.__init__ connects with options="", and pybullet then prints
        # "argv[0]=" on the C stdout at every connect (once per execute); this sets the
        # three fields that __init__ sets (pybullet is pinned in constraints.txt).
        def __init__(self, mode: int):
            self._shapes: dict[Any, Any] = {}
            self._pid = os.getpid()
            self._client = pybullet.connect(mode)

    return Client(pybullet.GUI if display_available(gui) else pybullet.DIRECT)


def _quat_xyzw(R: NDArray[np.float64]) -> list[float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method).

    Kept here instead of :func:`graspkb.kb.rotations.quat_xyzw_from_matrix` because the
    simulation follows the last bit of what it is given: scipy's quaternion (the same
    rotation, another rounding) changed 37 of 50 attempts' lift heights and the outcome
    of one in the issue-22 identity check.
    """
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0:
        r = np.sqrt(1.0 + t) * 2
        q = [(R[2, 1] - R[1, 2]) / r, (R[0, 2] - R[2, 0]) / r, (R[1, 0] - R[0, 1]) / r, r / 4]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        r = np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        q = [r / 4, (R[0, 1] + R[1, 0]) / r, (R[0, 2] + R[2, 0]) / r, (R[2, 1] - R[1, 2]) / r]
    elif R[1, 1] > R[2, 2]:
        r = np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        q = [(R[0, 1] + R[1, 0]) / r, r / 4, (R[1, 2] + R[2, 1]) / r, (R[0, 2] - R[2, 0]) / r]
    else:
        r = np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        q = [(R[0, 2] + R[2, 0]) / r, (R[1, 2] + R[2, 1]) / r, r / 4, (R[1, 0] - R[0, 1]) / r]
    qa = np.asarray(q, dtype=np.float64)
    return (qa / np.linalg.norm(qa)).tolist()


def bullet_pose(T: NDArray[np.float64]) -> tuple[list[float], list[float]]:
    """Position (m) and quaternion (x, y, z, w) of a (4, 4) pose, as pybullet takes them.

    The quaternion's sign is Shepperd's (not w >= 0): see :func:`_quat_xyzw` for why this
    is not :func:`graspkb.kb.rotations.pq_from_transform`.

    Parameters
    ----------
    T : ndarray, shape (4, 4)
        The pose (metres, world frame).

    Returns
    -------
    tuple of (list of float, list of float)
        The position (3 values, m) and the quaternion (4 values, x, y, z, w).
    """
    return T[:3, 3].tolist(), _quat_xyzw(T[:3, :3])


def read_pose(pos_quat: tuple[Any, Any]) -> NDArray[np.float64]:
    """(4, 4) pose of pybullet's ``(position, quaternion xyzw)`` pair.

    Parameters
    ----------
    pos_quat : tuple of (array_like, array_like)
        The position (3 values, m) and quaternion (4 values, x, y, z, w), world frame.

    Returns
    -------
    ndarray, shape (4, 4)
        The pose (metres, world frame).
    """
    return transform_from_pq(*pos_quat)


class Simulation:
    """One physics client; a fresh world per attempt (:meth:`reset`, :meth:`load_hand`).

    Parameters
    ----------
    hand : HandModel
    gui : bool
        Open the pybullet window (headless with a warning when there is no display).

    Attributes
    ----------
    bullet : BulletClient
        The client; every pybullet call goes through it.
    obj, uid, table : int
        Body ids of the object, the hand and the table (after reset / load_hand).
    joint_ids : list of int
        The hand's joint indices in ``hand.joint_names`` order.
    efforts : ndarray, shape (n,)
        The joints' motor torque limits (N m).
    """

    def __init__(self, hand: HandModel, gui: bool = False):
        from graspkb.synthesis.urdf import write_hand_urdf

        self.bullet = connect(gui)
        self.hand = hand
        self.urdf = write_hand_urdf(hand.side, hand.scale)

    def close(self) -> None:
        """Disconnect the client (once)."""
        if self.bullet.isConnected():
            self.bullet.disconnect()

    def reset(self, obj: Buildable) -> None:
        """Empty world: gravity, the table plane (z = 0), the object settled on it.

        Parameters
        ----------
        obj : Buildable
            The object to create (a SimObject), resting on the table (metres, world frame).
        """
        b = self.bullet
        b.resetSimulation()
        b.setPhysicsEngineParameter(fixedTimeStep=C.SIM_TIME_STEP,
                                    numSolverIterations=C.SIM_SOLVER_ITERATIONS,
                                    deterministicOverlappingPairs=1)
        b.setGravity(0.0, 0.0, -9.81)
        plane = b.createCollisionShape(b.GEOM_PLANE)
        self.table = b.createMultiBody(0.0, plane)
        b.changeDynamics(self.table, -1, lateralFriction=C.SIM_TABLE_FRICTION)
        self.obj = obj.create(b)
        for _ in range(SETTLE_STEPS):
            b.stepSimulation()

    def load_hand(self, world_T_hand: NDArray[np.float64], q: NDArray[np.float64]) -> None:
        """The hand at a wrist pose (4, 4), joints at ``q`` (rad), held by its constraint.

        Parameters
        ----------
        world_T_hand : ndarray, shape (4, 4)
            The wrist pose (metres, world frame).
        q : ndarray, shape (n_joints,)
            The joint angles (rad), in ``HandModel.joint_names`` order.
        """
        b = self.bullet
        pos, quat = bullet_pose(world_T_hand)
        self.uid = b.loadURDF(str(self.urdf), pos, quat, useFixedBase=False,
                              flags=b.URDF_USE_INERTIA_FROM_FILE)
        info = [b.getJointInfo(self.uid, i) for i in range(b.getNumJoints(self.uid))]
        by_name = {j[1].decode(): j[0] for j in info}
        missing = [n for n in self.hand.joint_names if n not in by_name]
        if missing:  # pragma: no cover - the URDF comes from the same model
            raise RuntimeError(f"hand URDF lacks joints {missing}")
        self.joint_ids = [by_name[n] for n in self.hand.joint_names]
        self.link_finger = {j[0]: j[12].decode().split("_")[0] for j in info}
        for jid, value in zip(self.joint_ids, q, strict=True):
            b.resetJointState(self.uid, jid, float(value))
            b.changeDynamics(self.uid, jid, maxJointVelocity=6.0)
        self.efforts = np.array([j.effort for j in self.hand.joints])
        self.constraint = b.createConstraint(self.uid, -1, -1, -1, b.JOINT_FIXED, [0, 0, 0],
                                             [0, 0, 0], pos, childFrameOrientation=quat)
        self.move_base(world_T_hand)

    def move_base(self, world_T_hand: NDArray[np.float64]) -> None:
        """Drive the hand's base towards a wrist pose (4, 4) (``SIM_BASE_MAX_FORCE``).

        Parameters
        ----------
        world_T_hand : ndarray, shape (4, 4)
            The target wrist pose (metres, world frame).
        """
        pos, quat = bullet_pose(world_T_hand)
        self.bullet.changeConstraint(self.constraint, pos, quat, maxForce=C.SIM_BASE_MAX_FORCE)

    def command(self, q: NDArray[np.float64], torque: NDArray[np.float64]) -> None:
        """Position targets ``q`` (rad) under torque limits ``torque`` (N m), per joint.

        Parameters
        ----------
        q : ndarray, shape (n_joints,)
            The joints' position targets (rad).
        torque : ndarray, shape (n_joints,)
            The joints' torque limits (N m).
        """
        b = self.bullet
        b.setJointMotorControlArray(
            self.uid, self.joint_ids, b.POSITION_CONTROL, targetPositions=q.tolist(),
            forces=torque.tolist(), positionGains=[C.SIM_POSITION_GAIN] * len(q),
            velocityGains=[1.0] * len(q))

    def finger_forces(self) -> dict[str, float]:
        """Normal force (N) on the object per finger (all its links) and ``"palm"``."""
        forces = dict.fromkeys(FINGERS, 0.0)
        forces["palm"] = 0.0
        for cp in self.bullet.getContactPoints(self.uid, self.obj):
            finger = self.link_finger.get(cp[3], "palm")
            forces[finger if finger in forces else "palm"] += float(cp[9])
        return forces

    def object_mass(self) -> float:
        """The object's total mass (kg), over all its links."""
        b = self.bullet
        return float(sum(b.getDynamicsInfo(self.obj, link)[0]
                         for link in range(-1, b.getNumJoints(self.obj))))

    def joint_positions(self) -> dict[str, float]:
        """The hand's joint angles (rad) by joint name."""
        states = self.bullet.getJointStates(self.uid, self.joint_ids)
        return {name: float(s[0]) for name, s in zip(self.hand.joint_names, states, strict=True)}

    def object_pose(self) -> NDArray[np.float64]:
        """World pose (4, 4) of the object's base (its centre of mass frame)."""
        return read_pose(self.bullet.getBasePositionAndOrientation(self.obj))

    def hand_pose(self) -> NDArray[np.float64]:
        """World pose (4, 4) of the hand's base (the wrist)."""
        return read_pose(self.bullet.getBasePositionAndOrientation(self.uid))

    def step(self) -> None:
        """One physics step of ``SIM_TIME_STEP``."""
        self.bullet.stepSimulation()
