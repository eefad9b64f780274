"""``graspkb execute``, ``graspkb evaluate``, ``graspkb replay``: the simulated hand (issue 7).

pybullet, trimesh and the knowledge base are imported inside the ``run_*`` functions so that
``graspkb --help`` stays fast.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any

from kb.vocabulary import HANDS
from synthesis.cli import EXIT_NO_RESULT, EXIT_OK
from synthesis.commands import positive_float, seed

__all__ = ["register", "run_evaluate", "run_execute", "run_replay"]

log = logging.getLogger(__name__)


def register(subparsers: Any) -> None:
    ex = subparsers.add_parser(
        "execute", help="execute ranked grasps with the simulated hand (pybullet)",
        description="Execute a grasp list on an object in pybullet: approach, close with "
                    "tactile feedback, lift 0.10 m, hold 2 s; the ranked grasps are tried "
                    "in order until one lifts the object. Exit status 0 when the attempts "
                    "ran (lifted or not: the result feeds `graspkb feedback`), 1 when there "
                    "is no grasp to execute, 2 for bad input.")
    ex.add_argument("object", metavar="CLOUD_OR_OBJECT",
                    help="a point cloud (built from its superquadrics), a mesh, a URDF, or "
                         "a bundled object name (datasets.OBJECTS)")
    src = ex.add_mutually_exclusive_group()
    src.add_argument("--grasps", metavar="GRASPS.json",
                     help="grasp list written by `graspkb query --json`")
    src.add_argument("--task", help="no grasp list: render/decompose the object and query "
                                    "the knowledge base for this task")
    ex.add_argument("--kb", help="knowledge base for --task (default: the bundled one)")
    ex.add_argument("--attempts", type=int, default=None, metavar="K",
                    help="try at most K grasps (default: all)")
    ex.add_argument("--hand", choices=HANDS, default=None,
                    help="hand (default: the grasp list's, else right)")
    ex.add_argument("--gui", action="store_true", help="show the pybullet window")
    ex.add_argument("--record", metavar="OUT.gif",
                    help="write the attempts as a GIF (or PNG frames for another suffix)")
    ex.add_argument("--json", metavar="RESULT.json", help="write the execution result")
    ex.add_argument("--scale", type=positive_float, default=None,
                    help="multiply a cloud's coordinates by S first (0.001 for millimetres; "
                         "without --grasps)")
    ex.add_argument("--seed", type=seed, default=0, help="seed (object instance, noise)")
    ex.set_defaults(func=run_execute)

    ev = subparsers.add_parser(
        "evaluate", help="query-then-execute success rates on the bundled objects",
        description="For each bundled object (seeded instances and poses, partial clouds "
                    "from the virtual sensor): query, execute, and report success@1, "
                    "success within the top 5 and mean attempts, with two baselines "
                    "(a random feasible grasp; a side power grasp at the centroid).")
    ev.add_argument("--objects", default="all", help="'all' or comma-separated names")
    ev.add_argument("--instances", type=int, default=3, metavar="N",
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
    rp.add_argument("--record", metavar="OUT.gif", help="write a GIF (or PNG frames)")
    rp.add_argument("--gui", action="store_true", help="show the pybullet window")
    rp.set_defaults(func=run_replay)


# ----------------------------------------------------------------------------- execute


def _load_grasps(path: str) -> dict[str, Any]:
    from synthesis.grasp_list import read_grasp_list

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


def run_execute(args: argparse.Namespace) -> int:
    from synthesis.execution import execute, load_object, model_from_grasp_list, result_json

    if args.attempts is not None and args.attempts < 1:
        raise ValueError(f"--attempts must be >= 1, got {args.attempts}")
    task = args.task
    model = None
    world_T_object = None
    hand = args.hand
    if args.grasps:
        if args.scale is not None:
            raise ValueError("--scale applies to a cloud queried here; with --grasps the "
                             "grasp list holds the object it was computed on")
        data = _load_grasps(args.grasps)
        grasps = data["grasps"]
        world_T_object = data["world_T_object"]
        task = data.get("task")
        listed = data.get("hand")
        if hand and listed and hand != listed:
            log.warning("the grasps in %s were computed for the %s hand; the %s hand meets "
                        "them mirrored (query again with --hand %s)", args.grasps, listed,
                        hand, hand)
        hand = hand or listed or "right"
        stored = model_from_grasp_list(data)
        source = Path(args.object)
        is_cloud = source.exists() and not _is_physical(source)
        # a cloud is built from the very superquadrics the grasps were computed on
        obj: Any = stored if (is_cloud and stored is not None) else args.object
        if stored is not None and not is_cloud:
            model = stored
        if not grasps:
            print("graspkb: the grasp list holds no feasible grasp", file=sys.stderr)
            return EXIT_NO_RESULT
    else:
        obj, model, grasps = _query(args)
        hand = hand or "right"
        if not grasps:
            print("graspkb: no feasible grasp for this object", file=sys.stderr)
            return EXIT_NO_RESULT
        world_T_object = model.input_T_object
    load_object(obj, seed=args.seed)  # fail early with a clear message for bad objects
    attempts = execute(grasps, obj, world_T_object=world_T_object, model=model, hand=hand,
                       attempts=args.attempts, seed=args.seed, record=args.record,
                       gui=args.gui)
    _print_attempts(attempts, sys.stdout)
    ok = any(a.success for a in attempts)
    print(f"{'success' if ok else 'no grasp lifted the object'} after {len(attempts)} "
          f"attempt(s)", file=sys.stdout)
    if args.record:
        print(f"wrote {args.record}")
    if args.json:
        doc = result_json(attempts, task=task, obj=str(args.object), grasps_file=args.grasps,
                          hand=hand)
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(doc, indent=1))
        print(f"wrote {args.json}")
    # Attempts that ran are a result (they feed `graspkb feedback`), lifted or not; 1 is
    # kept for a grasp list with nothing to execute.
    return EXIT_OK


def _is_physical(path: Path) -> bool:
    """True for a URDF or a triangle mesh (simulated as is), False for a point cloud."""
    from synthesis.execution import _MESH_SUFFIXES, _has_faces

    suffix = path.suffix.lower()
    return suffix == ".urdf" or (suffix in _MESH_SUFFIXES and _has_faces(path))


def _query(args: argparse.Namespace) -> tuple[Any, Any, list]:
    """No grasp list: a cloud (rendered for a bundled object), decomposed and queried."""
    from decomposition import decompose, load_cloud
    from kb import KnowledgeBase
    from synthesis.grasp_list import query_points, synthesize

    source = Path(args.object)
    if source.exists() and not _is_physical(source):
        points, _ = load_cloud(source, scale=args.scale)
        points = query_points(points)
        obj: Any = None
    else:
        import datasets

        if source.exists() or args.object not in tuple(datasets.OBJECTS):
            raise ValueError(f"without --grasps the object must be a point cloud or a bundled "
                             f"object ({', '.join(datasets.OBJECTS)}), got {args.object!r}")
        if args.scale is not None:
            raise ValueError("--scale applies to a point-cloud file; a bundled object is "
                             "rendered in metres")
        obj = datasets.make_object(args.object, seed=args.seed)
        points, _ = datasets.render_cloud(obj, seed=args.seed)
    model = decompose(points, random_state=args.seed)
    with KnowledgeBase.open(args.kb) as kb:
        grasps = synthesize(model, kb, task=args.task, hand=args.hand or "right",
                            top_k=args.attempts or 5, random_state=args.seed)
    return (model if obj is None else obj), model, grasps


# ----------------------------------------------------------------------------- evaluate


def run_evaluate(args: argparse.Namespace) -> int:
    from synthesis.evaluation import evaluate, format_report

    objects = "all" if args.objects == "all" else [s.strip() for s in args.objects.split(",")
                                                   if s.strip()]
    if args.instances < 1:
        raise ValueError(f"--instances must be >= 1, got {args.instances}")
    report = evaluate(objects, instances=args.instances, kb=args.kb, task=args.task,
                      seed=args.seed, hand=args.hand, rank_pool=args.rank_pool)
    print(format_report(report))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(report, indent=1))
        print(f"wrote {args.json}")
    return EXIT_OK


# ----------------------------------------------------------------------------- replay


def run_replay(args: argparse.Namespace) -> int:
    from synthesis.replay import replay_log, replay_result

    path = Path(args.source)
    if not path.exists():
        raise FileNotFoundError(f"not found: {args.source}")
    if path.suffix.lower() == ".json":
        if args.trial:
            raise ValueError("--trial applies to demonstration logs, not to a result JSON")
        attempts = replay_result(path, obj=args.object, record=args.record, gui=args.gui)
        _print_attempts(attempts, sys.stdout)
    else:
        from learning.logs import LOG_SUFFIXES

        if path.suffix.lower() not in LOG_SUFFIXES:
            raise ValueError(f"{path} is neither an execution result (.json, from `graspkb "
                             "execute --json`) nor a demonstration log (.csv or .parquet)")
        if not args.trial:
            raise ValueError("replaying a demonstration log needs --trial ID")
        summary = replay_log(path, args.trial, record=args.record, gui=args.gui)
        print(f"trial {args.trial}: {summary['frames']} frames, fingertip error "
              f"mean {summary['mean_error'] * 1000:.1f} mm, max "
              f"{summary['max_error'] * 1000:.1f} mm")
    if args.record:
        print(f"wrote {args.record}")
    return EXIT_OK
