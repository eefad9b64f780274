"""The YCB benchmark (issue 17, item 4): query-then-execute on objects graspkb never saw.

The eight YCB objects of ``../shared/data/ycb/`` (pybullet packaging; see its README for the
mesh sources, the licence and the known defects - the URDFs' placeholder inertia is
replaced by the collision meshes' own, :mod:`synthesis.sim.inertia`), each resting on the
table in an orientation found by dropping it, with a random yaw, seen once by the virtual
sensor with its Kinect-class noise, decomposed, queried with the default knowledge base
(task pick_lift) and executed by the right hand: success@1 and within the top 5 under
criterion A (lift and hold) and B (A, then held against its weight along the six axes),
with the random-feasible and side-power baselines and the number of feasible candidates.
None of these objects is in the rank pool's practice: every figure is of unseen objects.

With ``--bundled`` the 16 bundled objects follow under the same protocol (their figures
use the practised rank pool, whose practice instances stood upright).

Usage::

    .venv/bin/python benchmarks/ycb.py [--folder ../shared/data/ycb] [--instances 3]
        [--seed 0] [--json out.json] [--bundled]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
# ../shared/data/ycb of the checkout (of the main checkout, for a worktree under wt/)
DEFAULT_FOLDER = next((p for p in (REPO.parent / "shared/data/ycb",
                                   REPO.parent.parent / "shared/data/ycb") if p.is_dir()),
                      REPO.parent / "shared/data/ycb")


def main(argv: list[str] | None = None) -> int:
    from graspkb.synthesis.evaluation import evaluate, format_report

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folder", default=str(DEFAULT_FOLDER),
                        help="one subfolder per object with a model.urdf or a mesh "
                             f"(default {DEFAULT_FOLDER})")
    parser.add_argument("--instances", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="also write the full report here")
    parser.add_argument("--bundled", action="store_true",
                        help="also the 16 bundled objects under the same protocol (resting "
                             "as they fall, Kinect noise; their rank-pool practice counts)")
    args = parser.parse_args(argv)
    if not Path(args.folder).is_dir():
        print(f"ycb: skipped ({args.folder} is not a folder; pass --folder)")
        return 0
    t0 = time.perf_counter()
    report = evaluate([args.folder], instances=args.instances, seed=args.seed)
    print(format_report(report))
    print(f"({time.perf_counter() - t0:.0f} s; seed {args.seed}, {args.instances} instances "
          "per object, default KB, task pick_lift, right hand)")
    for m, g in report["overall"].items():
        print(f"  {m:<11} A: @1 {g['success_at_1']:6.1%}  top-5 {g['success_top5']:6.1%}   "
              f"B: @1 {g['b_success_at_1']:6.1%}  top-5 {g['b_success_top5']:6.1%}")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1))
    if args.bundled:
        t0 = time.perf_counter()
        bundled = evaluate("all", instances=args.instances, seed=args.seed,
                           placement="dropped")
        print("\nbundled objects, the same protocol")
        print(format_report(bundled))
        print(f"({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
