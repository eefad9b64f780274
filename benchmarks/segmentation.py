"""Segmentation benchmark (issue 3).

A seeded 200 000-point cloud (a bottle-like object: a cylinder body and a neck, points on
the surface plus 2 mm noise) is segmented by major-axis analysis (core Algorithm 1) and by
GMM (Algorithm 2). The in-run baseline is one bare ``points.min(axis=0);
points.max(axis=0)`` pass over the same array.

Goals: major-axis within 3x the baseline and under 10 ms (the paper: 10 ms for 200 000
points in C++); GMM under 150 ms.

    .venv/bin/python benchmarks/segmentation.py [--points N] [--repeat R]
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np

from graspkb.decomposition.segmentation import segment_gmm, segment_major_axis
from graspkb.decomposition.superquadric import Superquadric


def make_cloud(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n_neck = n // 5
    body = Superquadric([0.04, 0.04, 0.07], (0.1, 1.0), [0, 0, 0.07])
    neck = Superquadric([0.015, 0.015, 0.03], (0.1, 1.0), [0, 0, 0.17])
    pts = np.vstack([body.sample_surface(n - n_neck, seed), neck.sample_surface(n_neck, seed)])
    pts += rng.normal(0.0, 0.002, pts.shape)
    return pts[rng.permutation(n)] - pts.mean(axis=0)


def best_ms(fn, repeat: int) -> tuple[float, float]:
    fn()  # warm-up (imports, caches)
    times = np.array(timeit.repeat(fn, number=1, repeat=repeat)) * 1e3
    return float(times.min()), float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=200_000)
    parser.add_argument("--repeat", type=int, default=30)
    parser.add_argument("--quick", action="store_true", help="fewer repeats (10)")
    args = parser.parse_args()
    repeat = 10 if args.quick else args.repeat
    pts = make_cloud(args.points)
    base = best_ms(lambda: (pts.min(axis=0), pts.max(axis=0)), repeat)
    major = best_ms(lambda: segment_major_axis(pts), repeat)
    gmm = best_ms(lambda: segment_gmm(pts, k=3, random_state=0), max(3, repeat // 5))
    gmm_bic = best_ms(lambda: segment_gmm(pts, k="bic", random_state=0), max(3, repeat // 10))
    seg = segment_major_axis(pts)
    print(f"{args.points} points; times in ms (best / median of the repeats)")
    print(f"baseline min/max pass   {base[0]:8.2f} / {base[1]:8.2f}")
    print(f"major-axis (Alg. 1)     {major[0]:8.2f} / {major[1]:8.2f}   "
          f"ratio to baseline {major[0] / base[0]:.2f} (goal <= 3, and < 10 ms)   "
          f"parts {[len(i) for i in seg.indices]}")
    print(f"GMM k=3 (Alg. 2)        {gmm[0]:8.2f} / {gmm[1]:8.2f}   (goal < 150 ms)")
    print(f"GMM k by BIC (1..3)     {gmm_bic[0]:8.2f} / {gmm_bic[1]:8.2f}")


if __name__ == "__main__":
    main()
