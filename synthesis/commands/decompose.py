"""``graspkb decompose``: segment a cloud into parts and fit a superquadric to each."""

from __future__ import annotations

import argparse

from graspkb.synthesis.commands import positive_float, seed

__all__ = ["register", "run_decompose"]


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
        "decompose", help="segment a cloud into top/middle/bottom parts with superquadrics",
        description="Decompose an object cloud (world frame, z up, table removed): segment it "
                    "by major-axis analysis or a Gaussian mixture, fit a superquadric to "
                    "each part and name its primitive. Prints a table of parts.")
    p.add_argument("cloud", metavar="CLOUD", help="point cloud or mesh file")
    p.add_argument("--method", choices=("major-axis", "gmm"), default="major-axis",
                   help="segmentation (default major-axis, core Algorithm 1)")
    p.add_argument("--frame", choices=("axis", "pca"), default="axis",
                   help="object-frame axes: world-aligned (default) or principal axes")
    p.add_argument("--prior", choices=("none", "cylinder", "box", "sphere"), default="none",
                   help="shape prior on the exponents of every part (priors paper Eq. 4)")
    p.add_argument("--concave", action="store_true",
                   help="allow exponents up to 4 (arch, butterfly, star spinning-top)")
    p.add_argument("--k", default=None, metavar="K",
                   help="GMM clusters 1..3 or 'bic' (only with --method gmm; default 3)")
    p.add_argument("--no-table", dest="table", action="store_false",
                   help="fit the parts without the table top z = 0 as their support plane "
                        "(by default a cloud standing on it has no part reaching below it)")
    p.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    p.add_argument("--scale", type=positive_float, default=None,
                   help="multiply coordinates by S first (0.001 for millimetres)")
    p.add_argument("--json", metavar="OUT.json", default=None, help="write the model as JSON")
    p.add_argument("--plot", metavar="OUT.png", default=None,
                   help="picture of the parts and superquadrics")
    p.add_argument("--export", metavar="OUT.glb", default=None,
                   help="GLB scene with the points and the superquadric meshes (.glb only)")
    p.set_defaults(func=run_decompose)


def _parse_k(text: str | None, method: str) -> int | str:
    if text is None:
        return 3
    if method != "gmm":
        raise ValueError(f"--k sets the clusters of the Gaussian mixture: it needs --method "
                         f"gmm (got --method {method})")
    if text == "bic":
        return text
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"--k must be an integer 1..3 or 'bic', got {text!r}") from None


def format_table(model) -> str:  # noqa: ANN001 - ObjectModel, imported lazily
    """The parts table: region, points, primitive, a1 a2 a3 (m), e1 e2, volume (cm³).

    Parameters
    ----------
    model : graspkb.decomposition.ObjectModel
        The decomposed object; a part without a superquadric shows its reason.

    Returns
    -------
    str
        One header line and one line a part, without a final newline.
    """
    head = (f"{'region':7s} {'points':>7s} {'primitive':22s} {'a1':>7s} {'a2':>7s} "
            f"{'a3':>7s} {'e1':>5s} {'e2':>5s} {'volume_cm3':>10s}")
    lines = [head]
    for part in model.parts:
        sq = part.superquadric
        if sq is None:
            lines.append(f"{part.region:7s} {part.n_points:7d} {'- (' + part.reason + ')'}")
            continue
        a1, a2, a3 = sq.scale
        lines.append(f"{part.region:7s} {part.n_points:7d} {part.primitive:22s} {a1:7.4f} "
                     f"{a2:7.4f} {a3:7.4f} {sq.eps[0]:5.2f} {sq.eps[1]:5.2f} "
                     f"{sq.volume * 1e6:10.2f}")
    return "\n".join(lines)


def run_decompose(args: argparse.Namespace) -> int:
    """Segment a cloud into top/middle/bottom parts, fit superquadrics, print or write them.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb decompose``.

    Returns
    -------
    int
        The exit status: 0 (success).

    Raises
    ------
    ValueError
        ``--export`` names a file that is not a GLB scene.
    """
    import json
    from pathlib import Path

    from graspkb.decomposition.io import check_metres, check_table_frame, load_cloud
    from graspkb.decomposition.model import decompose

    k = _parse_k(args.k, args.method)
    if args.export and Path(args.export).suffix.lower() != ".glb":
        raise ValueError(f"--export writes a GLB scene (the points and the superquadric "
                         f"meshes); name it .glb, got {args.export!r}")
    points, _ = load_cloud(args.cloud, scale=args.scale)
    check_metres(points)  # the unit check of a query too
    check_table_frame(points)  # the standing / lying call reads z as up
    model = decompose(points, method=args.method, frame=args.frame, prior=args.prior,
                      concave=args.concave, random_state=args.seed, k=k, table=args.table)
    orientation = "vertical" if model.vertical else "horizontal"
    print(f"{args.cloud}: {len(points)} points, {model.method} in the {model.frame} frame, "
          f"major axis {'xyz'[model.major_axis]} ({orientation}), length "
          f"{model.segmentation.length:.4f} m, "
          + ("" if model.table_z is None else f"parts above the table z = {model.table_z:.3f}, ")
          + f"{1e3 * model.timings['total']:.1f} ms")
    print(format_table(model))
    if args.json:
        data = {"graspkb": "object-model", "version": 1, "cloud": str(args.cloud),
                **model.to_dict()}
        from graspkb.kb.files import atomic_write
        from graspkb.synthesis.formats.documents import document_name

        data["cloud"] = document_name(args.cloud, args.json)  # from the JSON's folder
        with atomic_write(args.json, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=2)
    if args.plot:
        from graspkb.decomposition.plotting import plot_model

        plot_model(model, args.plot)
    if args.export:
        from graspkb.decomposition.plotting import export_glb

        export_glb(model, args.export)
    return 0
