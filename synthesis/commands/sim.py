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

from graspkb.kb.vocabulary import HANDS
from graspkb.synthesis.commands import positive_float, positive_int, seed
from graspkb.synthesis.errors import EXIT_NO_RESULT, EXIT_OK, UsageError

__all__ = ["register", "run_evaluate", "run_execute", "run_replay"]

log = logging.getLogger(__name__)

_RECORD_HELP = ("write the attempts as a GIF (OUT.gif), as PNG frames in a folder (DIR: "
                "DIR/frame_0000.png, ...) or beside OUT.png (OUT_0000.png, ...)")


def register(subparsers: Any) -> None:
    """Add this group's subcommands to ``subparsers`` (the contract of :mod:`synthesis.cli`).

    One argparse declaration per option: the length is the options', each a few lines with
    its help text.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``add_subparsers`` of the ``graspkb`` parser returned.
    """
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
    rp.add_argument("--allow-outside", action="store_true",
                    help="follow the files a result names (its object, its grasp list) "
                         "even outside the result's folder (by default only files in that "
                         "folder are read)")
    rp.set_defaults(func=run_replay)


def write_json(path: str | Path, doc: Any) -> None:
    """Write ``doc`` as JSON, whole or not at all (the old file stays on any error).

    Parameters
    ----------
    path : str or Path
        The JSON file to write.
    doc : object
        A JSON-serialisable document (an execution result).

    Raises
    ------
    OSError
        ``path`` cannot be written.
    """
    from graspkb.kb.files import atomic_write

    with atomic_write(path, "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=1)


# ----------------------------------------------------------------------------- execute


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
    """Execute ranked grasps with the simulated hand (pybullet) and report the attempts.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb execute``.

    Returns
    -------
    int
        The exit status: ``EXIT_OK``, or ``EXIT_NO_RESULT`` (1) when the plan holds no
        feasible grasp.

    Raises
    ------
    ValueError
        A bad option, grasp list or object.
    """
    from graspkb.synthesis.execution import Recorder, execute, load_object, result_json

    plan = _plan(args)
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
        from graspkb.synthesis.formats.documents import document_name

        # the files it names, from its own folder (where replay looks for them)
        doc = result_json(attempts, task=plan.task,
                          obj=document_name(args.object, args.json),
                          grasps_file=(None if args.grasps is None else
                                       document_name(args.grasps, args.json)),
                          hand=plan.hand,
                          world_T_object=plan.world_T_object, model=plan.stored,
                          seed=args.seed, grasps_sha256=plan.sha256,
                          object_sha256=plan.cloud_sha256, object_points=plan.cloud_points,
                          scale=plan.scale)
        write_json(args.json, doc)
        print(f"wrote {args.json}")
    # Attempts that ran are a result (they feed `graspkb feedback`), lifted or not; 1 is
    # kept for a grasp list with nothing to execute.
    return EXIT_OK


def _plan(args: argparse.Namespace) -> Any:
    """The :class:`synthesis.plans.ExecutionPlan` the options ask for."""
    from graspkb.synthesis.plans import plan_from_list, plan_from_query

    if args.grasps is None:
        return plan_from_query(args.object, kb=args.kb, task=args.task, hand=args.hand,
                               attempts=args.attempts, scale=args.scale, seed=args.seed)
    if args.kb is not None:
        raise UsageError("--kb applies to --task (the knowledge base queried here); with "
                         "--grasps the grasp list is already ranked")
    return plan_from_list(args.grasps, args.object, hand=args.hand, scale=args.scale)


# ----------------------------------------------------------------------------- evaluate


def run_evaluate(args: argparse.Namespace) -> int:
    """Query then execute on the bundled objects and print the success rates.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb evaluate``.

    Returns
    -------
    int
        The exit status: 0 (success).

    Raises
    ------
    ValueError
        ``--objects`` names no object (``UsageError``).
    """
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
        write_json(args.json, report)
        print(f"wrote {args.json}")
    return EXIT_OK


# ----------------------------------------------------------------------------- replay


def run_replay(args: argparse.Namespace) -> int:
    """Replay executed grasps (a result JSON) or a demonstration trial on the hand.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb replay``.

    Returns
    -------
    int
        The exit status: 0 (success).

    Raises
    ------
    ValueError
        ``--allow-outside`` or ``--trial`` given for the wrong source, a log without
        ``--trial``, or a source that is neither a result nor a log
        (``FileNotFoundError`` if missing).
    """
    from graspkb.synthesis.execution import Recorder
    from graspkb.synthesis.replay import replay_log, replay_result

    path = Path(args.source)
    if not path.exists():
        raise FileNotFoundError(f"not found: {args.source}")
    if path.suffix.lower() != ".json" and args.allow_outside:
        raise UsageError("--allow-outside applies to an execution result (the files it "
                         "names), not to a demonstration log")
    if path.suffix.lower() == ".json":
        if args.trial:
            raise UsageError("--trial applies to demonstration logs, not to a result JSON")
        recorder = Recorder(args.record)
        attempts = replay_result(path, obj=args.object, record=recorder, gui=args.gui,
                                 allow_outside=args.allow_outside)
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
