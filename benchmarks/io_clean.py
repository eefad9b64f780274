"""Benchmark: load a 200 000-point binary PLY (with colour) and clean it.

Writes a tabletop scene (a 0.8 m x 0.6 m table with 1.5 mm depth noise and a box on it) as
a binary little-endian PLY with float xyz and uchar rgb, then times, as medians of several
runs on the warm file cache:

- the baseline: a bare ``numpy.fromfile`` of the same bytes;
- ``decomposition.load_cloud`` (goal: within 3x the baseline);
- load + clean: ``load_cloud`` then ``clean_cloud(voxel=0.003, table=True)`` (goal: under
  150 ms).

Each figure is given with OpenBLAS at its default thread count and at one thread: the
matrix products of the plane fit are n x 3, too thin for threads to pay, and on a machine
shared with other jobs waiting for a second thread can cost milliseconds per product.

Run: ``.venv/bin/python benchmarks/io_clean.py [--points N] [--runs R]``.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from graspkb.decomposition.cleaning import clean_cloud
from graspkb.decomposition.io import load_cloud, save_cloud


def make_scene(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    n_box = n // 5
    n_table = n - n_box
    table = np.column_stack([rng.uniform([-0.4, -0.3], [0.4, 0.3], (n_table, 2)),
                             rng.normal(0.0, 0.0015, n_table)])
    lo, hi = np.array([-0.05, -0.04, 0.0]), np.array([0.05, 0.04, 0.12])
    box = rng.uniform(lo, hi, (n_box, 3))
    axis = rng.integers(0, 3, n_box)
    side = rng.integers(0, 2, n_box).astype(bool)
    box[np.arange(n_box), axis] = np.where(side, hi[axis], lo[axis])
    box[:, 2] = np.maximum(box[:, 2], 0.002)  # the bottom face rests on the table
    points = np.vstack([table, box]) + [0.1, 0.0, 0.0]
    colors = np.vstack([np.tile([150, 120, 90], (n_table, 1)),
                        np.tile([200, 30, 30], (n_box, 1))]).astype(np.uint8)
    return points, colors


@contextlib.contextmanager
def _blas_threads(limit: int | None):
    if limit is None:
        yield
        return
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # comes with scikit-learn; without it, keep the default
        yield
        return
    with threadpool_limits(limits=limit, user_api="blas"):
        yield


def median_time(func, runs: int) -> tuple[float, float]:
    """Median wall time and median CPU time of this process (s). CPU time is what a busy
    shared machine does not inflate (except for threads spinning)."""
    func()  # warm-up (file cache, imports)
    wall, cpu = [], []
    for _ in range(runs):
        start, start_cpu = time.perf_counter(), time.process_time()
        func()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return statistics.median(wall), statistics.median(cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=200_000)
    parser.add_argument("--runs", type=int, default=15)
    args = parser.parse_args()

    points, colors = make_scene(args.points)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.ply"
        save_cloud(path, points, colors)
        size = path.stat().st_size

        def load_and_clean():
            pts, cols = load_cloud(path)
            return clean_cloud(pts, cols, voxel=0.003, table=True)

        print(f"file: {args.points} points, binary PLY with colour, {size / 1e6:.2f} MB; "
              f"median of {args.runs} runs")
        # The products here are tall and thin (n x 3): on a busy machine OpenBLAS threads
        # only add scheduling latency, so both settings are reported.
        for label, threads in (("BLAS threads: default", None), ("BLAS threads: 1", 1)):
            with _blas_threads(threads):
                bare = median_time(lambda: np.fromfile(path, dtype=np.uint8), args.runs)
                load = median_time(lambda: load_cloud(path), args.runs)
                total = median_time(load_and_clean, args.runs)
            print(f"{label}                  wall ms    cpu ms")
            print(f"  bare numpy.fromfile (baseline): {bare[0] * 1e3:8.2f}  {bare[1] * 1e3:8.2f}")
            print(f"  load_cloud:                     {load[0] * 1e3:8.2f}  {load[1] * 1e3:8.2f}"
                  f"   ratio {load[0] / bare[0]:5.2f}x wall, {load[1] / bare[1]:5.2f}x cpu "
                  "(goal <= 3x)")
            print(f"  load + voxel 3 mm + table:      {total[0] * 1e3:8.2f}  "
                  f"{total[1] * 1e3:8.2f}   (goal < 150 ms)")
        result = load_and_clean()

    kept = len(result.points)
    for step in result.steps:
        print(f"  {step.name:<11} {step.n_before:>7} -> {step.n_after:>7}")
    # Check of the answer: the true table is z = 0 and the box spans x 0.05..0.15 m.
    angle = np.degrees(np.arccos(min(1.0, abs(result.plane[2]))))
    in_box = np.all((result.points >= [0.05 - 1e-3, -0.04 - 1e-3, 0.0])
                    & (result.points <= [0.15 + 1e-3, 0.04 + 1e-3, 0.12 + 1e-3]), axis=1)
    print(f"kept {kept} points, {in_box.mean():.1%} inside the box; table plane "
          f"{angle:.3f} deg from z, offset {abs(result.plane[3]) * 1e3:.2f} mm")


if __name__ == "__main__":
    main()
