"""The phases of a grasp attempt: approach, tactile closing, force control, lift and hold,
and criterion B's pushes (issues 7, 17).

In a freshly reset simulation (:class:`~synthesis.sim.scene.Simulation`) the hand appears
at the pre-grasp pose in its open pre-shape and its base moves along the approach axis to
the grasp pose (:func:`approach`); each finger closes along the grasp type's synergy until
its tactile normal force passes :data:`~kb.constants.TACTILE_CONTACT_THRESHOLD`
(:func:`close`), then a per-finger force controller (:class:`ForceController`, a PI loop
on the finger's motor torque limit, the low-level controller of the handover paper Section
6.1.1) holds its force set-point; for three-finger precision grasps the set-points satisfy
the grip strength of Eq. 6.1, g = 2/3 f_thumb + 1/3 (f_index + f_middle). Once every
finger in contact presses :data:`~kb.constants.GRIP_CONVERGED` of its set-point (after
0.15 s of force control, at most 0.5 s: :func:`settle`), the hand lifts 0.10 m and holds
2 s (:func:`lift_and_hold`); criterion B then pushes the held object along the six world
axes (:func:`disturb`). :mod:`synthesis.sim.attempt` runs the phases and judges them.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from graspkb.kb import constants as C
from graspkb.kb.vocabulary import FINGERS
from graspkb.kb.vocabulary import grasp as grasp_type
from graspkb.synthesis.hand import HandModel

if TYPE_CHECKING:
    from graspkb.synthesis.sim.recorder import Recorder
    from graspkb.synthesis.sim.scene import Simulation

__all__ = ["DISTURBANCES", "Clock", "Finger", "ForceController", "approach", "close",
           "disturb", "grip_converged", "grip_strength", "interp_pose", "lift_and_hold",
           "set_points", "settle"]

log = logging.getLogger(__name__)


# ----------------------------------------------------------------------------- force control


def set_points(hand: HandModel, gid: str, active: Sequence[str], mass: float
               ) -> dict[str, float]:
    """Per-finger force set-points (N) from the object's weight and the friction cone.

    Parameters
    ----------
    hand : HandModel
    gid : str
        Grasp type id.
    active : sequence of str
        The grasp type's fingers.
    mass : float
        The object's mass, kg.

    Three-finger precision grasps (thumb, index, middle) take the handover paper's grip
    strength (Eq. 6.1): f_thumb = g and f_index = f_middle = g / 2 balance the thumb
    against the two fingers and give g = 2/3 f_thumb + 1/3 (f_index + f_middle).
    """
    mu = min(C.SIM_HAND_FRICTION, C.SIM_OBJECT_FRICTION)
    weight = 9.81 * max(mass, 0.01)
    n = max(len(active), 2)
    base = float(np.clip(C.GRIP_SAFETY * weight / (mu * n / 2), C.GRIP_FORCE_MIN,
                         C.GRIP_FORCE_MAX))
    g = grasp_type(gid)
    if g.grasp_class == "precision" and set(active) == {"thumb", "index", "middle"}:
        grip = float(np.clip(C.GRIP_SAFETY * weight / mu, C.GRIP_FORCE_MIN, C.GRIP_FORCE_MAX))
        return {"thumb": grip, "index": grip / 2, "middle": grip / 2}
    return dict.fromkeys(active, base)


def grip_converged(forces: Mapping[str, float], fingers: Mapping[str, Any]) -> bool:
    """Whether every finger in contact presses at least GRIP_CONVERGED of its set-point.

    A finger that touched and lost its contact is not waited for: it cannot converge, and
    squeezing on with the others pushed the part out of the hand.

    Parameters
    ----------
    forces : mapping of str to float
        Finger -> normal force it presses now (N).
    fingers : mapping of str to Any
        Finger -> its controller state (set-point in N, whether it touched).

    Returns
    -------
    bool
        True when every finger still in contact reached its share of the set-point.
    """
    return all(forces[f] >= C.GRIP_CONVERGED * fg.set_point for f, fg in fingers.items()
               if fg.active and forces[f] >= C.TACTILE_CONTACT_THRESHOLD)


def grip_strength(forces: Mapping[str, float]) -> float:
    """Handover paper Eq. 6.1: g = 2/3 f_thumb + 1/3 (f_index + f_middle), newtons.

    Parameters
    ----------
    forces : mapping of str to float
        Finger name (``"thumb"``, ``"index"``, ``"middle"``, ...) -> normal force (N); a
        missing finger counts 0.

    Returns
    -------
    float
        The grip strength g (N).
    """
    return 2.0 / 3.0 * forces.get("thumb", 0.0) + (
        forces.get("index", 0.0) + forces.get("middle", 0.0)) / 3.0  # Eq. 6.1


@dataclass
class Finger:
    """Controller state of one finger."""

    slots: list[int]  # positions of its joints in the HandModel joint vector
    active: bool
    s: float = 0.0  # closure along the synergy, 0 (open) .. 1
    touching: bool = False
    torque: float = 0.0  # N m, the integral part of the force loop
    set_point: float = 0.0  # N


class ForceController:
    """Closing along the synergy, then per-finger force control (handover Section 6.1.1).

    While closing, each finger moves with a guarded (low) torque; on its tactile event it
    stops where it touched, so it does not push the part away while the others arrive;
    once every active finger touches (or the closing time is up: :meth:`squeeze`) each
    finger is force-controlled: a PI loop on its motor torque limit towards its grip
    set-point.

    Parameters
    ----------
    sim : Simulation
        With the hand loaded.
    gid : str
        Grasp type id.
    mass : float
        The object's mass (kg), for the set-points.
    """

    def __init__(self, sim: Simulation, gid: str, mass: float):
        hand = sim.hand
        self.sim, self.hand = sim, hand
        self.q_open = hand.pregrasp_posture(gid)
        self.dq = hand.closing_synergy(gid)
        active = hand.active_fingers(gid)
        targets = set_points(hand, gid, active, mass)
        self.fingers = {f: Finger(list(hand.finger_joints[f]), f in active,
                                  set_point=targets.get(f, 0.0)) for f in FINGERS}
        self.moving = np.abs(self.dq) > 1e-9
        self.torque = np.where(self.moving, C.SIM_GUARDED_TORQUE * hand.scale, sim.efforts)
        self.squeezing = False
        self.order = [f for f in FINGERS if self.fingers[f].active]
        self.slots = {f: np.asarray(self.fingers[f].slots) for f in self.order}
        self.lever = C.FINGER_LEVER * hand.scale
        self.limits: dict[str, float] = {}
        self._update_limits()
        self.s_joint = np.zeros(len(self.q_open))
        self.rate = C.SIM_TIME_STEP / C.SIM_SYNERGY_TIME  # closure fraction per step

    def _update_limits(self) -> None:
        # anti-windup: a finger that loses its contact must not wind its torque up to the
        # motor limit and fling the part when it touches again; cap at twice the torque of
        # its set-point on a fingertip lever
        for f in self.order:
            self.limits[f] = min(float(self.sim.efforts[self.slots[f]].max()),
                                 2.0 * self.fingers[f].set_point * self.lever)

    @property
    def touched(self) -> list[str]:
        """The fingers whose tactile event came."""
        return [f for f, fg in self.fingers.items() if fg.touching]

    def all_touching(self) -> bool:
        """Whether every active finger touches."""
        return all(fg.touching or not fg.active for fg in self.fingers.values())

    def squeeze(self) -> None:
        """Force control from now on, with whatever touches."""
        self.squeezing = True

    def converged(self, forces: Mapping[str, float]) -> bool:
        """:func:`grip_converged` on these forces.

        Parameters
        ----------
        forces : mapping of str to float
            Finger -> normal force it presses now (N).

        Returns
        -------
        bool
            True when every finger in contact presses ``GRIP_CONVERGED`` of its set-point.
        """
        return grip_converged(forces, self.fingers)

    def raise_set_points(self) -> None:
        """The slip reflex: every set-point times ``SLIP_REFLEX_GAIN`` (at most
        ``GRIP_FORCE_MAX``)."""
        for fg in self.fingers.values():
            fg.set_point = min(fg.set_point * C.SLIP_REFLEX_GAIN, C.GRIP_FORCE_MAX)
        self._update_limits()

    def command(self, forces: Mapping[str, float], closing: bool) -> None:
        """One control step on the fingers' normal forces (N).

        Parameters
        ----------
        forces : mapping of str to float
            Finger -> normal force it presses now (N).
        closing : bool
            True while closing (a finger not yet touching moves on), False under force control.
        """
        dt = C.SIM_TIME_STEP
        if not self.squeezing and all(self.fingers[f].touching for f in self.order):
            self.squeezing = True
        efforts, torque = self.sim.efforts, self.torque
        for f in self.order:
            fg = self.fingers[f]
            force = forces[f]
            if not fg.touching and force >= C.TACTILE_CONTACT_THRESHOLD:
                fg.touching = True  # tactile event
                fg.torque = C.SIM_GUARDED_TORQUE * self.hand.scale
            if (closing and not fg.touching) or self.squeezing:
                fg.s = min(fg.s + self.rate, 1.0)
            idx = self.slots[f]
            if fg.touching and self.squeezing:
                err = fg.set_point - force
                fg.torque = min(max(fg.torque + C.FORCE_KI * err * dt, 0.02), self.limits[f])
                tau = min(max(fg.torque + C.FORCE_KP * err, 0.02), self.limits[f])
                torque[idx] = np.where(self.moving[idx], np.minimum(tau, efforts[idx]),
                                       efforts[idx])
            self.s_joint[idx] = fg.s
        q = np.clip(self.q_open + self.s_joint * self.dq, self.hand.lower, self.hand.upper)
        self.sim.command(q, torque)


# ----------------------------------------------------------------------------- phases


class Clock:
    """Steps the simulation and the recorder together, counting the steps."""

    def __init__(self, sim: Simulation, recorder: Recorder, step: int):
        self.sim, self.recorder = sim, recorder
        self.start = self.step = step

    def tick(self) -> None:
        """One physics step, recorded when due."""
        self.sim.step()
        self.recorder.capture(self.sim.bullet, self.step)
        self.step += 1

    @property
    def sim_time(self) -> float:
        """Simulated seconds since the attempt began."""
        return (self.step - self.start) * C.SIM_TIME_STEP


def interp_pose(A: NDArray[np.float64], B: NDArray[np.float64], t: float
                ) -> NDArray[np.float64]:
    """Pose (4, 4) a fraction t of the way from A to B (linear position, slerp rotation).

    Parameters
    ----------
    A, B : ndarray, shape (4, 4)
        The start and end poses (metres, same frame).
    t : float
        The fraction of the way, 0 (A) to 1 (B).

    Returns
    -------
    ndarray, shape (4, 4)
        The interpolated pose (metres, the frame of A and B).
    """
    T = B.copy()
    T[:3, 3] = (1 - t) * A[:3, 3] + t * B[:3, 3]
    if not np.allclose(A[:3, :3], B[:3, :3], atol=1e-9):
        from scipy.spatial.transform import Rotation, Slerp

        key = Rotation.from_matrix(np.stack([A[:3, :3], B[:3, :3]]))
        T[:3, :3] = Slerp([0.0, 1.0], key)([t]).as_matrix()[0]
    return T


def approach(sim: Simulation, clock: Clock, world_T_pre: NDArray[np.float64],
             world_T_grasp: NDArray[np.float64], q_open: NDArray[np.float64]) -> None:
    """Pre-grasp -> grasp along the approach axis in ``SIM_APPROACH_TIME``, hand open.

    Parameters
    ----------
    sim : Simulation
        The scene with the hand and the object loaded.
    clock : Clock
        The simulated time (s) and the recorder of its frames.
    world_T_pre : ndarray, shape (4, 4)
        The wrist's pre-grasp pose (metres, world frame).
    world_T_grasp : ndarray, shape (4, 4)
        The wrist's grasp pose (metres, world frame).
    q_open : ndarray, shape (n_joints,)
        The open pre-shape's joint angles (rad), held during the approach.
    """
    n_app = int(round(C.SIM_APPROACH_TIME / C.SIM_TIME_STEP))
    for k in range(1, n_app + 1):
        sim.move_base(interp_pose(world_T_pre, world_T_grasp, k / n_app))
        sim.command(q_open, sim.efforts)
        clock.tick()


def close(sim: Simulation, clock: Clock, ctrl: ForceController) -> None:
    """Close with tactile feedback until every active finger touches, at most
    ``SIM_CLOSE_TIME``.

    Parameters
    ----------
    sim : Simulation
        The scene with the hand and the object loaded.
    clock : Clock
        The simulated time (s) and the recorder of its frames.
    ctrl : ForceController
        The fingers' force controller (set-points in N).
    """
    for _ in range(int(round(C.SIM_CLOSE_TIME / C.SIM_TIME_STEP))):
        ctrl.command(sim.finger_forces(), closing=True)
        clock.tick()
        if ctrl.all_touching():
            break


def settle(sim: Simulation, clock: Clock, ctrl: ForceController) -> None:
    """Force control before the lift, with whatever touches when the closing time is up:
    at least ``SIM_SETTLE_TIME``, then until the grip has converged, at most
    ``SIM_SETTLE_MAX`` (lifting on a half-built grip, at a third of the set-points, slid
    the part out of the fingers).

    Parameters
    ----------
    sim : Simulation
        The scene with the hand and the object loaded.
    clock : Clock
        The simulated time (s) and the recorder of its frames.
    ctrl : ForceController
        The fingers' force controller (set-points in N).
    """
    ctrl.squeeze()
    n_min = int(round(C.SIM_SETTLE_TIME / C.SIM_TIME_STEP))
    for k in range(1, int(round(C.SIM_SETTLE_MAX / C.SIM_TIME_STEP)) + 1):
        forces = sim.finger_forces()
        ctrl.command(forces, closing=False)
        clock.tick()
        if k >= n_min and ctrl.converged(forces):
            break


def _stabilise(sim: Simulation, ctrl: ForceController, obj_pose: NDArray[np.float64],
               hand_T_last: NDArray[np.float64]) -> NDArray[np.float64]:
    """The high-level stabiliser (handover Section 6.1.1 regulates the object position by
    the force set-points): the part moved more than ``SLIP_REFLEX_DISTANCE`` in the hand
    since the last check raises every set-point. Returns the object's pose in the hand."""
    hand_T_obj = np.linalg.inv(sim.hand_pose()) @ obj_pose
    if np.linalg.norm(hand_T_obj[:3, 3] - hand_T_last[:3, 3]) > C.SLIP_REFLEX_DISTANCE:
        ctrl.raise_set_points()
    return hand_T_obj


def lift_and_hold(sim: Simulation, clock: Clock, ctrl: ForceController,
                  world_T_grasp: NDArray[np.float64], z0: float,
                  hand_T_obj0: NDArray[np.float64]) -> float:
    """Lift ``SIM_LIFT_HEIGHT`` in ``SIM_LIFT_TIME``, hold ``SIM_HOLD_TIME``.

    Every ``SLIP_CHECK_STEPS`` the hold is cut short when the object fell
    ``SIM_DROP_DISTANCE`` below ``z0`` (m), and the stabiliser (:func:`_stabilise`) watches
    the part in the hand (from ``hand_T_obj0``, (4, 4)).

    Parameters
    ----------
    sim : Simulation
        The scene with the hand and the object loaded.
    clock : Clock
        The simulated time (s) and the recorder of its frames.
    ctrl : ForceController
        The fingers' force controller (set-points in N).
    world_T_grasp : ndarray, shape (4, 4)
        The wrist's grasp pose the lift starts from (metres, world frame).
    z0 : float
        The object's centre height before the lift (m, world frame).
    hand_T_obj0 : ndarray, shape (4, 4)
        The object's pose in the hand when the grip converged (metres, hand frame).

    Returns
    -------
    float
        How far the object had risen (m) when the lift ended (the hold began).
    """
    n_lift = int(round(C.SIM_LIFT_TIME / C.SIM_TIME_STEP))
    n_hold = int(round(C.SIM_HOLD_TIME / C.SIM_TIME_STEP))
    lifted = world_T_grasp.copy()
    lifted[2, 3] += C.SIM_LIFT_HEIGHT
    hand_T_last = hand_T_obj0
    risen = 0.0
    for k in range(1, n_lift + n_hold + 1):
        if k <= n_lift:
            sim.move_base(interp_pose(world_T_grasp, lifted, k / n_lift))
        ctrl.command(sim.finger_forces(), closing=False)
        clock.tick()
        if k == n_lift:
            risen = float(sim.object_pose()[2, 3] - z0)
        if k % C.SLIP_CHECK_STEPS == 0:
            obj_pose = sim.object_pose()
            if obj_pose[2, 3] < z0 - C.SIM_DROP_DISTANCE:
                if k < n_lift:
                    risen = float(obj_pose[2, 3] - z0)
                break  # dropped: nothing more to learn from the hold
            hand_T_last = _stabilise(sim, ctrl, obj_pose, hand_T_last)
    return risen


DISTURBANCES = (("+x", (1.0, 0.0, 0.0)), ("-x", (-1.0, 0.0, 0.0)), ("+y", (0.0, 1.0, 0.0)),
                ("-y", (0.0, -1.0, 0.0)), ("+z", (0.0, 0.0, 1.0)), ("-z", (0.0, 0.0, -1.0)))


def disturb(sim: Simulation, clock: Clock, ctrl: ForceController, force: float
            ) -> dict[str, float]:
    """Criterion B: push the held object along world +x, -x, +y, -y, +z, -z in turn.

    Each push applies ``force`` (N) at the object's centre of mass for
    ``SIM_DISTURBANCE_TIME`` while the fingers stay force-controlled (and the stabiliser
    watches); the object's largest displacement in the hand during the push, from where it
    sat when the push began, is measured every ``SLIP_CHECK_STEPS`` and at the end. The
    pushes stop at the first that moves it ``SIM_DISTURBANCE_MAX_MOVE`` or more.

    Parameters
    ----------
    sim : Simulation
        The scene with the hand and the object loaded.
    clock : Clock
        The simulated time (s) and the recorder of its frames.
    ctrl : ForceController
        The fingers' force controller (set-points in N).
    force : float
        The push's magnitude (N), applied at the centre of mass.

    Returns
    -------
    dict of str to float
        Direction (``"+x"`` …) -> largest displacement (m), for the pushes made.
    """
    b = sim.bullet
    n = int(round(C.SIM_DISTURBANCE_TIME / C.SIM_TIME_STEP))
    moved: dict[str, float] = {}
    for name, direction in DISTURBANCES:
        push = (force * np.asarray(direction)).tolist()
        start = hand_T_last = np.linalg.inv(sim.hand_pose()) @ sim.object_pose()
        worst = 0.0
        for k in range(1, n + 1):
            com = b.getBasePositionAndOrientation(sim.obj)[0]
            b.applyExternalForce(sim.obj, -1, push, com, b.WORLD_FRAME)
            ctrl.command(sim.finger_forces(), closing=False)
            clock.tick()
            if k % C.SLIP_CHECK_STEPS == 0 or k == n:
                hand_T_last = _stabilise(sim, ctrl, sim.object_pose(), hand_T_last)
                worst = max(worst, float(np.linalg.norm(hand_T_last[:3, 3] - start[:3, 3])))
                if worst >= C.SIM_DISTURBANCE_MAX_MOVE:
                    break
        moved[name] = worst
        if worst >= C.SIM_DISTURBANCE_MAX_MOVE:
            break
    return moved


