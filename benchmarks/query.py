"""Grasp-query benchmark (issue 6).

For every bundled everyday object (``datasets.OBJECTS``) a seeded partial Kinect-like view
is rendered (``datasets.render_cloud``), cut to 20 000 points and saved as a binary PLY.
Each query runs :func:`synthesis.planning.query.synthesize_query` on the loaded points with the
bundled knowledge base (or ``--kb``; an empty KB when neither exists, which changes the
posteriors but not the work done). Reported: median and 90th percentile over objects x
repeats of the whole query and of each stage (``decompose`` = segmentation + superquadric
fits, ``inference``, ``poses`` = hand poses + feasibility + scoring), with loading the cloud
from the PLY as the in-run baseline.

Goal: median <= 50 ms per query on this machine (the paper reports about 2 s).

    .venv/bin/python benchmarks/query.py [--points 20000] [--repeat 3] [--quick] [--kb KB]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from graspkb.datasets import OBJECTS, make_object, render_cloud
from graspkb.decomposition import load_cloud, save_cloud
from graspkb.kb import KnowledgeBase
from graspkb.synthesis.planning.query import synthesize_query

STAGES = ("load", "decompose", "inference", "poses", "query")


def _open_kb(path: str | None, tmp: Path) -> tuple[KnowledgeBase, str]:
    if path is not None:
        return KnowledgeBase.open(path), path
    try:
        return KnowledgeBase.open(), "bundled default KB"
    except (ValueError, FileNotFoundError):
        return KnowledgeBase.open(tmp / "empty.sqlite", create=True), "empty KB (no default)"


def _cloud(name: str, n: int, seed: int) -> np.ndarray:
    obj = make_object(name, seed=seed)
    pts, _ = render_cloud(obj, view="partial", noise="kinect", resolution=(640, 480),
                          seed=seed)
    rng = np.random.default_rng(seed)
    if len(pts) > n:
        pts = pts[rng.choice(len(pts), n, replace=False)]
    return pts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=20_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="4 objects, 1 repeat")
    ap.add_argument("--kb", help="knowledge base (default: the bundled one)")
    args = ap.parse_args()
    names = list(OBJECTS)[:4] if args.quick else list(OBJECTS)
    repeat = 1 if args.quick else args.repeat

    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        kb, kb_name = _open_kb(args.kb, tmp)
        rows: dict[str, list[float]] = {s: [] for s in STAGES}
        per_object: list[tuple[str, int, float, int]] = []
        for name in names:
            path = tmp / f"{name}.ply"
            save_cloud(path, _cloud(name, args.points, 0))
            pts, _ = load_cloud(path)
            synthesize_query(pts, kb)  # warm-up: imports, the hand model's aperture curves
            for _ in range(repeat):
                t0 = time.perf_counter()
                pts, _ = load_cloud(path)
                rows["load"].append(time.perf_counter() - t0)
                q = synthesize_query(pts, kb)
                for stage in ("decompose", "inference", "poses"):
                    rows[stage].append(q.timings[stage])
                rows["query"].append(q.timings["total"])
            per_object.append((name, len(pts), float(np.median(rows["query"][-repeat:])),
                               len(q.candidates)))
        kb.close()

    print(f"grasp query on {len(names)} objects x {repeat} repeats, partial views cut to "
          f"<= {args.points} points, {kb_name}")
    print(f"{'object':<14} {'points':>7} {'query ms':>9} {'feasible':>9}")
    for name, n, t, k in per_object:
        print(f"{name:<14} {n:>7} {t * 1e3:>9.1f} {k:>9}")
    print(f"\n{'stage':<10} {'median ms':>10} {'p90 ms':>8}")
    for stage in STAGES:
        v = np.array(rows[stage]) * 1e3
        label = stage + (" (baseline)" if stage == "load" else "")
        print(f"{label:<10} {np.median(v):>10.1f} {np.percentile(v, 90):>8.1f}")
    med = float(np.median(rows["query"])) * 1e3
    print(f"\ngoal: median query <= 50 ms -> {med:.1f} ms: {'met' if med <= 50 else 'NOT met'}")


if __name__ == "__main__":
    main()
