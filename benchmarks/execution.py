"""Benchmark of the simulated execution (issue 7).

1. Wall time of one grasp attempt including criterion B's six pushes (goal <= 1.5 s on this
   machine; the attempt simulates ~9.6 s: 3.6 s to lift and hold, 6 s of pushes): a top
   power grasp (g3) lifting a standing box and holding it against its weight, repeated.
2. ``evaluate`` on the bundled objects — success@1, success within the top 5, mean attempts —
   for graspkb and, in the same run, the two baselines (a random feasible grasp order, and a
   side power grasp at the centroid). Goals: success@1 >= 80 %, top-5 >= 95 %. graspkb is
   run with the practised rank pool (``all``; the practice instances are never the
   evaluated ones) and leave-one-object-out (``other-objects``: each object is ranked
   with the trials of the other fifteen only), the honest figure for an unseen object;
   each under criterion A (lift and hold) and B (A, then held against its weight along
   the six axes).

Usage::

    .venv/bin/python benchmarks/execution.py [--quick] [--kb KB] [--instances N]
        [--rank-pool all,other-objects,none] [--hand right|left]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from graspkb.kb import constants as C
from graspkb.kb.vocabulary import HANDS


def _box(path: Path, size=(0.045, 0.045, 0.12), mass=0.2) -> Path:
    x, y, z = size
    ixx, iyy, izz = (mass / 12 * (b * b + c * c) for b, c in ((y, z), (x, z), (x, y)))
    path.write_text(
        f'<?xml version="1.0"?><robot name="box"><link name="box"><inertial>'
        f'<origin xyz="0 0 {z / 2}"/><mass value="{mass}"/><inertia ixx="{ixx}" ixy="0" '
        f'ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial><collision><origin '
        f'xyz="0 0 {z / 2}"/><geometry><box size="{x} {y} {z}"/></geometry></collision>'
        f"</link></robot>")
    return path


def attempt_timing(repeats: int) -> None:
    from graspkb.synthesis.alignment import align_grasp
    from graspkb.synthesis.sim.runner import execute

    h = 0.12
    R = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.array([0.0, 0.0, h]) - C.HAND_WRIST_TO_PALM * R[:, 2]
    pre = T.copy()
    pre[2, 3] += 0.10
    T, pre, _ = align_grasp("right", "g3", 0.045, T, pre, np.eye(4), depth=h / 2)  # as planned
    grasp = {"rank": 1, "grasp": "g3", "approach": "top", "part": "whole",
             "object_T_grasp": T, "object_T_pregrasp": pre, "aperture": 0.045, "depth": h / 2}
    with tempfile.TemporaryDirectory() as tmp:
        box = _box(Path(tmp) / "box.urdf")
        execute([grasp], box)  # warm-up: imports, URDF generation
        walls, sims, ok, ok_b = [], [], 0, 0
        for k in range(repeats):
            a = execute([grasp], box, seed=k)[0]
            walls.append(a.wall_time)
            sims.append(a.sim_time)
            ok += a.success
            ok_b += a.success_b
    med = statistics.median(walls)
    print(f"one attempt with criterion B (g3 top grasp on a box, {repeats} runs): wall median "
          f"{med:.3f} s, min {min(walls):.3f} s, max {max(walls):.3f} s; simulated "
          f"{sims[0]:.2f} s (real-time factor {sims[0] / med:.1f}x); A {ok}/{repeats}, B "
          f"{ok_b}/{repeats}; goal <= 1.5 s: {'met' if med <= 1.5 else 'NOT met'}")


def evaluation(objects, instances: int, kb: str | None, pools: list[str],
               hand: str = "right") -> None:
    from graspkb.synthesis.evaluation import evaluate, format_report

    figures = {}
    for k, pool in enumerate(pools):
        t0 = time.perf_counter()
        # the baselines do not use the rank pool: run them once, with the first mode
        methods = ("graspkb", "random", "power_side") if k == 0 else ("graspkb",)
        try:
            report = evaluate(objects, instances=instances, kb=kb, rank_pool=pool,
                              methods=methods, hand=hand)
        except (ValueError, FileNotFoundError) as exc:
            print(f"evaluate: skipped ({exc})")
            return
        print(f"\nrank pool: {pool}")
        print(format_report(report))
        figures[pool] = report["overall"]["graspkb"]
        if k == 0:
            baselines = report["overall"]
        print(f"({time.perf_counter() - t0:.0f} s)")
    print(f"\nsummary (graspkb, {hand} hand; goals success@1 >= 80 %, top-5 >= 95 %)")
    def line(label: str, g: dict) -> str:
        return (f"  {label:<24} A: success@1 {g['success_at_1']:6.1%}  top-5 "
                f"{g['success_top5']:6.1%}  B: success@1 {g['b_success_at_1']:6.1%}  top-5 "
                f"{g['b_success_top5']:6.1%}  mean attempts (A) {g['mean_attempts']:.2f}")

    for pool, g in figures.items():
        print(line(f"rank pool {pool}", g))
    for m in ("random", "power_side"):
        print(line(f"baseline {m}", baselines[m]))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="3 timing runs, 5 objects x 1 instance")
    parser.add_argument("--kb", help="knowledge base (default: the bundled one)")
    parser.add_argument("--instances", type=int, default=None,
                        help="instances per object (default 3; 1 with --quick)")
    parser.add_argument("--rank-pool", default="all,other-objects",
                        help="comma-separated rank-pool modes of evaluate: all (the "
                             "practised pool), other-objects (leave-one-object-out), none")
    parser.add_argument("--hand", choices=HANDS, default="right",
                        help="the simulated hand of the evaluation (default right)")
    args = parser.parse_args(argv)
    attempt_timing(3 if args.quick else 10)
    objects = ["bottle", "mug", "can", "rubik_cube", "tennis_ball"] if args.quick else "all"
    evaluation(objects, args.instances or (1 if args.quick else 3), args.kb,
               [m.strip() for m in args.rank_pool.split(",") if m.strip()], args.hand)
    return 0


if __name__ == "__main__":
    sys.exit(main())
