"""``graspkb query`` (a ranked grasp list for a cloud) and ``graspkb feedback`` (rank pool)."""

from __future__ import annotations

import argparse
import sys

from graspkb.kb.vocabulary import HANDS, TASKS
from graspkb.synthesis.commands import positive_float, seed
from graspkb.synthesis.errors import EXIT_NO_RESULT, EXIT_OK


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add this group's subcommands to ``subparsers`` (the contract of :mod:`synthesis.cli`).

    One argparse declaration per option: the length is the options', each a few lines with
    its help text.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``add_subparsers`` of the ``graspkb`` parser returned.
    """
    p = subparsers.add_parser(
        "query", help="ranked grasp list (grasp type, part, top/side hand poses) for a cloud",
        description="Decompose an object cloud, infer graspable parts and grasp types from "
                    "the knowledge base, and print the ranked feasible grasps (core "
                    "Algorithm 4). Exit 1 when every candidate is infeasible.")
    p.add_argument("cloud", help="object point cloud (PLY, PCD, XYZ/CSV, NPY or a mesh), "
                                 "world frame, z up, table at z = 0")
    p.add_argument("--task", choices=TASKS, help="task context (default: none)")
    p.add_argument("--kb", help="knowledge base (default: the bundled one)")
    p.add_argument("--hand", choices=HANDS, default="right")
    p.add_argument("--top", type=int, default=10, metavar="K",
                   help="show / keep the K best grasps (default 10; 0 = all)")
    p.add_argument("--method", choices=("major-axis", "gmm"), default="major-axis",
                   help="segmentation method")
    p.add_argument("--json", metavar="OUT.json", help="write the grasp list as JSON")
    p.add_argument("--frame", metavar="FRAME.json",
                   help="the frame file of graspkb clean --level --transform: the JSON then "
                        "also holds each grasp in the sensor's frame (input_T_grasp)")
    p.add_argument("--plot", metavar="OUT.png",
                   help="draw the parts (most probable graspable part in red) and grasp frames")
    p.add_argument("--export", metavar="OUT.glb",
                   help="write a GLB scene: cloud, superquadrics, a hand marker per grasp")
    p.add_argument("--explain", action="store_true",
                   help="also list the discarded candidates with their reasons")
    p.add_argument("--scale", type=positive_float, default=None,
                   help="multiply coordinates by S first (0.001 for millimetres)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the decomposition")
    p.set_defaults(func=run_query)

    f = subparsers.add_parser(
        "feedback", help="add executed-grasp outcomes to the knowledge base's rank pool",
        description="Read an execution result (graspkb execute --json) and add each "
                    "attempt's success or failure to the rank pool of a writable KB "
                    "(core Section 5.2.1); later queries re-weight by it.")
    f.add_argument("result", help="execution-result JSON")
    f.add_argument("--kb", required=True, help="writable knowledge base to update")
    f.add_argument("--force", action="store_true",
                   help="count a result file again although the KB already holds it")
    f.set_defaults(func=run_feedback)


def _open_kb(path: str | None):
    from graspkb.kb import KnowledgeBase

    # `--kb default` (or none) is the bundled KB; a missing file gets open()'s own line
    return KnowledgeBase.open(path, readonly=True)


def run_query(args: argparse.Namespace) -> int:
    """Print (or write as JSON) the ranked grasp list for a cloud.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb query``.

    Returns
    -------
    int
        The exit status: ``EXIT_OK``, or ``EXIT_NO_RESULT`` (1) when no grasp is
        feasible.

    Raises
    ------
    ValueError
        ``--top`` below 0, ``--frame`` without ``--json``, or a bad input file.
    """
    import numpy as np

    from graspkb.decomposition import load_cloud
    from graspkb.synthesis.formats.grasp_list import write_grasp_list
    from graspkb.synthesis.planning.query import synthesize_query

    if args.top < 0:
        raise ValueError(f"--top must be >= 0, got {args.top}")
    input_T_world = None
    if args.frame is not None:
        from graspkb.synthesis.formats.frame import load_frame

        if not args.json:
            raise ValueError("--frame adds sensor-frame poses to the --json output; add --json")
        input_T_world = np.linalg.inv(load_frame(args.frame))
    points, _colors = load_cloud(args.cloud, scale=args.scale)
    with _open_kb(args.kb) as kb:
        q = synthesize_query(points, kb, task=args.task, hand=args.hand,
                             top_k=args.top or None, method=args.method,
                             random_state=args.seed)
    m = q.model
    out = sys.stdout
    parts = ", ".join(f"{p.region}={p.primitive if p.fitted else 'unfitted'}"
                      for p in m.parts)
    post = ", ".join(f"{r} {v:.2f}" for r, v in q.part_posterior.items())
    print(f"object: {len(m.points)} points, {'standing' if m.vertical else 'lying'}; "
          f"parts {parts}", file=out)
    print(f"graspable part: {post}" + (f"; identified as {q.identity}" if q.identity else ""),
          file=out)
    T = np.asarray(m.input_T_object, dtype=np.float64)
    if q.candidates:
        print(f"{'rank':>4} {'score':>9}  {'grasp':<28} {'part':<7} {'primitive':<14} "
              f"{'approach':<12} {'wrist x, y, z (world, m)':>24}", file=out)
        for c in q.candidates:
            xyz = T[:3, :3] @ c.object_T_grasp[:3, 3] + T[:3, 3]
            approach = c.approach + (f"/{c.variant}" if c.variant else "")
            name = f"{c.grasp} {c.grasp_name}"
            print(f"{c.rank:>4} {c.score:>9.3e}  {name:<28} {c.part:<7} {c.primitive:<14} "
                  f"{approach:<12} {xyz[0]:>7.3f} {xyz[1]:>7.3f} {xyz[2]:>7.3f}", file=out)
    if args.explain:
        _print_discarded(q.discarded, out)
    if args.json:
        write_grasp_list(args.json, q, cloud=str(args.cloud), explain=args.explain,
                         input_T_world=input_T_world, scale=args.scale)
        print(f"wrote {args.json}", file=out)
    if args.plot:
        from graspkb.synthesis.plotting import plot_query

        plot_query(q, args.plot)
        print(f"wrote {args.plot}", file=out)
    if args.export:
        from graspkb.synthesis.plotting import export_query

        export_query(q, args.export)
        print(f"wrote {args.export}", file=out)
    if not q.candidates:
        print(f"graspkb: no feasible grasp: {q.why_empty}", file=sys.stderr)
        return EXIT_NO_RESULT
    return EXIT_OK


def _print_discarded(discarded, out) -> None:
    import re

    groups: dict[tuple[str, str], list[str]] = {}
    for c in discarded:
        where = f"{c.part} {c.approach}" + (f"/{c.variant}" if c.variant else "")
        reason = re.sub(r"\bg\d+ \([^)]*\) ", "", c.reason or "")  # one line per rule
        groups.setdefault((where, reason), []).append(c.grasp)
    print(f"discarded: {len(discarded)} candidates", file=out)
    for (where, reason), grasps in groups.items():
        shown = ", ".join(grasps[:8]) + (f" … (+{len(grasps) - 8})" if len(grasps) > 8 else "")
        print(f"  {where:<18} {reason}: {shown}", file=out)


def run_feedback(args: argparse.Namespace) -> int:
    """Add executed-grasp outcomes to the knowledge base's rank pool.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb feedback``.

    Returns
    -------
    int
        The exit status: 0 (success).
    """
    from graspkb.kb import KnowledgeBase
    from graspkb.synthesis.formats.result import read_result
    from graspkb.synthesis.ranking import record_feedback

    data = read_result(args.result)  # any malformed or too deep result: one line
    # write=True: `--kb default` (the bundled KB) and an unwritable file are refused here
    with KnowledgeBase.open(args.kb, write=True) as kb:
        with kb.transaction():  # BEGIN IMMEDIATE: the provenance check holds the lock
            counts = record_feedback(kb, data, force=args.force)
    print(f"rank pool of {args.kb}: +{counts['successes']} successes, "
          f"+{counts['failures']} failures")
    return EXIT_OK
