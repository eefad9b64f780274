"""Benchmark of the table as the superquadric fits' support plane (issue 7).

The evaluation's scenes (``synthesis.evaluation.scene``: every bundled object, seeded
instances and poses, a partial view from the virtual sensor) are decomposed twice, with
the table top as support plane (``decompose``'s default) and without it (``table=False``,
the in-run baseline). A view never sees the bottom an object stands on, so a fit of what it
sees can reach into the table. Reported for both: how many parts reach more than 5 mm below
the table top z = 0, the deepest, and the decomposition time per object (the best of
``--repeat``), with the ratio of the two.

Goal: no part more than 5 mm below the table; the time as close to the baseline as it goes.

    .venv/bin/python benchmarks/table_support.py [--instances 3] [--seed 0] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from graspkb.datasets import OBJECTS
from graspkb.decomposition import decompose
from graspkb.synthesis.evaluation import scene

DEPTH = 0.005  # m below z = 0 that counts as "in the table"


def lowest_z(model) -> list[float]:
    """The lowest world z of each fitted part's superquadric (m)."""
    world_t = np.asarray(model.input_T_object)
    return [float(world_t[2, 3] - p.superquadric.support(-world_t[2, :3]))
            for p in model.parts if p.superquadric is not None]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--instances", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    scenes = [(name, i, scene(name, i, args.seed).points)
              for name in OBJECTS for i in range(args.instances)]
    stats = {True: {"low": [], "time": []}, False: {"low": [], "time": []}}
    for _, _, pts in scenes:
        for table in (False, True):  # alternately, so drift hits both alike
            best = np.inf
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                model = decompose(pts, table=table)
                best = min(best, time.perf_counter() - t0)
            stats[table]["low"] += lowest_z(model)
            stats[table]["time"].append(best)

    print(f"{len(scenes)} scenes ({len(OBJECTS)} objects x {args.instances}, seed {args.seed})")
    print(f"{'':22s}{'parts':>6s}{'> 5 mm below':>14s}{'deepest mm':>12s}"
          f"{'decompose ms':>14s}")
    for table, label in ((False, "without (baseline)"), (True, "table as support")):
        low = np.array(stats[table]["low"])
        ms = 1e3 * float(np.mean(stats[table]["time"]))
        print(f"{label:22s}{len(low):6d}{int(np.sum(low < -DEPTH)):14d}"
              f"{-1e3 * min(float(low.min()), 0.0):12.1f}{ms:14.1f}")
    ratio = np.mean(stats[True]["time"]) / np.mean(stats[False]["time"])
    below = int(np.sum(np.array(stats[True]["low"]) < -DEPTH))
    print(f"time ratio (support / baseline): {ratio:.2f}x; goal no part > 5 mm below: "
          f"{'met' if below == 0 else f'NOT met ({below})'}")


if __name__ == "__main__":
    main()
