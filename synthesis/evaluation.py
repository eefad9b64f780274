"""Query-then-execute evaluation on the bundled everyday objects (issue 7).

For every object kind, ``instances`` seeded instances (shape seed, a yaw on the table and a
camera azimuth), each seen as a partial cloud by the virtual sensor
(:func:`datasets.render_cloud`), decomposed, queried with :func:`synthesis.synthesize` and
executed in pybullet (:func:`synthesis.sim.runner.execute`, the real object's URDF). In the
same run, two baselines on the same instances:

* ``random``: the feasible candidates in a random order (what the ranking adds);
* ``power_side``: one medium-wrap power grasp (g3) from the robot's side at the centroid of
  the cloud (what the knowledge base adds over a fixed grasp).

Figures per method, under criterion A (lift and hold) and criterion B (A, then held against
the object's weight along the six axes; :mod:`synthesis.sim.attempt`): success@1 (the first
grasp succeeds), success within the top 5 (one of the first five does) and the mean number
of attempts until success under A (five counted for a failure). Each method's grasps are
tried until one passes B.
"""

from __future__ import annotations

import logging
import os
import time
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from graspkb.kb import constants as C
from graspkb.synthesis.object_folder import Scene

__all__ = ["METHODS", "RANK_POOL_MODES", "Scene", "describe_conditions", "evaluate",
           "format_report", "power_side_grasp", "scene"]

log = logging.getLogger(__name__)

METHODS = ("graspkb", "random", "power_side")
RANK_POOL_MODES = ("all", "other-objects", "none")
PLACEMENTS = ("upright", "dropped")


def _rz(angle: float) -> NDArray[np.float64]:
    c, s = np.cos(angle), np.sin(angle)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def power_side_grasp(model: Any, hand: str = "right") -> dict[str, Any]:
    """The baseline grasp: g3 (medium wrap) from the robot's side at the cloud's centroid.

    The palm faces the robot's viewing direction (``ROBOT_VIEW_DIRECTION``) and touches the
    cloud's near side at the centroid's height; fingers horizontal (right hand: up x
    approach direction), thumb up; the pre-grasp is ``PREGRASP_DISTANCE`` back. Both are
    aligned on the cloud's centre (:func:`synthesis.alignment.align_grasp`), as the
    planner aligns its candidates.

    Parameters
    ----------
    model : ObjectModel
        The decomposition of the cloud (its points and ``input_T_object``, metres).
    hand : str, optional
        ``"right"`` or ``"left"``.

    Returns
    -------
    dict of str to Any
        The grasp (``grasp``, ``object_T_grasp`` and ``object_T_pregrasp``, each
        shape (4, 4), metres, object frame; ``aperture`` and ``depth`` in m).
    """
    from graspkb.synthesis.alignment import align_grasp
    from graspkb.synthesis.poses import object_T_hand_from_axes

    world_R_object = np.asarray(model.input_T_object, dtype=np.float64)[:3, :3]
    view = world_R_object.T @ np.asarray(C.ROBOT_VIEW_DIRECTION, dtype=np.float64)
    up = world_R_object.T @ np.array([0.0, 0.0, 1.0])
    w = -(view - (view @ up) * up)  # from the centre towards the robot, horizontal
    w /= np.linalg.norm(w)
    fingers = np.cross(up, w) if hand == "right" else np.cross(w, up)
    pts = np.asarray(model.points, dtype=np.float64)
    depth = float(max((pts @ w).max(), 0.005))
    T = object_T_hand_from_axes(depth * w, -w, fingers, C.HAND_WRIST_TO_PALM)
    pre = T.copy()
    pre[:3, 3] += C.PREGRASP_DISTANCE * w
    T, pre, _ = align_grasp(hand, "g3", 2.0 * depth, T, pre, model.input_T_object,
                            depth=depth)
    return {"rank": 1, "grasp": "g3", "approach": "side", "part": "whole",
            "primitive": None, "object_T_grasp": T, "object_T_pregrasp": pre,
            "aperture": 2.0 * depth, "depth": depth}


def scene(name: str, index: int, seed: int = 0) -> Scene:
    """Instance ``index`` of object kind ``name`` under master seed ``seed``: its shape
    seed, a yaw on the table and a camera azimuth (±0.5 rad about the default view), and
    the partial cloud the virtual sensor sees. ``evaluate`` uses seed 0; the rank pool's
    practice (:mod:`datasets.practice`) other seeds, so they never share an instance.

    Parameters
    ----------
    name : str
        The bundled object kind (``"mug"``, ``"cereal_box"``, ...).
    index : int
        The instance's number (0, 1, ...).
    seed : int, optional
        The master seed.

    Returns
    -------
    Scene
        The object, its ``world_T_body`` (shape (4, 4), metres, world frame), the cloud
        (shape (n, 3), metres, world frame), the instance seed and the generator.
    """
    from graspkb import datasets

    rng = np.random.default_rng([seed, zlib.crc32(name.encode()), index])
    inst_seed = int(rng.integers(0, 2**31 - 1))
    obj = datasets.make_object(name, seed=inst_seed)
    world_T_body = _rz(float(rng.uniform(-np.pi, np.pi)))
    azimuth = float(rng.uniform(-0.5, 0.5))
    camera = _rz(azimuth)[:3, :3] @ np.asarray(C.SENSOR_DEFAULT_OFFSET)
    points, _ = datasets.render_cloud(obj, camera, world_T_object=world_T_body, seed=inst_seed)
    return Scene(name, obj, world_T_body, points, inst_seed, rng)


class _PoolView:
    """A knowledge base whose rank-pool trials are filtered (everything else delegated):
    ``"other-objects"`` drops the trials of the object being evaluated (leave-one-object-
    out), ``"none"`` drops them all."""

    def __init__(self, kb: Any, mode: str, name: str):
        self._kb, self._mode, self._name = kb, mode, name

    def __getattr__(self, attr: str) -> Any:
        return getattr(self._kb, attr)

    def rank_pool_trials(self, exclude_object: str | None = None,
                         exclude_source: str | None = None) -> dict[str, NDArray]:
        """The KB's trials without the evaluated object's (``exclude_object`` is that
        object), or none."""
        if self._mode == "none":
            from graspkb.kb.store import trial_arrays

            return trial_arrays([])
        return self._kb.rank_pool_trials(self._name, exclude_source)


def _pool_view(kb: Any, mode: str, name: str) -> Any:
    if mode == "all" or not hasattr(kb, "rank_pool_trials"):
        return kb
    return _PoolView(kb, mode, name)


def _score(attempts: Sequence[Any], top_k: int) -> dict[str, Any]:
    """One method's figures on one instance, under criterion A (``success_*``,
    ``attempts``) and B (``b_*``); the attempts went on until B passed."""
    first = next((i for i, a in enumerate(attempts) if a.success), None)
    first_b = next((i for i, a in enumerate(attempts) if a.success_b), None)
    return {
        "success_at_1": bool(attempts and attempts[0].success),
        "success_top5": first is not None and first < top_k,
        "attempts": (first + 1) if first is not None else top_k,
        "b_success_at_1": bool(attempts and attempts[0].success_b),
        "b_success_top5": first_b is not None and first_b < top_k,
        "b_attempts": (first_b + 1) if first_b is not None else top_k,
        "tried": len(attempts),
        "first_grasp": attempts[0].grasp if attempts else None,
        "wall_time": float(sum(a.wall_time for a in attempts)),
        "reasons": [a.reason for a in attempts],
        "failures": [a.failure for a in attempts],
    }


_NO_GRASP = {"success_at_1": False, "success_top5": False, "b_success_at_1": False,
             "b_success_top5": False, "tried": 0, "first_grasp": None, "wall_time": 0.0,
             "reasons": ["no feasible grasp"], "failures": ["no feasible grasp"]}
_FIGURES = ("success_at_1", "success_top5", "b_success_at_1", "b_success_top5")


def _summary(rows: Sequence[dict[str, Any]]) -> dict[str, float]:
    if not rows:
        return {"trials": 0, **dict.fromkeys(_FIGURES, float("nan")),
                "mean_attempts": float("nan")}
    return {
        "trials": len(rows),
        **{k: float(np.mean([r[k] for r in rows])) for k in _FIGURES},
        "mean_attempts": float(np.mean([r["attempts"] for r in rows])),
    }


def evaluate(
    objects: str | Sequence[str] = "all",
    instances: int = 3,
    kb: Any = None,
    *,
    task: str | None = "pick_lift",
    seed: int = 0,
    top_k: int = 5,
    hand: str = "right",
    methods: Sequence[str] = METHODS,
    rank_pool: str = "all",
    placement: str = "upright",
) -> dict[str, Any]:
    """Success rates of query-then-execute on the bundled objects, with two baselines.

    Parameters
    ----------
    objects : "all", sequence of str, or a folder
        Object kinds (``datasets.OBJECTS``), or a folder (a path, alone or as the one
        entry of the sequence) with one subfolder per object holding a ``model.urdf`` or
        a mesh (the YCB packaging; :mod:`synthesis.object_folder`): each instance rests
        in an orientation found by dropping it, with a random yaw, seen with the sensor's
        Kinect noise. Their names are not in the rank pool: never practised.
    instances : int
        Seeded instances per kind (shape, yaw on the table, camera azimuth).
    kb : KnowledgeBase, path or None
        The knowledge base (None: the bundled default).
    task : str or None
        Task of the queries.
    seed : int
        Master seed; instance i of an object uses a seed derived from (seed, name, i).
    top_k : int
        Grasps tried per trial for the "within top k" figure (5 in the issue).
    hand : {"right", "left"}
    methods : sequence of str
        Subset of :data:`METHODS`.
    rank_pool : {"all", "other-objects", "none"}
        Which of the KB's executed trials the rank pool uses: all, those of the other
        object kinds only (how the pool generalises to an object it never practised on),
        or none (the knowledge base's posteriors alone).
    placement : {"upright", "dropped"}
        Bundled objects standing as designed, seen without noise (:func:`scene`), or
        under a folder's protocol: resting as they fall, seen with Kinect noise
        (:func:`synthesis.object_folder.bundled_scene`). A folder is always "dropped".

    Returns
    -------
    dict
        ``overall`` and ``per_object`` figures per method and the ``trials`` rows.

    Raises
    ------
    ValueError
        An unknown ``placement``, ``method``, ``rank_pool``, hand or task, no object named, or
        ``instances`` < 1 (naming the option and the valid values).
    """
    from graspkb.kb import KnowledgeBase
    from graspkb.kb.vocabulary import check_hand, check_task

    if placement not in PLACEMENTS:
        raise ValueError(f"placement must be one of {', '.join(PLACEMENTS)}, got "
                         f"{placement!r}")
    names, make_scene = _scenes(objects, placement, seed)
    if not names:  # no trial: every figure would be NaN
        raise ValueError("objects names no object; give 'all' or bundled names "
                         "(datasets.OBJECTS)")
    if int(instances) < 1:
        raise ValueError(f"instances must be >= 1, got {instances}")
    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise ValueError(f"unknown methods {bad}; valid: {', '.join(METHODS)}")
    if rank_pool not in RANK_POOL_MODES:
        raise ValueError(f"rank_pool must be one of {', '.join(RANK_POOL_MODES)}, "
                         f"got {rank_pool!r}")
    check_hand(hand)
    task = None if task is None else check_task(task)
    needs_kb = any(m in ("graspkb", "random") for m in methods)
    own_kb = needs_kb and not hasattr(kb, "grasp_posterior")
    store = KnowledgeBase.open(kb) if own_kb else kb
    trials: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    try:
        for name in names:
            pool_kb = _pool_view(store, rank_pool, name) if needs_kb else None
            for i in range(int(instances)):
                row = _trial(make_scene(name, i), i, pool_kb, needs_kb, task=task,
                             hand=hand, top_k=top_k, methods=methods)
                log.info("%s #%d: %s", name, i, {m: row[m]["success_at_1"] for m in methods})
                trials.append(row)
    finally:
        if own_kb:
            store.close()
    overall = {m: _summary([t[m] for t in trials]) for m in methods}
    per_object = {n: {m: _summary([t[m] for t in trials if t["object"] == n]) for m in methods}
                  for n in names}
    return {"task": task, "instances": int(instances), "seed": seed, "top_k": top_k,
            "hand": hand, "rank_pool": rank_pool,
            "placement": "dropped" if _object_folder(objects) else placement,
            "methods": list(methods), "overall": overall, "per_object": per_object,
            "trials": trials, "wall_time": time.perf_counter() - t0,
            "simulation": next((t["simulation"] for t in trials if "simulation" in t), None)}


def _scenes(objects: Any, placement: str, seed: int
            ) -> tuple[list[str], Callable[[str, int], Scene]]:
    """The object names and ``make_scene(name, i)`` of an evaluation."""
    from graspkb.datasets.objects import object_names
    from graspkb.synthesis import object_folder as of

    folder = _object_folder(objects)
    if folder is not None:  # the objects of a folder, each placed as it rests
        found = {o.name: o for o in of.read_object_folder(folder)}
        rests = {n: of.resting_poses(o, seed=seed) for n, o in found.items()}
        return list(found), lambda name, i: of.folder_scene(found[name], rests[name], i, seed)
    if placement == "dropped":
        return object_names(objects), lambda name, i: of.bundled_scene(name, i, seed)
    return object_names(objects), lambda name, i: scene(name, i, seed)


def _object_folder(objects: Any) -> Path | None:
    """The folder ``objects`` names (a path, or a sequence of that one path), else None."""
    if isinstance(objects, (str, os.PathLike)) and objects != "all":
        entry = objects
    elif isinstance(objects, Sequence) and not isinstance(objects, str) and len(objects) == 1:
        entry = objects[0]
    else:
        return None
    path = Path(entry)
    return path if path.is_dir() else None


def _trial(sc: Scene, index: int, kb: Any, needs_kb: bool, *, task: str | None, hand: str,
           top_k: int, methods: Sequence[str]) -> dict[str, Any]:
    """One instance: decomposed, queried, and each method's grasps executed on it (the
    ``trials`` row of :func:`evaluate`)."""
    from graspkb.decomposition import decompose
    from graspkb.synthesis.planning.query import synthesize
    from graspkb.synthesis.sim.objects import load_object
    from graspkb.synthesis.sim.runner import execute

    model = decompose(sc.points, random_state=0)
    candidates = synthesize(model, kb, task=task, hand=hand) if needs_kb else []
    sim_obj = load_object(sc.obj, world_T_body=sc.world_T_body)
    row: dict[str, Any] = {"object": sc.name, "instance": index, "seed": sc.seed,
                           "candidates": len(candidates)}
    plans = {
        "graspkb": candidates[:top_k],
        "random": [candidates[j] for j in sc.rng.permutation(len(candidates))[:top_k]],
        "power_side": [power_side_grasp(model, hand)],
    }
    for method in methods:
        grasps = plans[method]
        if not grasps:
            row[method] = {**_NO_GRASP, "attempts": top_k, "b_attempts": top_k}
            continue
        attempts = execute(grasps, sim_obj, model=model, hand=hand, attempts=top_k,
                           seed=sc.seed, criterion="B")
        row[method] = _score(attempts, top_k)
        row.setdefault("simulation", attempts[0].conditions)
    return row


def describe_conditions(sim: dict[str, Any] | None) -> list[str]:
    """The lines that state what was simulated and how it was judged: the object, where its
    mass and inertia come from, the friction coefficients, criteria A and B (forces,
    durations, thresholds); ``sim`` is an attempt's ``conditions``.

    Parameters
    ----------
    sim : dict of str to Any or None
        An attempt's ``conditions`` (friction, criteria A and B), or None.

    Returns
    -------
    list of str
        The lines (forces in N, times in s, distances in m); empty when ``sim`` is None.
    """
    if not sim:
        return []
    f, a, b = sim["friction"], sim["criterion_a"], sim["criterion_b"]
    return [
        f"simulated: {sim['simulated_object']}; mass from {sim['mass_from']}; inertia from "
        f"{sim['inertia_from']}",
        f"friction: object {f['object']:g}, hand {f['hand']:g}, table {f['table']:g}, "
        f"spinning {f['spinning']:g}, rolling {f['rolling']:g}",
        f"criterion A: lift {a['lift']:g} m in {a['lift_time']:g} s, hold {a['hold_time']:g} s;"
        f" risen >= {a['min_rise']:g} m and >= {a['min_fingers']} fingers touching",
        f"criterion B: after A, {b['force_per_weight']:g} x the object's weight along "
        f"{' '.join(b['directions'])}, {b['time_each']:g} s each; moves < {b['max_move']:g} m "
        "in the hand",
    ]


def format_report(report: dict[str, Any]) -> str:
    """A plain-text table of :func:`evaluate`'s figures, per object and overall: success@1
    and within the top k under criteria A and B, mean attempts (A) per method, each
    object's simulated mass (kg) and mean number of feasible candidates, and the
    conditions (:func:`describe_conditions`).

    Parameters
    ----------
    report : dict of str to Any
        :func:`evaluate`'s report (``methods``, ``trials``, ``task``, ...).

    Returns
    -------
    str
        The table, one line per object and one overall.
    """
    methods = report["methods"]
    head = f"{'object':<16} {'kg':>5} {'cand':>5}" + "".join(
        f" {m + ' A@1':>16} {'top5':>5} {'B@1':>5} {'top5':>5} {'att':>5}" for m in methods)
    lines = [f"task {report['task']}, {report['instances']} instance(s) per object, "
             f"{report.get('hand', 'right')} hand",
             *describe_conditions(report.get("simulation")), head]
    masses: dict[str, list[float]] = {}
    candidates: dict[str, list[int]] = {}
    for t in report["trials"]:
        candidates.setdefault(t["object"], []).append(t["candidates"])
        if t.get("simulation"):
            masses.setdefault(t["object"], []).append(t["simulation"]["mass"])

    def row(label: str, figures: dict[str, dict[str, float]]) -> str:
        kg = f"{np.mean(masses[label]):>5.2f}" if label in masses else f"{'':>5}"
        got = candidates.get(label, [c for v in candidates.values() for c in v])
        kg += f" {np.mean(got):>5.0f}" if got else f" {'':>5}"
        cells = "".join(
            f" {figures[m]['success_at_1']:>16.0%} {figures[m]['success_top5']:>5.0%}"
            f" {figures[m].get('b_success_at_1', float('nan')):>5.0%}"
            f" {figures[m].get('b_success_top5', float('nan')):>5.0%}"
            f" {figures[m]['mean_attempts']:>5.2f}" for m in methods)
        return f"{label:<16} {kg}{cells}"

    for name, figures in report["per_object"].items():
        lines.append(row(name, figures))
    lines.append(row("overall", report["overall"]))
    lines.append(f"{len(report['trials'])} trials in {report['wall_time']:.1f} s")
    return "\n".join(lines)
