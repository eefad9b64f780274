"""``graspkb datasets …``: bundled objects, meshes, simulated clouds and demonstrations."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from graspkb.kb import constants as C
from graspkb.kb.vocabulary import HANDS
from graspkb.synthesis.commands import count, positive_float, positive_int, seed


def _resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT such as 320x240, got {text!r}") from None
    return w, h


def _names(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add this group's subcommands to ``subparsers`` (the contract of :mod:`synthesis.cli`).

    One argparse declaration per option: the length is the options', each a few lines with
    its help text.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``add_subparsers`` of the ``graspkb`` parser returned.
    """
    parser = subparsers.add_parser(
        "datasets", help="everyday objects, simulated clouds and demonstrations, default KB",
        description="Bundled everyday objects with ground-truth parts, a virtual Kinect, "
                    "simulated human grasp demonstrations and the default knowledge base.")
    sub = parser.add_subparsers(dest="datasets_command", metavar="COMMAND")
    parser.set_defaults(func=lambda args: (parser.print_help(), 2)[1])

    objects = sub.add_parser("objects", help="list the objects: sizes, parts, mass",
                             description="List the bundled object kinds with their extents "
                                         "(x, y, z), mass, the major axis of Eq. 2 and the "
                                         "parts with their Eq. 6 regions.")
    objects.add_argument("--json", action="store_true", help="print JSON instead of a table")
    objects.set_defaults(func=run_objects)

    mesh = sub.add_parser("mesh", help="write an object as OBJ or URDF",
                          description="Write an object's mesh (.obj, table at z = 0) or a "
                                      "pybullet URDF with its mesh files beside it (.urdf).")
    mesh.add_argument("name", metavar="NAME",
                      help="object kind (see `graspkb datasets objects`)")
    mesh.add_argument("-o", "--output", required=True, metavar="OUT", help="OUT.obj or OUT.urdf")
    mesh.add_argument("--seed", type=seed, default=None,
                      help="draw a varied instance (default: the nominal one)")
    mesh.add_argument("--scale", type=positive_float, default=1.0,
                      help="uniform scale (1 = real size)")
    mesh.add_argument("--overwrite", action="store_true", help="replace an existing file")
    mesh.set_defaults(func=run_mesh)

    cloud = sub.add_parser("cloud", help="render a simulated depth-camera cloud of an object",
                           description="Render the object standing on the table as a depth "
                                       "camera 0.6 m in front and 0.4 m above sees it; write "
                                       "PLY or PCD (world frame, table top z = 0).")
    cloud.add_argument("name", metavar="NAME", help="object kind")
    cloud.add_argument("-o", "--output", required=True, metavar="OUT", help="OUT.ply or OUT.pcd")
    cloud.add_argument("--view", choices=("partial", "full"), default="partial")
    cloud.add_argument("--noise", choices=("none", "kinect"), default="kinect")
    cloud.add_argument("--table", action="store_true", help="keep the table points")
    cloud.add_argument("--frame", choices=("world", "camera"), default="world",
                       help="write the points in the world frame (default) or, as a real "
                            "depth sensor does, in the camera's optical frame (z forward, "
                            "x right, y down; graspkb clean --level brings them back)")
    cloud.add_argument("--seed", type=seed, default=None,
                       help="varied object instance S and noise seed S (default: nominal, 0)")
    cloud.add_argument("--resolution", type=_resolution, default=(320, 240),
                       metavar="WxH", help="image size framing the object (default 320x240)")
    cloud.add_argument("--overwrite", action="store_true", help="replace an existing file")
    cloud.set_defaults(func=run_cloud)

    demos = sub.add_parser("demos", help="simulate human grasp demonstrations",
                           description="Draw a demonstration set: logs/, questionnaire.csv, "
                                       "models/, trials.csv and ground_truth.json.")
    demos.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    demos.add_argument("--subjects", type=int, default=10)
    demos.add_argument("--trials", type=int, default=None,
                       help="sessions per subject (default 1: the paper's 510 + task trials)")
    demos.add_argument("--seed", type=seed, default=0)
    demos.add_argument("--objects", type=_names, default=None, metavar="A,B,…",
                       help="everyday objects of the task study (default all)")
    demos.add_argument("--format", choices=("parquet", "csv"), default="parquet")
    demos.add_argument("--overwrite", action="store_true",
                       help="replace an existing demonstration set that graspkb wrote "
                            "(a folder holding anything else is refused)")
    demos.set_defaults(func=run_demos)

    build = sub.add_parser("build-default-kb", help="rebuild the bundled default KB",
                           description="Generate the default demonstrations (seeded) and "
                                       "learn the default knowledge base from them.")
    build.add_argument("-o", "--output", default=None, metavar="PATH",
                       help="output .sqlite (default: the bundled "
                            "datasets/data/default_kb.sqlite)")
    build.add_argument("--seed", type=seed, default=0)
    build.add_argument("--samples", action="store_true",
                       help="also rewrite the bundled sample clouds and sample logs")
    build.add_argument("--overwrite", action="store_true", help="replace an existing -o file")
    build.add_argument("--practice-instances", type=count, default=None, metavar="N",
                       help="practice instances per object for the rank pool (default "
                            f"{C.PRACTICE_INSTANCES}; 0 = no practice, a minute faster per "
                            "instance)")
    build.set_defaults(func=run_build_default_kb)

    prac = sub.add_parser(
        "practice", help="practise grasps in simulation to fill a KB's rank pool",
        description="For each bundled object, seeded practice instances (never those of "
                    "`graspkb evaluate`) are queried and their best candidates executed in "
                    "pybullet; every attempt is stored in the KB's rank pool (core Section "
                    "5.2.1), replacing earlier practice.")
    prac.add_argument("--kb", required=True, help="a writable knowledge base")
    prac.add_argument("--objects", default="all", help="'all' or comma-separated names")
    prac.add_argument("--instances", type=positive_int, default=C.PRACTICE_INSTANCES,
                      metavar="N",
                      help=f"practice instances per object (default {C.PRACTICE_INSTANCES})")
    prac.add_argument("--top", type=positive_int, default=C.PRACTICE_TOP_K, metavar="K",
                      help=f"candidates executed per instance (default {C.PRACTICE_TOP_K})")
    prac.add_argument("--seed", type=seed, default=1, help="master seed (not 0, evaluate's)")
    prac.add_argument("--task", default="pick_lift",
                      help="task of the queries and of the stored trials")
    prac.add_argument("--hand", choices=HANDS, default="right",
                      help="the hand that practises (its trials count fully for its own "
                           "queries, half for the other hand's)")
    prac.add_argument("--workers", type=positive_int, default=2,
                      help="processes (default 2)")
    prac.add_argument("--keep", action="store_true",
                      help="add to earlier practice trials (e.g. the other hand's) instead "
                           "of replacing them")
    prac.set_defaults(func=run_practice)


def _refuse_existing(path: Path, overwrite: bool) -> None:
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass --overwrite to replace it")


def run_objects(args: argparse.Namespace) -> int:
    """List the bundled objects: extents (cm; m with ``--json``), mass (kg), axis, parts.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb datasets objects``.

    Returns
    -------
    int
        The exit status: 0 (success).
    """
    from graspkb.datasets.objects import OBJECTS, make_object

    rows = [make_object(name).summary() for name in OBJECTS]
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    print(f"{'object':<13} {'x × y × z (cm)':<20} {'mass kg':>7}  {'axis':<4} "
          "parts (region)")
    for r in rows:
        ext = " × ".join(f"{100 * e:.1f}" for e in r["extents"])
        parts = ", ".join(f"{p} ({reg})" for p, reg in r["parts"].items())
        print(f"{r['name']:<13} {ext:<20} {r['mass']:>7.3f}  {r['major_axis']:<4} {parts}")
    return 0


def run_mesh(args: argparse.Namespace) -> int:
    """Write one bundled object as an OBJ mesh or a URDF.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb datasets mesh``.

    Returns
    -------
    int
        The exit status: 0 (success).

    Raises
    ------
    ValueError
        The output does not end in .obj or .urdf.
    """
    from graspkb.datasets.objects import make_object

    out = Path(args.output)
    suffix = out.suffix.lower()
    if suffix not in (".obj", ".urdf"):
        raise ValueError(f"output must end in .obj or .urdf, got {out.name!r}")
    _refuse_existing(out, args.overwrite)
    obj = make_object(args.name, seed=args.seed, scale=args.scale)
    if suffix == ".urdf":
        obj.to_urdf(out)
    else:
        obj.to_obj(out)
    ext = " × ".join(f"{e:.3f}" for e in obj.extents)
    print(f"wrote {out} ({obj.name}, {ext} m, {obj.mass:.3f} kg, {len(obj.parts)} parts, "
          f"{len(obj.convex_pieces)} convex pieces)")
    return 0


def run_cloud(args: argparse.Namespace) -> int:
    """Render a simulated depth-camera cloud of a bundled object and write it.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb datasets cloud``.

    Returns
    -------
    int
        The exit status: 0, or 1 when the camera sees nothing of the object.

    Raises
    ------
    ValueError
        The output does not end in .ply or .pcd, or ``--frame camera`` without ``--view
        partial``.
    """
    from graspkb.datasets.objects import make_object
    from graspkb.datasets.sensor import render
    from graspkb.decomposition import save_cloud

    out = Path(args.output)
    if out.suffix.lower() not in (".ply", ".pcd"):
        raise ValueError(f"output must end in .ply or .pcd, got {out.name!r}")
    _refuse_existing(out, args.overwrite)
    if args.frame == "camera" and args.view != "partial":
        raise ValueError("--frame camera needs --view partial (a full view merges eight "
                         "cameras)")
    obj = make_object(args.name, seed=args.seed)
    cloud = render(obj, view=args.view, noise=args.noise, table=args.table,
                   resolution=args.resolution, seed=0 if args.seed is None else args.seed)
    points, colors = cloud.points, cloud.colors
    if len(points) == 0:
        print(f"graspkb: the camera sees nothing of the {obj.name}")
        return 1
    if args.frame == "camera":
        world_T_camera = cloud.cameras[0].world_T_camera
        points = (points - world_T_camera[:3, 3]) @ world_T_camera[:3, :3]
    out.parent.mkdir(parents=True, exist_ok=True)
    save_cloud(out, points, colors)
    noise = "Kinect noise" if args.noise == "kinect" else "no noise"
    print(f"wrote {out}: {len(points)} points of the {obj.name} ({args.view} view, {noise}"
          f"{', with table' if args.table else ''}, {args.frame} frame)")
    return 0


def run_demos(args: argparse.Namespace) -> int:
    """Simulate human grasp demonstrations into an output folder.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb datasets demos``.

    Returns
    -------
    int
        The exit status: 0 (success).
    """
    from graspkb.synthesis.experiments.demos import generate_demonstrations

    # An existing folder is refused there, before anything is drawn or deleted.
    demo = generate_demonstrations(args.output, subjects=args.subjects, trials=args.trials,
                                   seed=args.seed, overwrite=args.overwrite,
                                   objects=args.objects, log_format=args.format)
    print(f"wrote {demo.n_trials} trials ({demo.n_frames} frames) to {demo.out_dir} in "
          f"{demo.seconds:.1f} s")
    for path in (*demo.logs, demo.questionnaire, demo.trials_csv, demo.ground_truth):
        print(f"  {path}")
    print(f"  {demo.models_dir}/ ({len(list(demo.models_dir.iterdir()))} models)")
    return 0


def run_build_default_kb(args: argparse.Namespace) -> int:
    """Rebuild the bundled default knowledge base.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb datasets build-default-kb``.

    Returns
    -------
    int
        The exit status: 0 (success).
    """
    from graspkb.synthesis.experiments.default_kb import (
        build_default_kb,
        build_samples,
        default_kb_path,
    )

    path = default_kb_path() if args.output is None else Path(args.output)
    if args.output is not None:
        _refuse_existing(path, args.overwrite)
    summary = build_default_kb(path, seed=args.seed,
                               practice_instances=args.practice_instances)
    print(summary.format())
    if args.samples:
        print(f"samples written to {build_samples(seed=args.seed)}")
    return 0


def run_practice(args: argparse.Namespace) -> int:
    """Practise grasps in simulation to fill a knowledge base's rank pool.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb datasets practice``.

    Returns
    -------
    int
        The exit status: 0 (success).
    """
    from graspkb.kb.vocabulary import check_task
    from graspkb.synthesis.experiments.practice import practice

    objects = "all" if args.objects == "all" else [s.strip() for s in args.objects.split(",")
                                                   if s.strip()]
    result = practice(args.kb, objects, args.instances, top_k=args.top, seed=args.seed,
                      task=check_task(args.task), hand=args.hand, workers=args.workers,
                      replace=not args.keep)
    for name, (ok, n) in result["per_object"].items():
        print(f"{name:<14} {ok:>3} of {n:>3} lifted")
    print(f"{result['trials']} trials ({result['successes']} lifted) stored in {args.kb} "
          f"in {result['seconds']:.0f} s")
    return 0
