"""``graspkb learn``, ``graspkb kb show|plot|export`` and ``graspkb infer``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from graspkb.kb.vocabulary import TASKS
from graspkb.synthesis.commands import count, seed


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add this group's subcommands to ``subparsers`` (the contract of :mod:`synthesis.cli`).

    One argparse declaration per option: the length is the options', each a few lines with
    its help text.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``add_subparsers`` of the ``graspkb`` parser returned.
    """
    learn = subparsers.add_parser(
        "learn", help="learn knowledge-base tables from demonstration logs",
        description="Read demonstration logs (CSV or Parquet, one row per tracker frame), "
                    "find the stable grasps, the grasp types and the parts touched, and add "
                    "the counts to a knowledge base (created if missing) in one transaction.")
    learn.add_argument("logs", nargs="*", metavar="LOG", help="demonstration log files")
    learn.add_argument("--models", metavar="DIR",
                       help="folder with the object models <object>.obj|.ply|… (default: "
                            "models/ beside the first log, or one folder up)")
    learn.add_argument("--questionnaire", metavar="Q.csv",
                       help="pairwise primitive-preference answers")
    learn.add_argument("--kb", required=True, metavar="KB.sqlite", help="knowledge base")
    learn.add_argument("--force", action="store_true",
                       help="learn files again even if the KB already holds them")
    learn.add_argument("--strict", action="store_true",
                       help="fail on the first bad trial instead of skipping it")
    learn.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    learn.add_argument("--records", action="append", metavar="FILE.csv",
                       help="recorded human grasps, one per row (repeatable; instead of "
                            "logs; README: 'Grasp records')")
    learn.add_argument("--records-format", choices=("graspkb", "yale"), default=None,
                       help="layout of --records: graspkb (metres, the default) or yale "
                            "(the Yale Human Grasping Dataset's columns, cm and g)")
    learn.set_defaults(func=run_learn)

    kbp = subparsers.add_parser("kb", help="show, plot or export a knowledge base",
                                description="Inspect a knowledge base.")
    sub = kbp.add_subparsers(dest="kb_command", metavar="ACTION")
    show = sub.add_parser("show", help="list the tables, or print one",
                          description="List the tables with their row counts and the "
                                      "provenance, or print one table.")
    show.add_argument("kb", metavar="KB", help="knowledge base file, or 'default'")
    show.add_argument("table", nargs="?", metavar="TABLE", help="table to print")
    show.add_argument("--limit", type=count, default=50, metavar="N",
                      help="rows of TABLE to print (default 50; 0 = all)")
    show.set_defaults(func=run_show)
    plot = sub.add_parser("plot", help="heat maps like the paper's Figs. 13, 19, 20",
                          description="Write a PNG of the pair table (Fig. 13), P(G|Q) "
                                      "(Fig. 19) and an object's component table (Fig. 20).")
    plot.add_argument("kb", metavar="KB", help="knowledge base file, or 'default'")
    plot.add_argument("-o", "--output", required=True, metavar="OUT.png")
    plot.add_argument("--object", help="object of the Fig. 20 panel (default: the first)")
    plot.set_defaults(func=run_plot)
    export = sub.add_parser("export", help="write every table as CSV or JSON",
                            description="Write every table of the knowledge base to DIR.")
    export.add_argument("kb", metavar="KB", help="knowledge base file, or 'default'")
    export.add_argument("-o", "--output", required=True, metavar="DIR")
    export.add_argument("--format", choices=("csv", "json"), default="csv")
    export.set_defaults(func=run_export)
    kbp.set_defaults(func=lambda args: (kbp.print_help(), 2)[1])

    infer = subparsers.add_parser(
        "infer", help="posteriors of the graspable part, grasp types and object identity",
        description="Bayesian inference over a knowledge base for an object given by the "
                    "primitives of its parts, top to bottom (core Eqs. 23, 28, 30, 32).")
    infer.add_argument("kb", nargs="?", default=None, metavar="KB",
                       help="knowledge base (default: the bundled one)")
    infer.add_argument("--parts", required=True, metavar="Q1,Q2,Q3",
                       help="primitive of each part, top to bottom, e.g. cylinder,cylinder,box")
    infer.add_argument("--task", choices=TASKS, help="task context (Eq. 28, P(G|T) prior)")
    infer.add_argument("--vertical", action="store_true",
                       help="the object stands upright (vertical-bottom bias)")
    infer.add_argument("--object", help="known object name: use its own region table "
                                        "(Eq. 28; needs --task)")
    infer.add_argument("--top", type=count, default=10, metavar="K",
                       help="grasp types to list (default 10; 0 = all)")
    infer.add_argument("--json", action="store_true", help="print JSON")
    infer.set_defaults(func=run_infer)


def run_learn(args: argparse.Namespace) -> int:
    """Learn knowledge-base tables from demonstration logs (or ``--records``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb learn``.

    Returns
    -------
    int
        The exit status: 0, or 1 when no trial and no questionnaire answer was used.
    """
    if args.records or args.records_format:
        return run_learn_records(args)
    from graspkb.learning import learn

    summary = learn(args.logs, args.models, args.kb, questionnaire=args.questionnaire,
                    force=args.force, strict=args.strict, random_state=args.seed)
    print(summary.format())
    return 0 if summary.trials_used or summary.questionnaire_answers else 1


def run_learn_records(args: argparse.Namespace) -> int:
    """``graspkb learn --records FILE.csv``: recorded grasps, learned on their own.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb learn --records``.

    Returns
    -------
    int
        The exit status: 0 (success).

    Raises
    ------
    ValueError
        ``--records-format`` without ``--records``, or ``--records`` given with logs or
        a questionnaire.
    """
    from graspkb.learning.from_records import learn_records

    if not args.records:
        raise ValueError("--records-format needs --records FILE.csv")
    given = [o for o, v in (("demonstration logs", args.logs), ("--models", args.models),
                            ("--questionnaire", args.questionnaire)) if v]
    if given:
        raise ValueError(f"--records is learned on its own; learn {' and '.join(given)} in "
                         "a separate `graspkb learn` run")
    summary = learn_records(args.records, args.kb, format=args.records_format or "graspkb",
                            force=args.force, strict=args.strict)
    print(summary.format())
    return 0


def _provenance_counts(row) -> str:
    """What one provenance row counted, in the words of its kind (and which forced re-count
    of the file it is; files from before schema 3 have no ``recount``)."""
    again = getattr(row, "recount", 0) or 0
    tail = f", re-count {again} (--force)" if again else ""
    if row.kind == "questionnaire":  # rows read, answers used (trials: none)
        return f"rows {row.rows}, answers {row.trials_used}{tail}"
    if row.kind == "feedback":
        return f"attempts {row.rows}{tail}"
    if row.kind == "records":  # rows read, grasp records among them, records counted
        return f"rows {row.rows}, records {row.trials_used}/{row.trials}{tail}"
    return f"rows {row.rows}, trials {row.trials_used}/{row.trials}{tail}"


def run_show(args: argparse.Namespace) -> int:
    """List a knowledge base's tables, or print one.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb kb show``.

    Returns
    -------
    int
        The exit status: 0 (success).
    """
    from graspkb.kb import KnowledgeBase

    # Everything is read before anything is printed: a damaged file gives its one-line
    # error, not half a listing.
    with KnowledgeBase.open(args.kb, readonly=True) as kb:
        if args.table:
            frame = kb.table(args.table)
            limit = args.limit or len(frame)
            if not len(frame):
                lines = [f"table {args.table} is empty (columns: {', '.join(frame.columns)})"]
            else:
                lines = [frame.head(limit).to_string(index=False)]
            if len(frame) > limit:
                lines.append(f"... {len(frame) - limit} more rows (--limit N, 0 = all)")
        else:
            lines = [f"knowledge base {kb.path}"]
            lines += [f"  {name:24s} {len(kb.table(name)):7d} rows" for name in kb.tables()]
            prov = kb.table("provenance")
            if len(prov):
                lines.append("learned from:")
                lines += [f"  {row.learned_at}  {row.kind:13s} {row.file}  {row.sha256[:12]}  "
                          f"{_provenance_counts(row)}" for row in prov.itertuples(index=False)]
    print("\n".join(lines))
    return 0


def run_plot(args: argparse.Namespace) -> int:
    """Plot a knowledge base's tables as heat maps (the paper's Figs. 13, 19, 20).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb kb plot``.

    Returns
    -------
    int
        The exit status: 0 (success).
    """
    from graspkb.kb import KnowledgeBase
    from graspkb.kb.plotting import plot_kb

    with KnowledgeBase.open(args.kb, readonly=True) as kb:
        out = plot_kb(kb, args.output, object_name=args.object)
    print(f"wrote {out}")
    return 0


def run_export(args: argparse.Namespace) -> int:
    """Write every table of a knowledge base as CSV or JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb kb export``.

    Returns
    -------
    int
        The exit status: 0 (success).
    """
    from graspkb.kb import KnowledgeBase
    from graspkb.kb.files import atomic_write

    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    with KnowledgeBase.open(args.kb, readonly=True) as kb:
        names = kb.tables()
        for name in names:
            frame = kb.table(name)
            with atomic_write(out / f"{name}.{args.format}", "w", newline="") as fh:
                if args.format == "csv":
                    frame.to_csv(fh, index=False)
                else:
                    frame.to_json(fh, orient="records", indent=1)
    print(f"wrote {len(names)} tables to {out} as {args.format}")
    return 0


def run_infer(args: argparse.Namespace) -> int:
    """Print the posteriors of the graspable part, grasp types and object identity.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``graspkb infer``.

    Returns
    -------
    int
        The exit status: 0 (success).

    Raises
    ------
    ValueError
        A bad ``--parts`` list, or ``--object`` without ``--task``.
    """
    from graspkb.kb import KnowledgeBase
    from graspkb.kb.vocabulary import grasp

    parts = [p.strip() for p in args.parts.split(",")]
    if not all(parts):  # "cylinder,,box" is not two parts
        raise ValueError(f"--parts {args.parts!r} has an empty entry; give one primitive per "
                         "part, top to bottom, e.g. --parts cylinder,cylinder,box")
    top = args.top or None  # 0: every grasp type, as `graspkb query --top 0`
    with KnowledgeBase.open(args.kb, readonly=True) as kb:
        if args.object is not None:
            known = sorted(kb.derived.region_counts)
            if args.object not in known:
                raise ValueError(
                    f"object {args.object!r} is not in the knowledge base; known: "
                    f"{', '.join(known) or 'none (learn demonstrations of objects)'}; leave "
                    "out --object for an unknown object (judged by its parts' primitives)")
            if args.task is None:  # else it would be silently ignored
                raise ValueError(f"--object {args.object} needs --task: an object's region "
                                 "table is per task (Eq. 28)")
        result = kb.infer(parts, task=args.task, vertical=args.vertical,
                          object_name=args.object, top=top)
        winner, _ = kb.dual_combination(parts, vertical=args.vertical)
    if args.json:
        print(json.dumps({"parts": parts, "task": args.task, "vertical": args.vertical,
                          "dual_combination_winner": winner, **result}, indent=1))
        return 0
    part_eq = "Eq. 23" + (f" then Eq. 28, task {args.task}" if args.task else "")
    print(f"graspable part ({part_eq}; dual-combination winner: {winner}):")
    for region, p in result["part"].items():
        print(f"  {region:8s} {p:.4f}")
    prior = f"P(G | {args.task})" if args.task else "uniform"
    shown = f"top {top}" if top else "all"
    print(f"grasp types (Eq. 30 over {', '.join(parts)}, prior {prior}), {shown}:")
    for g, p in sorted(result["grasp"].items(), key=lambda kv: -kv[1]):
        print(f"  {g:4s} {grasp(g).name:24s} {p:.4f}")
    if result["object"]:
        print("object identity (Eq. 32):")
        for name, p in sorted(result["object"].items(), key=lambda kv: -kv[1])[:10]:
            print(f"  {name:16s} {p:.4f}")
    else:
        print("object identity: the knowledge base knows no objects")
    return 0
