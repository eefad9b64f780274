"""``graspkb execute``, ``graspkb evaluate``, ``graspkb replay``: the simulated hand (issue 7).

pybullet, trimesh and the knowledge base are imported inside the ``run_*`` functions so that
``graspkb --help`` stays fast.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from graspkb.kb.vocabulary import HANDS
from graspkb.synthesis.cli import EXIT_NO_RESULT, EXIT_OK, UsageError
from graspkb.synthesis.commands import positive_float, positive_int, seed

__all__ = ["register", "run_evaluate", "run_execute", "run_replay"]

log = logging.getLogger(__name__)

_RECORD_HELP = ("write the attempts as a GIF (OUT.gif), as PNG frames in a folder (DIR: "
                "DIR/frame_0000.png, ...) or beside OUT.png (OUT_0000.png, ...)")


def register(subparsers: Any) -> None:
    ex = subparsers.add_parser(
        "execute", help="execute ranked grasps with the simulated hand (pybullet)",
        description="Execute a grasp list on an object in pybullet: approach, close with "
                    "tactile feedback, lift 0.10 m, hold 2 s; the ranked grasps are tried "
                    "in order until one lifts the object. Exit status 0 when the attempts "
                    "ran (lifted or not: the result feeds `graspkb feedback`), 1 when there "
                    "is no grasp to execute, 2 for bad input.")
    ex.add_argument("object", metavar="CLOUD_OR_OBJECT",
                    help="a point cloud (built from its superquadrics; with --grasps the "
                         "cloud the list was computed on), a triangle mesh (simulated as "
                         "is; with --task the virtual sensor's view of it is queried), a "
                         "URDF (with --grasps only), or a bundled object name "
                         "(datasets.OBJECTS)")
    src = ex.add_mutually_exclusive_group()
    src.add_argument("--grasps", metavar="GRASPS.json",
                     help="grasp list written by `graspkb query --json`")
    src.add_argument("--task", help="no grasp list: render/decompose the object and query "
                                    "the knowledge base for this task")
    ex.add_argument("--kb", help="knowledge base for --task (default: the bundled one)")
    ex.add_argument("--attempts", type=positive_int, default=None, metavar="K",
                    help="try at most K grasps (default: every grasp of --grasps; with "
                         "--task the 5 best)")
    ex.add_argument("--hand", choices=HANDS, default=None,
                    help="hand (default: the grasp list's, else right)")
    ex.add_argument("--gui", action="store_true", help="show the pybullet window")
    ex.add_argument("--record", metavar="OUT.gif|DIR", help=_RECORD_HELP)
    ex.add_argument("--json", metavar="RESULT.json", help="write the execution result")
    ex.add_argument("--scale", type=positive_float, default=None,
                    help="multiply a cloud's coordinates by S first (0.001 for millimetres; "
                         "with --grasps the list's own scale is used, and S must equal it)")
    ex.add_argument("--seed", type=seed, default=0, help="seed (object instance, noise)")
    ex.set_defaults(func=run_execute)

    ev = subparsers.add_parser(
        "evaluate", help="query-then-execute success rates on the bundled objects",
        description="For each bundled object (seeded instances and poses, partial clouds "
                    "from the virtual sensor): query, execute, and report success@1, "
                    "success within the top 5 and mean attempts, with two baselines "
                    "(a random feasible grasp; a side power grasp at the centroid).")
    ev.add_argument("--objects", default="all", help="'all' or comma-separated names")
    ev.add_argument("--instances", type=positive_int, default=3, metavar="N",
                    help="instances (seed, pose, camera) per object (default 3)")
    ev.add_argument("--kb", help="knowledge base (default: the bundled one)")
    ev.add_argument("--task", default="pick_lift", help="task of the queries")
    ev.add_argument("--json", metavar="OUT.json", help="write per-trial results")
    ev.add_argument("--seed", type=seed, default=0)
    ev.add_argument("--hand", choices=HANDS, default="right",
                    help="the simulated hand (default right)")
    ev.add_argument("--rank-pool", default="all", choices=("all", "other-objects", "none"),
                    help="the KB's executed trials the rank pool uses: all (default), only "
                         "the other objects' (leave-one-object-out), or none")
    ev.set_defaults(func=run_evaluate)

    rp = subparsers.add_parser(
        "replay", help="replay executed grasps or a demonstration trial on the hand",
        description="Replay the attempts of an execution result, or a demonstration trial "
                    "of a log (fingertips retargeted by inverse kinematics).")
    rp.add_argument("source", metavar="RESULT.json|LOG",
                    help="an execution result (graspkb execute --json) or a demonstration "
                         "log (CSV or Parquet)")
    rp.add_argument("--trial", help="trial id (logs)")
    rp.add_argument("--object", help="object to replay a result on (default: its own)")
    rp.add_argument("--record", metavar="OUT.gif|DIR", help=_RECORD_HELP)
    rp.add_argument("--gui", action="store_true", help="show the pybullet window")
    rp.set_defaults(func=run_replay)


# ----------------------------------------------------------------------------- execute


def _load_grasps(path: str) -> dict[str, Any]:
    from graspkb.synthesis.grasp_list import read_grasp_list

    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"grasp list not found: {path}")
    return read_grasp_list(p)


def _print_attempts(attempts: list, out: Any) -> None:
    print(f"{'rank':>4}  {'grasp':<6} {'approach':<12} {'part':<7} {'ok':<3} "
          f"{'lift m':>7} {'fingers':>7} {'wall s':>6}  reason", file=out)
    for a in attempts:
        n = sum(v > 0 for v in a.contacts.values())
        approach = (a.approach or "-") + (f"/{a.variant}" if a.variant else "")
        print(f"{a.rank:>4}  {a.grasp:<6} {approach:<12} {a.part or '-':<7} "
              f"{'yes' if a.success else 'no':<3} {a.lift_height:>7.3f} {n:>7d} "
              f"{a.wall_time:>6.2f}  {a.reason}", file=out)


@dataclass
class _Plan:
    """What ``execute`` runs: the object to simulate, the grasps and their frame."""

    obj: Any                  # what load_object builds the body from
    grasps: list
    world_T_object: Any       # (4, 4): the grasps' object frame in the world
    model: Any                # the decomposition aligning the grasps (None: the body's)
    stored: Any               # the decomposition the result keeps for replay
    task: str | None
    hand: str
    sha256: str | None = None         # the grasp list's
    cloud_sha256: str | None = None   # a cloud file simulated from `stored`: its hash,
    cloud_points: int | None = None   # its finite points
    scale: float | None = None        # and the factor its coordinates were read at


def run_execute(args: argparse.Namespace) -> int:
    from graspkb.synthesis.execution import Recorder, execute, load_object, result_json

    plan = _plan_from_list(args) if args.grasps else _plan_from_query(args)
    if not plan.grasps:
        print("graspkb: the grasp list holds no feasible grasp" if args.grasps else
              "graspkb: no feasible grasp for this object", file=sys.stderr)
        return EXIT_NO_RESULT
    load_object(plan.obj, seed=args.seed)  # fail early with a clear message for bad objects
    recorder = Recorder(args.record)
    attempts = execute(plan.grasps, plan.obj, world_T_object=plan.world_T_object,
                       model=plan.model, hand=plan.hand, attempts=args.attempts,
                       seed=args.seed, record=recorder, gui=args.gui)
    _print_attempts(attempts, sys.stdout)
    ok = any(a.success for a in attempts)
    print(f"{'success' if ok else 'no grasp lifted the object'} after {len(attempts)} "
          f"attempt(s)", file=sys.stdout)
    if args.record:
        print(f"wrote {recorder.summary()}")
    if args.json:
        doc = result_json(attempts, task=plan.task, obj=str(args.object),
                          grasps_file=args.grasps, hand=plan.hand,
                          world_T_object=plan.world_T_object, model=plan.stored,
                          seed=args.seed, grasps_sha256=plan.sha256,
                          object_sha256=plan.cloud_sha256, object_points=plan.cloud_points,
                          scale=plan.scale)
        Path(args.json).write_text(json.dumps(doc, indent=1))
        print(f"wrote {args.json}")
    # Attempts that ran are a result (they feed `graspkb feedback`), lifted or not; 1 is
    # kept for a grasp list with nothing to execute.
    return EXIT_OK


def _plan_from_list(args: argparse.Namespace) -> _Plan:
    """``--grasps``: the list's grasps, frame and stored decomposition. A cloud is built
    from the very superquadrics the grasps were computed on, so it must be that cloud (the
    list's file unchanged, or a cloud on its parts, read at the list's ``--scale``)."""
    import math

    from graspkb.learning.logs import file_sha256
    from graspkb.synthesis.execution import check_cloud_matches, model_from_grasp_list

    if args.kb is not None:
        raise UsageError("--kb applies to --task (the knowledge base queried here); with "
                         "--grasps the grasp list is already ranked")
    data = _load_grasps(args.grasps)
    grasps_name = Path(args.grasps).name
    scale = data.get("scale")
    if args.scale is not None:
        if scale is not None and not math.isclose(args.scale, scale, rel_tol=1e-9):
            raise UsageError(f"--scale {args.scale:g} differs from the scale {scale:g} "
                             f"{grasps_name} was queried at; leave --scale out (the list's "
                             "is used)")
        scale = args.scale
    elif scale is not None and scale != 1:
        log.info("reading %s at the scale %g %s was queried at", args.object, scale,
                 grasps_name)
    listed = data.get("hand")
    hand = args.hand or listed or "right"
    if args.hand and listed and args.hand != listed:
        log.warning("the grasps in %s were computed for the %s hand; the %s hand meets "
                    "them mirrored (query again with --hand %s)", args.grasps, listed,
                    args.hand, args.hand)
    stored = model_from_grasp_list(data, f'{args.grasps}: "object"')
    source = Path(args.object)
    obj: Any = args.object
    model = stored
    cloud: tuple[str | None, int | None, float | None] = (None, None, None)
    is_cloud = source.exists() and not source.is_dir() and not _is_physical(source)
    if is_cloud and stored is not None:
        n_points = _listed_points(data)
        digest = check_cloud_matches(source, stored, _listed_cloud(data, Path(args.grasps)),
                                     what=grasps_name, n_points=n_points,
                                     sha256=data.get("cloud_sha256"), scale=scale)
        obj, model = stored, None
        cloud = (digest, n_points, scale)
    elif args.scale is not None:
        raise UsageError("--scale applies to a point-cloud file; a mesh, a URDF or a "
                         "bundled object is simulated in metres" if not is_cloud else
                         f"--scale applies to a cloud checked against the list's parts, and "
                         f"{grasps_name} holds no superquadric; leave --scale out")
    sha256 = file_sha256(args.grasps)
    return _Plan(obj, data["grasps"], data["world_T_object"], model, stored,
                 data.get("task"), hand, sha256, *cloud)


def _listed_cloud(data: dict[str, Any], grasps_path: Path) -> str | None:
    """The cloud a grasp list names, as a path that exists (it may be relative to where
    the query ran, or to the list's folder), else None."""
    cloud = data.get("cloud")
    if not isinstance(cloud, str) or not cloud:
        return None
    for candidate in (Path(cloud), grasps_path.parent / cloud):
        if candidate.is_file():
            return str(candidate)
    return None


def _listed_points(data: dict[str, Any]) -> int | None:
    """How many points the list's query used (``cloud_points``; an older list: the sum of
    its parts' ``points``), or None when it does not say."""
    if data.get("cloud_points") is not None:
        return int(data["cloud_points"])
    from graspkb.synthesis.grasp_list import object_parts

    counts = [p.get("points") for p in object_parts(data.get("object"))]
    if not counts or any(n is None for n in counts):
        return None
    return sum(counts)


def _is_physical(path: Path) -> bool:
    """True for a URDF or a triangle mesh (simulated as is), False for a point cloud."""
    from graspkb.synthesis.execution import _MESH_SUFFIXES, _has_faces

    suffix = path.suffix.lower()
    return suffix == ".urdf" or (suffix in _MESH_SUFFIXES and _has_faces(path))


def _plan_from_query(args: argparse.Namespace) -> _Plan:
    """No grasp list: a cloud (the virtual sensor's view of a mesh or bundled object),
    decomposed and queried; the ``--attempts`` best (5 by default) are kept."""
    import numpy as np

    from graspkb.decomposition import decompose, load_cloud
    from graspkb.kb import KnowledgeBase
    from graspkb.synthesis.grasp_list import query_points, synthesize

    source = Path(args.object)
    raised = 0.0  # m the simulation lifts a mesh onto the table
    if source.exists() and not _is_physical(source):
        points, _ = load_cloud(source, scale=args.scale)
        obj: Any = None
    else:
        if args.scale is not None:
            raise UsageError("--scale applies to a point-cloud file; a mesh or a bundled "
                             "object is rendered in metres")
        obj, points, raised = _rendered_object(args, source)
    model = decompose(query_points(points), random_state=args.seed)
    with KnowledgeBase.open(args.kb) as kb:
        grasps = synthesize(model, kb, task=args.task, hand=args.hand or "right",
                            top_k=args.attempts or 5, random_state=args.seed)
    world_T_object = np.array(model.input_T_object, dtype=float)
    world_T_object[2, 3] -= raised  # execute raises the frame with the body
    cloud: tuple[str | None, int | None, float | None] = (None, None, None)
    if obj is None:  # a cloud file, simulated from its decomposition
        from graspkb.learning.logs import file_sha256

        cloud = (file_sha256(source), len(model.points), args.scale)
    return _Plan(model if obj is None else obj, grasps, world_T_object, model, model,
                 args.task, args.hand or "right", None, *cloud)


def _rendered_object(args: argparse.Namespace, source: Path) -> tuple[Any, Any, float]:
    """A mesh or bundled object to simulate, the partial cloud (n, 3) the virtual sensor
    sees of it (world frame, m) and how far (m) the simulation raises the mesh onto the
    table (the view is of it there)."""
    import numpy as np

    from graspkb import datasets
    from graspkb.synthesis.execution import load_object

    if source.exists():
        if source.suffix.lower() == ".urdf":
            raise UsageError(f"{source}: a URDF needs --grasps (a grasp list queried on a "
                             "cloud of it); without --grasps the object is a point cloud, "
                             "a triangle mesh or a bundled object")
        import trimesh

        body = load_object(source, seed=args.seed)  # V-HACD, raised onto the table
        placed = np.eye(4)
        placed[2, 3] = body.raised
        points, _ = datasets.render_cloud(trimesh.load(source, force="mesh"),
                                          world_T_object=placed, seed=args.seed)
        return body, points, body.raised
    if args.object not in tuple(datasets.OBJECTS):
        if any(sep in args.object for sep in "/\\") or source.suffix:
            raise FileNotFoundError(f"object file not found: {args.object}")
        raise ValueError(f"unknown object {args.object!r}: without --grasps the object is a "
                         "point cloud, a triangle mesh or a bundled object "
                         f"({', '.join(datasets.OBJECTS)})")
    obj = datasets.make_object(args.object, seed=args.seed)
    points, _ = datasets.render_cloud(obj, seed=args.seed)
    return obj, points, 0.0


# ----------------------------------------------------------------------------- evaluate


def run_evaluate(args: argparse.Namespace) -> int:
    from graspkb.synthesis.evaluation import evaluate, format_report

    objects = "all" if args.objects == "all" else [s.strip() for s in args.objects.split(",")
                                                   if s.strip()]
    if not objects:
        raise UsageError(f"--objects {args.objects!r} names no object: give 'all' or "
                         "comma-separated names (graspkb datasets objects lists them)")
    report = evaluate(objects, instances=args.instances, kb=args.kb, task=args.task,
                      seed=args.seed, hand=args.hand, rank_pool=args.rank_pool)
    print(format_report(report))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1))
        print(f"wrote {args.json}")
    return EXIT_OK


# ----------------------------------------------------------------------------- replay


def run_replay(args: argparse.Namespace) -> int:
    from graspkb.synthesis.execution import Recorder
    from graspkb.synthesis.replay import replay_log, replay_result

    path = Path(args.source)
    if not path.exists():
        raise FileNotFoundError(f"not found: {args.source}")
    if path.suffix.lower() == ".json":
        if args.trial:
            raise UsageError("--trial applies to demonstration logs, not to a result JSON")
        recorder = Recorder(args.record)
        attempts = replay_result(path, obj=args.object, record=recorder, gui=args.gui)
        _print_attempts(attempts, sys.stdout)
    else:
        from graspkb.learning.logs import LOG_SUFFIXES

        if path.suffix.lower() not in LOG_SUFFIXES:
            raise ValueError(f"{path} is neither an execution result (.json, from `graspkb "
                             "execute --json`) nor a demonstration log (.csv or .parquet)")
        if not args.trial:
            raise UsageError("replaying a demonstration log needs --trial ID")
        recorder = Recorder(args.record, every=1)
        summary = replay_log(path, args.trial, record=recorder, gui=args.gui)
        print(f"trial {args.trial}: {summary['frames']} frames, fingertip error "
              f"mean {summary['mean_error'] * 1000:.1f} mm, max "
              f"{summary['max_error'] * 1000:.1f} mm")
    if args.record:
        print(f"wrote {recorder.summary()}")
    return EXIT_OK
