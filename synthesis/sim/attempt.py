"""One grasp attempt, run and judged: criterion A (lift and hold) and criterion B (issue 17).

:func:`run_attempt` executes the listed pre-grasp and grasp poses in a fresh world through
the phases of :mod:`synthesis.sim.controller` and judges them:

* **criterion A** (kept from issue 7): after lifting ``SIM_LIFT_HEIGHT`` and holding
  ``SIM_HOLD_TIME``, the object rose at least ``SIM_SUCCESS_LIFT`` and at least
  ``SIM_SUCCESS_MIN_FINGERS`` fingers touch it;
* **criterion B** (as DexGraspNet and BODex), tried once A passed: a force of
  ``SIM_DISTURBANCE_FORCE`` times the object's weight along world +x, −x, +y, −y, +z, −z,
  ``SIM_DISTURBANCE_TIME`` each, moves it less than ``SIM_DISTURBANCE_MAX_MOVE`` in the hand.

A failure names its phase (:data:`FAILURES`). :func:`conditions` states everything an
outcome depends on — the object, its mass and friction, the criteria's forces, durations and
thresholds — and every attempt carries it.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from graspkb.kb import constants as C
from graspkb.kb.vocabulary import FINGERS
from graspkb.synthesis.sim.controller import (
    DISTURBANCES,
    Clock,
    ForceController,
    approach,
    close,
    disturb,
    grip_strength,
    lift_and_hold,
    settle,
)
from graspkb.synthesis.sim.result import Attempt, ClosedHand
from graspkb.synthesis.sim.spec import GraspSpec

if TYPE_CHECKING:
    from graspkb.synthesis.sim.objects import SimObject
    from graspkb.synthesis.sim.recorder import Recorder
    from graspkb.synthesis.sim.scene import Simulation

__all__ = ["FAILURES", "GRAVITY", "approach_failure", "conditions", "criterion_a", "criterion_b",
           "run_attempt"]

log = logging.getLogger(__name__)

GRAVITY = 9.81  # m/s^2, as the simulation's
FAILURES = ("no finger reached the object", "pushed during the approach",
            "tipped over during the approach", "slipped during the lift",
            "dropped during the hold", "failed the disturbance")


def conditions(obj: SimObject, mass: float) -> dict[str, Any]:
    """What an attempt's outcome depends on, for its result and the reports.

    Parameters
    ----------
    obj : SimObject
    mass : float
        The simulated object's total mass (kg, all links).

    Returns
    -------
    dict
        :meth:`SimObject.physics <synthesis.sim.objects.SimObject.physics>`, ``mass``
        (kg), and ``criterion_a`` / ``criterion_b`` with their forces (N), durations (s)
        and thresholds (m).
    """
    return {
        **obj.physics(),
        "mass": round(mass, 6),
        "criterion_a": {"lift": C.SIM_LIFT_HEIGHT, "lift_time": C.SIM_LIFT_TIME,
                        "hold_time": C.SIM_HOLD_TIME, "min_rise": C.SIM_SUCCESS_LIFT,
                        "min_fingers": C.SIM_SUCCESS_MIN_FINGERS},
        "criterion_b": {"force": round(_push(mass), 6),
                        "force_per_weight": C.SIM_DISTURBANCE_FORCE,
                        "directions": [name for name, _ in DISTURBANCES],
                        "time_each": C.SIM_DISTURBANCE_TIME,
                        "max_move": C.SIM_DISTURBANCE_MAX_MOVE},
    }


def _push(mass: float) -> float:
    """Criterion B's force (N) for an object of ``mass`` kg."""
    return C.SIM_DISTURBANCE_FORCE * mass * GRAVITY


def _planned_poses(spec: GraspSpec, world_T_object: NDArray[np.float64],
                   rng: np.random.Generator, noise: float
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World pre-grasp and grasp wrist poses: the listed ones, with the arm's position
    error when ``noise`` > 0."""
    world_T_pre = world_T_object @ spec.object_T_pregrasp
    world_T_grasp = world_T_object @ spec.object_T_grasp
    if noise > 0:  # execution noise: a position error of the arm, metres
        jitter = rng.normal(0.0, noise, 3)
        world_T_pre = world_T_pre.copy()
        world_T_grasp = world_T_grasp.copy()
        world_T_pre[:3, 3] += jitter
        world_T_grasp[:3, 3] += jitter
    return world_T_pre, world_T_grasp


def approach_failure(start: NDArray[np.float64], end: NDArray[np.float64]) -> str | None:
    """Whether the approach pushed or tipped the object, as a failure reason.

    Parameters
    ----------
    start, end : ndarray, shape (4, 4)
        The object's world pose before and after the approach (m).

    Returns
    -------
    str or None
        ``"tipped over during the approach: tilted 32 deg (moved 0.041 m)"`` beyond
        ``SIM_TIPPED_ANGLE``, else ``"pushed during the approach: moved 0.023 m"`` beyond
        ``SIM_PUSHED_DISTANCE``, else None.
    """
    moved = float(np.linalg.norm(end[:3, 3] - start[:3, 3]))
    cos = (np.trace(start[:3, :3].T @ end[:3, :3]) - 1.0) / 2.0
    tilt = float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    if tilt > C.SIM_TIPPED_ANGLE:
        return f"{FAILURES[2]}: tilted {tilt:.0f} deg (moved {moved:.3f} m)"
    if moved > C.SIM_PUSHED_DISTANCE:
        return f"{FAILURES[1]}: moved {moved:.3f} m"
    return None


def run_attempt(sim: Simulation, spec: GraspSpec, obj: SimObject,
                world_T_object: NDArray[np.float64], rng: np.random.Generator, noise: float,
                recorder: Recorder, frame0: int) -> tuple[Attempt, int]:
    """Execute one grasp in a fresh world and judge it under criteria A and B.

    Parameters
    ----------
    sim : Simulation
    spec : GraspSpec
    obj : SimObject
    world_T_object : ndarray, shape (4, 4)
        The grasps' object frame in the world (m).
    rng : numpy.random.Generator
        Draws the execution noise.
    noise : float
        Standard deviation (m) of the arm's position error.
    recorder : Recorder
    frame0 : int
        The recorder's step count before this attempt.

    Returns
    -------
    attempt : Attempt
    step : int
        The recorder's step count after it.
    """
    t_start = time.perf_counter()
    sim.reset(obj)
    world_T_pre, world_T_grasp = _planned_poses(spec, world_T_object, rng, noise)
    q_open = sim.hand.pregrasp_posture(spec.grasp)
    sim.load_hand(world_T_pre, q_open)
    mass = sim.object_mass()
    ctrl = ForceController(sim, spec.grasp, mass)
    recorder.target = world_T_grasp[:3, 3]
    clock = Clock(sim, recorder, frame0)
    object_start = sim.object_pose()
    approach(sim, clock, world_T_pre, world_T_grasp, q_open)
    pushed = approach_failure(object_start, sim.object_pose())
    close(sim, clock, ctrl)
    common: dict[str, Any] = dict(
        rank=spec.rank, grasp=spec.grasp, approach=spec.approach, part=spec.part,
        primitive=spec.primitive, variant=spec.variant,
        features=None if spec.features is None else dict(spec.features), spec=spec,
        conditions=conditions(obj, mass))
    if not ctrl.touched:  # nothing to lift: skip the lift and hold
        forces = sim.finger_forces()
        reason = FAILURES[0] + (f" ({pushed})" if pushed else "")
        return Attempt(
            success=False, lift_height=0.0, contacts={f: forces[f] for f in FINGERS},
            grip_strength=grip_strength(forces), slip=0.0,
            wall_time=time.perf_counter() - t_start, sim_time=clock.sim_time, reason=reason,
            closed=_closed_hand(sim, world_T_object), failure=FAILURES[0], **common), clock.step
    settle(sim, clock, ctrl)
    closed = _closed_hand(sim, world_T_object)
    lift_contacts = sim.finger_forces()
    hand_T_obj0 = np.linalg.inv(sim.hand_pose()) @ sim.object_pose()
    z0 = sim.object_pose()[2, 3]
    risen = lift_and_hold(sim, clock, ctrl, world_T_grasp, z0, hand_T_obj0)
    forces = sim.finger_forces()
    final = sim.object_pose()
    lift = float(final[2, 3] - z0)
    hand_T_obj = np.linalg.inv(sim.hand_pose()) @ final
    slip = float(np.linalg.norm(hand_T_obj[:3, 3] - hand_T_obj0[:3, 3]))
    ok, reason, failure = criterion_a(lift, risen, forces, pushed)
    moved = disturb(sim, clock, ctrl, _push(mass)) if ok else None
    ok_b = moved is not None and len(moved) == len(DISTURBANCES) and max(
        moved.values()) < C.SIM_DISTURBANCE_MAX_MOVE
    if moved is not None:
        reason, failure = criterion_b(reason, moved, ok_b, _push(mass))
    attempt = Attempt(
        success=ok, lift_height=lift, contacts={f: forces[f] for f in FINGERS},
        grip_strength=grip_strength(forces), slip=slip,
        wall_time=time.perf_counter() - t_start, sim_time=clock.sim_time, reason=reason,
        lift_contacts={f: lift_contacts[f] for f in FINGERS}, closed=closed,
        success_b=ok_b, failure=failure, disturbance=moved, **common)
    log.info("grasp %d (%s, %s): %s", spec.rank, spec.grasp, spec.approach, reason)
    return attempt, clock.step


def _closed_hand(sim: Simulation, world_T_object: NDArray[np.float64]) -> ClosedHand:
    """The wrist pose (in the grasps' object frame) and the joints once the hand closed."""
    return ClosedHand(np.linalg.inv(world_T_object) @ sim.hand_pose(), sim.joint_positions())


def criterion_a(lift: float, risen: float, forces: Mapping[str, float],
                 pushed: str | None) -> tuple[bool, str, str | None]:
    """Criterion A after the hold, its reason and the failing phase.

    Parameters
    ----------
    lift : float
        How far the object rose (m) by the end of the hold.
    risen : float
        How far it had risen (m) when the lift ended.
    forces : mapping of str to float
        Normal force per finger at the end (N).
    pushed : str or None
        :func:`approach_failure` of the approach.

    Returns
    -------
    ok : bool
        Risen ``SIM_SUCCESS_LIFT`` and touched by ``SIM_SUCCESS_MIN_FINGERS`` fingers.
    reason : str
    failure : str or None
        The approach when it pushed or tipped the object, else the lift when the object
        had not risen ``SIM_SUCCESS_LIFT`` by its end, else the hold (:data:`FAILURES`).
    """
    touching = [f for f in FINGERS if forces[f] > 1e-3]
    if lift >= C.SIM_SUCCESS_LIFT and len(touching) >= C.SIM_SUCCESS_MIN_FINGERS:
        return True, f"lifted {lift:.3f} m, held by {', '.join(touching)}", None
    if lift >= C.SIM_SUCCESS_LIFT:
        what = f"only {len(touching)} finger(s) still touch the object"
    else:
        what = f"rose {lift:.3f} m of {C.SIM_LIFT_HEIGHT:.2f} m"
    if pushed:
        return False, f"{pushed}; {what}", pushed.split(":")[0]
    if risen < C.SIM_SUCCESS_LIFT:
        return False, f"{FAILURES[3]}: {what}", FAILURES[3]
    return False, f"{FAILURES[4]}: {risen:.3f} m up when the hold began, {what}", FAILURES[4]


def criterion_b(reason: str, moved: Mapping[str, float], ok: bool, force: float
                 ) -> tuple[str, str | None]:
    """Criterion A's reason with B's verdict appended, and B's failure.

    Parameters
    ----------
    reason : str
        Criterion A's.
    moved : mapping of str to float
        :func:`~synthesis.sim.controller.disturb`'s displacements (m), in push order.
    ok : bool
        Whether B passed.
    force : float
        The push (N).

    Returns
    -------
    reason : str
    failure : str or None
        ``"failed the disturbance along -z"`` (the last push made), None when B passed.
    """
    if ok:
        return (f"{reason}; held against {force:.2f} N along +-x, +-y, +-z (moved at most "
                f"{max(moved.values()):.3f} m)"), None
    axis = list(moved)[-1]  # the pushes stop at the first that fails
    failure = f"{FAILURES[5]} along {axis}"
    return (f"{reason}; {failure}: moved {moved[axis]:.3f} m in the hand (limit "
            f"{C.SIM_DISTURBANCE_MAX_MOVE:g} m) under {force:.2f} N"), failure
