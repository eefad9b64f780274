"""How far a knowledge base's grasp types agree with recorded human grasps.

For each record of FILE (``learning.records`` layouts: ``--records-format graspkb`` or
``yale``) the knowledge base's grasp-type posterior for the record's primitive, with the
task's ``P(G | T)`` as prior where the task is one of the three (Eq. 30), is scored
against the grasp the person used: top-1, top-3 and top-5 agreement and the mean natural
log-likelihood of the human grasp per record. Side by side:

* the knowledge base given (``--kb``; default the bundled one, learned from simulated
  demonstrations),
* **frequency**: the overall most frequent grasp types of the training records, the same
  ranking for every record (Eq. 29 smoothing for the likelihood),
* **records KB**: a knowledge base learned from the records themselves
  (``learning.records.record_counts``), 5-fold cross-validation split by object (no object
  is scored by a KB that learned it),
* **bundled + records**: the given KB with the training folds' records added (same folds),
* **records KB, in sample**: learned from every record, scored on the same records (an
  optimistic reference, not a result).

The object-level version: each object's set of grasp types people used on it (an object
× 33 0/1 matrix) against the KB's top 5 for the object's primitive (no task): mean
precision (|top 5 ∩ human| / 5), recall (|top 5 ∩ human| / |human|) and the share of
objects where the two sets meet, for the same models (CV by object as above).

It also times ``learning.learn_records`` of FILE into a fresh knowledge base (goal: 100 000
records ≤ 5 s). A file written by ``benchmarks/make_records.py`` carries a ``Source``
column saying it is synthetic; the report then says so on every table.

    .venv/bin/python benchmarks/make_records.py /tmp/records.csv --records 100000
    .venv/bin/python benchmarks/human_agreement.py /tmp/records.csv --records-format yale
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

# Run as a script, this file's folder comes first on sys.path and its learning.py would
# shadow the `learning` package; drop that entry (nothing is imported from it).
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from graspkb.kb import constants as C  # noqa: E402
from graspkb.kb import inference as inf  # noqa: E402
from graspkb.kb.store import KnowledgeBase, default_kb_path  # noqa: E402
from graspkb.kb.vocabulary import GRASP_IDS, PRIMITIVE_IDS, TASKS  # noqa: E402
from graspkb.learning.from_records import learn_records, record_counts  # noqa: E402
from graspkb.learning.records import read_records  # noqa: E402

_G = {g: i for i, g in enumerate(GRASP_IDS)}


def _posterior_table(kb: KnowledgeBase) -> np.ndarray:
    """(13, 4, 33) posteriors: primitive × (no task, the three tasks) × grasp type."""
    out = np.empty((len(PRIMITIVE_IDS), len(TASKS) + 1, len(GRASP_IDS)))
    for qi, q in enumerate(PRIMITIVE_IDS):
        for ti, task in enumerate((None, *TASKS)):
            post = kb.grasp_posterior(q, task=task)
            out[qi, ti] = [post[g] for g in GRASP_IDS]
    return out


def _frequency_table(train: pd.DataFrame) -> np.ndarray:
    """The frequency baseline in the same (13, 4, 33) form: one ranking for all."""
    counts = np.bincount(train["grasp"].map(_G).to_numpy(), minlength=len(GRASP_IDS))
    p = inf.rule_of_succession(counts, chi=C.SUCCESSION_CHI_GRASPS)
    return np.broadcast_to(p, (len(PRIMITIVE_IDS), len(TASKS) + 1, len(GRASP_IDS)))


def _keys(frame: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q = frame["primitive"].map({p: i for i, p in enumerate(PRIMITIVE_IDS)}).to_numpy()
    t = frame["task"].map({t: i + 1 for i, t in enumerate(TASKS)}).fillna(0).to_numpy(int)
    g = frame["grasp"].map(_G).to_numpy()
    return q, t, g


def _record_scores(table: np.ndarray, frame: pd.DataFrame) -> np.ndarray:
    """(n, 2): the human grasp's rank (0 = first; ties broken by taxonomy number) and its
    posterior."""
    q, t, g = _keys(frame)
    post = table[q, t]  # (n, 33)
    p_true = post[np.arange(len(g)), g]
    rank = (post > p_true[:, None]).sum(axis=1) + (
        (post == p_true[:, None]) & (np.arange(len(GRASP_IDS))[None, :] < g[:, None])
    ).sum(axis=1)
    return np.column_stack([rank, p_true])


def _summarise(scores: np.ndarray) -> dict[str, float]:
    rank, p = scores[:, 0], scores[:, 1]
    return {"top1": float(np.mean(rank < 1)), "top3": float(np.mean(rank < 3)),
            "top5": float(np.mean(rank < 5)), "loglik": float(np.mean(np.log(p)))}


def _objects(frame: pd.DataFrame) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Objects, their primitive index (most frequent among their records) and the
    object × 33 0/1 matrix of the grasp types people used on them."""
    names = sorted(frame["object"].unique())
    oi = {o: i for i, o in enumerate(names)}
    matrix = np.zeros((len(names), len(GRASP_IDS)), dtype=bool)
    matrix[frame["object"].map(oi).to_numpy(), frame["grasp"].map(_G).to_numpy()] = True
    prim = (frame.groupby("object")["primitive"].agg(lambda s: s.value_counts().index[0])
            .reindex(names).map({p: i for i, p in enumerate(PRIMITIVE_IDS)}).to_numpy())
    return names, prim, matrix


def _object_scores(table: np.ndarray, prim: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """(n_objects, 3): precision, recall and hit of the top 5 (no task) against the
    human set."""
    post = table[prim, 0]
    top5 = np.argsort(-post, axis=1, kind="stable")[:, :5]
    hits = np.take_along_axis(matrix, top5, axis=1).sum(axis=1)
    return np.column_stack([hits / 5.0, hits / matrix.sum(axis=1), hits > 0])


def _learned_table(frame: pd.DataFrame, folder: Path, name: str,
                   base: Path | None = None) -> np.ndarray:
    """The posterior table of a KB of ``frame``'s records (added to a copy of ``base``)."""
    path = folder / f"{name}.sqlite"
    path.unlink(missing_ok=True)
    if base is not None:
        shutil.copyfile(base, path)
    with KnowledgeBase.open(path, create=True) as kb:
        with kb.transaction():
            for table, rows in record_counts(frame):
                kb.add_counts(table, rows)
        return _posterior_table(kb)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", type=Path, metavar="FILE", help="records file (CSV)")
    parser.add_argument("--records-format", choices=("graspkb", "yale"), default="graspkb")
    parser.add_argument("--kb", default=None, help="knowledge base (default: the bundled one)")
    parser.add_argument("--folds", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0, help="seed of the object folds")
    parser.add_argument("--matrix", type=Path, metavar="M.csv",
                        help="an object x 33 set to score too: columns object, dim_a, dim_b, "
                             "dim_c (m), optional shape, g1..g33 (0/1)")
    args = parser.parse_args(argv)

    raw_head = pd.read_csv(args.records, nrows=1, dtype=str)
    source = next((raw_head[c].iloc[0] for c in raw_head.columns if c.lower() == "source"),
                  None)
    synthetic = source is not None and "synthetic" in str(source).lower()
    label = ("SYNTHETIC records (benchmarks/make_records.py), not human data"
             if synthetic else "records as given")

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        start = time.perf_counter()
        summary = learn_records(args.records, folder / "timed.sqlite",
                                format=args.records_format)
        learn_s = time.perf_counter() - start
        rec = read_records(args.records, args.records_format)
        frame = rec.frame
        n, n_obj = len(frame), frame["object"].nunique()
        print(f"{args.records}: {label}")
        print(f"  {rec.rows} rows, {n} records of {n_obj} objects; "
              f"{sum(rec.skipped.values())} rows skipped ({', '.join(rec.skipped) or '-'}); "
              f"task mapped on {int(frame['task'].notna().sum())}, other "
              f"{rec.other_tasks}")
        print(f"  learn_records into a fresh KB: {learn_s:.2f} s for {summary.records} "
              f"records ({summary.records / learn_s:,.0f} records/s; goal: 100 000 in "
              "<= 5 s)")

        base = Path(args.kb) if args.kb else default_kb_path()
        with KnowledgeBase.open(base, readonly=True) as kb:
            given = _posterior_table(kb)
        rng = np.random.default_rng(args.seed)
        objects = np.array(sorted(frame["object"].unique()))
        fold_of = dict(zip(objects, rng.permutation(len(objects)) % args.folds, strict=True))
        fold = frame["object"].map(fold_of).to_numpy()
        names, prim, matrix = _objects(frame)
        obj_fold = np.array([fold_of[o] for o in names])

        models = ["given KB", "frequency (CV)", "records KB (CV)", "given + records (CV)"]
        rec_scores = {m: np.zeros((n, 2)) for m in models}
        obj_scores = {m: np.zeros((len(names), 3)) for m in models}
        rec_scores["given KB"] = _record_scores(given, frame)
        obj_scores["given KB"] = _object_scores(given, prim, matrix)
        for k in range(args.folds):
            test, train = fold == k, fold != k
            o_test = obj_fold == k
            tables = {"frequency (CV)": _frequency_table(frame.loc[train]),
                      "records KB (CV)": _learned_table(frame.loc[train], folder, f"f{k}"),
                      "given + records (CV)": _learned_table(frame.loc[train], folder,
                                                             f"b{k}", base)}
            for m, table in tables.items():
                rec_scores[m][test] = _record_scores(table, frame.loc[test])
                obj_scores[m][o_test] = _object_scores(table, prim[o_test], matrix[o_test])
        insample = _learned_table(frame, folder, "all")
        if args.matrix is not None:
            matrix_scores = _matrix(args.matrix, folder, {
                "given KB": given, "frequency (FILE)": _frequency_table(frame),
                "records KB (FILE)": insample})
        models.append("records KB (in sample)")
        rec_scores[models[-1]] = _record_scores(insample, frame)
        obj_scores[models[-1]] = _object_scores(insample, prim, matrix)

    kb_name = args.kb or "bundled (simulated demonstrations)"
    print(f"\nper record ({n} records; {args.folds}-fold CV split by object, seed "
          f"{args.seed}; given KB: {kb_name}) — {label}")
    print(f"  {'model':26s} {'top-1':>7s} {'top-3':>7s} {'top-5':>7s} {'loglik':>8s}")
    for m in models:
        s = _summarise(rec_scores[m])
        print(f"  {m:26s} {100 * s['top1']:6.1f}% {100 * s['top3']:6.1f}% "
              f"{100 * s['top5']:6.1f}% {s['loglik']:8.3f}")
    freq3 = _summarise(rec_scores["frequency (CV)"])["top3"]
    rec3 = _summarise(rec_scores["records KB (CV)"])["top3"]
    print(f"  records KB (CV) - frequency (CV), top-3: {100 * (rec3 - freq3):+.1f} points "
          "(goal: >= +10)")
    print(f"  chance: top-1 {100 / 33:.1f}%, top-3 {300 / 33:.1f}%, top-5 {500 / 33:.1f}%, "
          f"loglik {np.log(1 / 33):.3f}")

    print(f"\nper object ({len(names)} objects, human set: the types used on each, mean "
          f"{matrix.sum(axis=1).mean():.1f} of 33) — KB top 5 (no task) — {label}")
    print(f"  {'model':26s} {'precision':>9s} {'recall':>7s} {'any hit':>8s}")
    for m in models:
        p, r, h = obj_scores[m].mean(axis=0)
        print(f"  {m:26s} {100 * p:8.1f}% {100 * r:6.1f}% {100 * h:7.1f}%")
    if args.matrix is not None:
        n_m, scores = matrix_scores
        print(f"\nper object of {args.matrix} ({n_m} objects; the records KB and the "
              "frequencies learned from every record of FILE: an object of both is in "
              "sample)")
        print(f"  {'model':26s} {'precision':>9s} {'recall':>7s} {'any hit':>8s}")
        for m, sc in scores.items():
            p, r, h = sc.mean(axis=0)
            print(f"  {m:26s} {100 * p:8.1f}% {100 * r:6.1f}% {100 * h:7.1f}%")
    return 0


def _matrix(path: Path, folder: Path, tables: dict[str, np.ndarray],
            ) -> tuple[int, dict[str, np.ndarray]]:
    """Object-level scores of a given object x 33 matrix: each 1 becomes a record (so the
    objects' primitives are named and checked as records are), then as above."""
    m = pd.read_csv(path, dtype=str, keep_default_na=False)
    cols = [g for g in GRASP_IDS if g in m.columns]
    if not cols:
        raise SystemExit(f"{path}: no grasp columns g1..g33")
    base = [c for c in ("object", "dim_a", "dim_b", "dim_c", "shape") if c in m.columns]
    long = m.melt(id_vars=base, value_vars=cols, var_name="grasp", value_name="used")
    long = long.loc[long["used"].str.strip().isin(("1", "1.0", "true", "True"))]
    tmp = folder / "matrix_records.csv"
    long.drop(columns="used").to_csv(tmp, index=False)
    frame = read_records(tmp).frame
    names, prim, matrix = _objects(frame)
    return len(names), {k: _object_scores(t, prim, matrix) for k, t in tables.items()}


if __name__ == "__main__":
    sys.exit(main())
