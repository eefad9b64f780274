"""Benchmark of the simulated execution (issue 7).

1. Wall time of one grasp attempt (goal <= 1 s on this machine, i.e. faster than real time:
   each attempt simulates ~3.7 s): a top power grasp (g3) lifting a standing box, repeated.
2. ``evaluate`` on the bundled objects — success@1, success within the top 5, mean attempts —
   for graspkb and, in the same run, the two baselines (a random feasible grasp order, and a
   side power grasp at the centroid). Goals: success@1 >= 80 %, top-5 >= 95 %.

Usage::

    .venv/bin/python benchmarks/execution.py [--quick] [--kb KB] [--instances N]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from kb import constants as C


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
    from synthesis.execution import execute

    h = 0.12
    R = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.array([0.0, 0.0, h]) - C.HAND_WRIST_TO_PALM * R[:, 2]
    pre = T.copy()
    pre[2, 3] += 0.10
    grasp = {"rank": 1, "grasp": "g3", "approach": "top", "part": "whole",
             "object_T_grasp": T, "object_T_pregrasp": pre, "aperture": 0.045, "depth": h / 2}
    with tempfile.TemporaryDirectory() as tmp:
        box = _box(Path(tmp) / "box.urdf")
        execute([grasp], box)  # warm-up: imports, URDF generation
        walls, sims, ok = [], [], 0
        for k in range(repeats):
            a = execute([grasp], box, seed=k)[0]
            walls.append(a.wall_time)
            sims.append(a.sim_time)
            ok += a.success
    med = statistics.median(walls)
    print(f"one attempt (g3 top grasp on a box, {repeats} runs): wall median {med:.3f} s, "
          f"min {min(walls):.3f} s, max {max(walls):.3f} s; simulated {sims[0]:.2f} s "
          f"(real-time factor {sims[0] / med:.1f}x); lifted {ok}/{repeats}; goal <= 1 s: "
          f"{'met' if med <= 1.0 else 'NOT met'}")


def evaluation(objects, instances: int, kb: str | None) -> None:
    from synthesis.evaluation import evaluate, format_report

    t0 = time.perf_counter()
    try:
        report = evaluate(objects, instances=instances, kb=kb)
    except (ValueError, FileNotFoundError) as exc:
        print(f"evaluate: skipped ({exc})")
        return
    print(format_report(report))
    o = report["overall"]
    g = o["graspkb"]
    print(f"graspkb success@1 {g['success_at_1']:.0%} (goal >= 80 %), top-5 "
          f"{g['success_top5']:.0%} (goal >= 95 %); baselines: random @1 "
          f"{o['random']['success_at_1']:.0%}, side power @1 "
          f"{o['power_side']['success_at_1']:.0%}; {time.perf_counter() - t0:.0f} s")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="3 timing runs, 5 objects x 1 instance")
    parser.add_argument("--kb", help="knowledge base (default: the bundled one)")
    parser.add_argument("--instances", type=int, default=None)
    args = parser.parse_args(argv)
    attempt_timing(3 if args.quick else 10)
    objects = ["bottle", "mug", "can", "rubik_cube", "tennis_ball"] if args.quick else "all"
    evaluation(objects, args.instances or (1 if args.quick else 2), args.kb)
    return 0


if __name__ == "__main__":
    sys.exit(main())
