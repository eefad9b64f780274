"""``graspkb info`` and ``graspkb clean``: look at and clean a point-cloud file."""

from __future__ import annotations

import argparse

from graspkb.kb.constants import UNIT_WARNING_EXTENT
from graspkb.synthesis.commands import positive_float


def _bounds(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 6:
        raise argparse.ArgumentTypeError(
            f"expected six comma-separated numbers xmin,xmax,ymin,ymax,zmin,zmax, got {text!r}")
    return values


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add this group's subcommands to ``subparsers`` (the contract of :mod:`synthesis.cli`).

    One argparse declaration per option: the length is the options', each a few lines with
    its help text.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``add_subparsers`` of the ``graspkb`` parser returned.
    """
    info = subparsers.add_parser(
        "info", help="point count, bounding box, extents, colour and unit guess of a cloud",
        description="Print the point count, bounding box, extents, whether colour is present "
                    "and a guess of the units of a point-cloud or mesh file.")
    info.add_argument("cloud", metavar="CLOUD", help="point cloud or mesh file")
    info.add_argument("--scale", type=positive_float, default=None,
                      help="multiply coordinates by S first (0.001 for millimetres)")
    info.set_defaults(func=run_info)

    clean = subparsers.add_parser(
        "clean", help="crop, down-sample, remove the table and outliers, level a camera "
                      "scan; write the result",
        description="Clean a point cloud: drop non-finite points, then optionally crop to a "
                    "box, voxel down-sample, remove the support table (RANSAC) and remove "
                    "statistical outliers, in that order. Prints what each step removed. "
                    "--level then moves a camera-frame cloud into the frame queries expect "
                    "(z up, the table top at z = 0).")
    clean.add_argument("cloud", metavar="CLOUD", help="point cloud or mesh file")
    clean.add_argument("-o", "--output", required=True, metavar="OUT",
                       help="output .ply or .pcd file")
    clean.add_argument("--voxel", type=positive_float, default=None, metavar="M",
                       help="voxel edge in metres (e.g. 0.003)")
    clean.add_argument("--remove-table", action="store_true",
                       help="remove the table plane and everything below it (the world "
                            "frame's table is horizontal; a cloud without one is warned of "
                            "and kept)")
    clean.add_argument("--outliers", action="store_true",
                       help="statistical outlier removal (k=20, 2 standard deviations)")
    clean.add_argument("--crop", type=_bounds, default=None,
                       metavar="xmin,xmax,ymin,ymax,zmin,zmax",
                       help="keep only points inside this box (metres, the input's frame, "
                            "before --level); write --crop=-0.5,... when xmin is negative")
    clean.add_argument("--scale", type=positive_float, default=None,
                       help="multiply coordinates by S first (0.001 for millimetres)")
    clean.add_argument("--level", action="store_true",
                       help="express the result in the table frame: z up along the table's "
                            "normal, the table at z = 0, the sensor (the input's origin) "
                            "above the origin looking along +x; implies --remove-table, "
                            "and refuses a scan without a table around the object")
    clean.add_argument("--transform", metavar="OUT.json", default=None,
                       help="with --level, write world_T_input (4x4: input -> table frame) "
                            "to map grasps back to the sensor frame")
    clean.add_argument("--ascii", action="store_true", help="write the text variant")
    clean.set_defaults(func=run_clean)


def run_info(args: argparse.Namespace) -> int:
    """Print a cloud's point count, bounding box, extents, colour and unit guess.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb info``.

    Returns
    -------
    int
        The exit status: 0 (success).
    """
    import numpy as np

    from graspkb.decomposition.io import load_cloud, lowest_point_on_table

    points, colors = load_cloud(args.cloud, scale=args.scale, drop_nonfinite=False)
    n_file = len(points)
    finite = np.isfinite(points).all(axis=1)
    if not finite.all():
        points = points[finite]
        colors = None if colors is None else colors[finite]
    lo = np.array([points[:, j].min() for j in range(3)])
    hi = np.array([points[:, j].max() for j in range(3)])
    extent = hi - lo
    largest = float(extent.max())
    if largest > UNIT_WARNING_EXTENT:
        units = f"probably millimetres (extent > {UNIT_WARNING_EXTENT:g} m): use --scale 0.001"
    else:
        units = "metres"
    if not lowest_point_on_table(float(lo[2])):
        frame = (f"not the table frame: the lowest point is at z = {lo[2]:.3f} m, the table "
                 "top should be z = 0 (a camera-frame scan? graspkb clean --level)")
    else:
        frame = f"table frame, z up (lowest point z = {lo[2]:.3f} m)"
    fmt = "[{:.4f}, {:.4f}, {:.4f}]".format
    print(f"file:     {args.cloud}")
    dropped = n_file - len(points)
    print(f"points:   {len(points)}" + (f" ({n_file} in the file, {dropped} non-finite "
                                        "dropped)" if dropped else ""))
    print(f"min:      {fmt(*lo)} m")
    print(f"max:      {fmt(*hi)} m")
    print(f"extents:  {fmt(*extent)} m")
    print(f"colour:   {'yes' if colors is not None else 'no'}")
    print(f"units:    {units}")
    print(f"frame:    {frame}")
    return 0


def run_clean(args: argparse.Namespace) -> int:
    """Crop, down-sample, remove the table and outliers, level, and write the cleaned cloud.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb clean``.

    Returns
    -------
    int
        The exit status: 0 (success).

    Raises
    ------
    ValueError
        The output is not a .ply or .pcd file, or ``--transform`` without ``--level``.
    """
    from pathlib import Path

    from graspkb.decomposition.cleaning import clean_cloud
    from graspkb.decomposition.io import load_cloud, save_cloud

    out = Path(args.output)
    if out.suffix.lower() not in (".ply", ".pcd"):
        raise ValueError(f"output must be a .ply or .pcd file, got {args.output!r}")
    if args.transform is not None and not args.level:
        raise ValueError("--transform writes the --level transform; add --level")
    # Non-finite rows are kept here so that clean's first step counts them.
    points, colors = load_cloud(args.cloud, scale=args.scale, drop_nonfinite=False)
    print(f"loaded {len(points)} points from {args.cloud}", flush=True)
    result = clean_cloud(points, colors, crop=args.crop, voxel=args.voxel,
                         table=args.remove_table or args.level, outliers=args.outliers,
                         level=args.level)
    for step in result.steps:
        detail = f" ({step.detail})" if step.detail else ""
        print(f"{step.name + ':':<12}removed {step.removed:>8} -> {step.n_after} points{detail}")
    save_cloud(out, result.points, result.colors, ascii=args.ascii)
    print(f"wrote {len(result.points)} points to {out}")
    if result.world_T_input is not None:
        import numpy as np

        from graspkb.synthesis.formats.frame import save_frame

        rows = np.array2string(result.world_T_input, precision=4, suppress_small=True)
        print("world_T_input (input -> table frame):\n" + rows)
        if args.transform is not None:
            save_frame(args.transform, result.world_T_input, result.plane, str(args.cloud))
            print(f"wrote the transform to {args.transform} (graspkb query --frame takes it)")
    return 0
