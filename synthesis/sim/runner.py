"""Executing ranked grasps with the simulated hand in pybullet (issue 7).

:func:`execute` tries grasps in rank order, each in a freshly reset world
(:func:`~synthesis.sim.controller.run_attempt`), until one lifts the object.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from graspkb.kb import constants as C
from graspkb.synthesis.hand import HandModel
from graspkb.synthesis.sim.attempt import run_attempt
from graspkb.synthesis.sim.objects import SimObject, load_object, part_centres
from graspkb.synthesis.sim.recorder import Recorder
from graspkb.synthesis.sim.result import Attempt
from graspkb.synthesis.sim.scene import Simulation
from graspkb.synthesis.sim.spec import GraspSpec, check_pose

__all__ = ["check_on_object", "execute"]


def check_on_object(spec: GraspSpec, obj: SimObject, hand: HandModel) -> None:
    """Refuse a grasp whose pose is not of this object.

    Parameters
    ----------
    spec : GraspSpec
        The grasp (its poses in metres, object frame).
    obj : SimObject
        The body it is executed on (its parts' centres, metres).
    hand : HandModel
        The hand whose palm centre is measured.

    Raises
    ------
    ValueError
        Its palm centre lies more than ``SIM_MAX_POSE_OFFSET`` from the centre of its part
        (when the part is known), or its pre-grasp that far from the grasp: a pose of
        another object or frame.
    """
    centre = obj.part_centres.get(spec.part or "")
    if centre is not None:
        G = spec.object_T_grasp
        distance = float(np.linalg.norm(G[:3, :3] @ hand.palm_centre + G[:3, 3] - centre))
        if distance > C.SIM_MAX_POSE_OFFSET:
            raise ValueError(f"grasp {spec.rank} ({spec.grasp}) lies {distance:.3g} m from the "
                             f"centre of its part {spec.part!r}, more than "
                             f"{C.SIM_MAX_POSE_OFFSET:g} m: its pose is not of this object "
                             "(query it again)")
    approach = float(np.linalg.norm(spec.object_T_pregrasp[:3, 3]
                                    - spec.object_T_grasp[:3, 3]))
    if approach > C.SIM_MAX_POSE_OFFSET:
        raise ValueError(f"grasp {spec.rank} ({spec.grasp}): its pre-grasp lies {approach:.3g} "
                         f"m from the grasp, more than {C.SIM_MAX_POSE_OFFSET:g} m (the synthesis "
                         f"puts it {C.PREGRASP_DISTANCE:g} m back)")


def execute(
    grasps: Iterable[Any],
    obj: Any,
    *,
    world_T_object: ArrayLike | None = None,
    world_T_body: ArrayLike | None = None,
    model: Any = None,
    hand: str = "right",
    attempts: int | None = None,
    seed: int = 0,
    noise: float = 0.0,
    record: str | Path | Recorder | None = None,
    gui: bool = False,
    stop_on_success: bool = True,
    criterion: str = "A",
) -> list[Attempt]:
    """Try ranked grasps on an object in pybullet until one lifts it.

    Its keyword options each name one independent choice of the run (frames, hand,
    budget, seed, noise, output), as a command line's would.

    Parameters
    ----------
    grasps : iterable of GraspCandidate, dict (grasp-list JSON entries) or GraspSpec
        In rank order; poses are hand-frame poses in the grasps' object frame.
    obj : str, Path, EverydayObject, ObjectModel, ndarray or SimObject
        See :func:`~synthesis.sim.objects.load_object`.
    world_T_object : array_like, shape (4, 4), optional
        Pose of the grasps' object frame in the world (the grasp-list JSON's
        ``world_T_object``). Default: the built object's own (for a cloud or ObjectModel,
        its ``input_T_object``; otherwise the body frame).
    world_T_body : array_like, shape (4, 4), optional
        Placement of a bundled object, URDF or mesh.
    model : ObjectModel, optional
        The decomposition the grasps were synthesised on: its ``input_T_object`` is the
        default ``world_T_object`` and its parts' centres align the grasps.
    hand : {"right", "left"}
    attempts : int, optional
        At most this many grasps are tried (default all).
    seed : int
        Seeds the execution noise and a bundled object's instance.
    noise : float
        Standard deviation (m) of a position error added to each attempt's hand poses.
    record : path or Recorder, optional
        Write the attempts as a GIF (``.gif``), a folder of PNG frames (a path without a
        suffix, or a folder) or PNG frames beside the path (any other suffix); see
        :class:`~synthesis.sim.recorder.Recorder`.
    gui : bool
        Open the pybullet window (falls back to headless with a warning without display).
    stop_on_success : bool
        Stop at the first success (default); False runs every grasp (benchmarks).
    criterion : {"A", "B"}
        Which success stops: criterion A (lift and hold) or B (A, then held against its
        weight along the six axes). Every attempt is judged under both.

    Returns
    -------
    list of Attempt
        In the order tried.

    Raises
    ------
    ValueError
        No grasps, ``attempts`` < 1, a negative ``noise``, an unknown ``criterion``, a
        malformed grasp, a grasp
        that is not of this object, or an object that cannot be built.
    """
    specs = [GraspSpec.from_any(g, i + 1) for i, g in enumerate(grasps)]
    if attempts is not None:
        if int(attempts) < 1:
            raise ValueError(f"attempts must be >= 1, got {attempts}")
        specs = specs[: int(attempts)]
    if not specs:
        raise ValueError("no grasps to execute; run `graspkb query` first or pass --task")
    if criterion not in ("A", "B"):
        raise ValueError(f"criterion must be 'A' or 'B', got {criterion!r}")
    if noise < 0 or not np.isfinite(noise):
        raise ValueError(f"noise must be a standard deviation >= 0 in metres, got {noise}")
    hand_model = HandModel(hand)
    sim_obj = load_object(obj, world_T_body=world_T_body, seed=seed)
    if model is not None:
        sim_obj = replace(sim_obj, part_centres=part_centres(model))
        if world_T_object is None:
            world_T_object = model.input_T_object
    if world_T_object is not None:
        frame = check_pose(world_T_object, "world_T_object").copy()
        frame[2, 3] += sim_obj.raised  # the body was raised onto the table: follow it
    else:
        frame = sim_obj.world_T_object
    for spec in specs:
        check_on_object(spec, sim_obj, hand_model)
    rng = np.random.default_rng(seed)
    recorder = record if isinstance(record, Recorder) else Recorder(record)
    sim = Simulation(hand_model, gui=gui)
    results: list[Attempt] = []
    try:
        step = 0
        for spec in specs:
            attempt, step = run_attempt(sim, spec, sim_obj, frame, rng, noise, recorder, step)
            results.append(attempt)
            if stop_on_success and (attempt.success_b if criterion == "B" else attempt.success):
                break
    finally:
        sim.close()
    recorder.write()
    return results
