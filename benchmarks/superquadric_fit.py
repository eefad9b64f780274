"""Superquadric fitting benchmark (issue 3).

A seeded set of superquadrics (scales 0.02-0.15 m, exponents 0.1-1.9, random poses) is
sampled four ways - full surface, noisy (Gaussian, sigma 1-5 % of the mean half-size),
single-view partial (the half a camera 1 m away sees), 15 % outliers (uniform in twice the
bounding box) - with 500-3000 points each. For every fit we report the volumetric IoU
with the true superquadric (Monte-Carlo inside-outside test), the symmetric Chamfer
distance between the two surfaces (mm) and the time per fit; per variant the median and
10th percentile. The in-run baseline is a plain least-squares fit of the same Eq. 19 from
the points' axis-aligned bounding box (one start, finite-difference Jacobian).

Goals (issue 3): median IoU >= 0.99 and 10th percentile >= 0.95 on every variant, median
time <= 20 ms a fit (<= 10 ms with a prior).

    .venv/bin/python benchmarks/superquadric_fit.py           # 60 shapes per variant
    .venv/bin/python benchmarks/superquadric_fit.py --quick   # 15 shapes per variant
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from graspkb.decomposition.superquadric import (
    Superquadric,
    _rot_zyx,
    fit_superquadric,
    inside_outside,
)
from graspkb.kb import constants as C

VARIANTS = ("full", "noisy", "partial", "outliers")


def random_superquadric(rng: np.random.Generator) -> Superquadric:
    return Superquadric(rng.uniform(0.02, 0.15, 3), tuple(rng.uniform(0.1, 1.9, 2)),
                        rng.uniform(-0.5, 0.5, 3), Rotation.random(random_state=rng).as_matrix())


def _normals(sq: Superquadric, pts: np.ndarray, h: float = 1e-6) -> np.ndarray:
    grads = []
    for k in range(3):
        d = np.zeros(3)
        d[k] = h * sq.scale.mean()
        grads.append(sq.inside_outside(pts + d) - sq.inside_outside(pts - d))
    return np.stack(grads, axis=1)


def sample_variant(sq: Superquadric, variant: str, rng: np.random.Generator) -> np.ndarray:
    n = int(rng.integers(500, 3001))
    seed = int(rng.integers(2**31))
    if variant == "full":
        return sq.sample_surface(n, seed)
    if variant == "noisy":
        sigma = rng.uniform(0.01, 0.05) * sq.scale.mean()
        return sq.sample_surface(n, seed) + rng.normal(0.0, sigma, (n, 3))
    if variant == "partial":
        # A convex shape seen from a camera 1 m away: the front-facing half of its surface.
        cam = sq.translation + Rotation.random(random_state=rng).apply([0.0, 0.0, 1.0])
        dense = sq.sample_surface(4 * n, seed)
        visible = np.einsum("ij,ij->i", _normals(sq, dense), cam - dense) > 0
        pts = dense[visible]
        return pts[rng.choice(len(pts), size=min(n, len(pts)), replace=False)]
    if variant == "outliers":
        n_out = int(round(0.15 * n))
        pts = sq.sample_surface(n - n_out, seed)
        centre, half = pts.mean(axis=0), np.ptp(pts, axis=0)  # twice the half-extent
        return np.vstack([pts, centre + rng.uniform(-1, 1, (n_out, 3)) * half])
    raise ValueError(variant)


def iou(a: Superquadric, b: Superquadric, rng: np.random.Generator, n: int = 40000) -> float:
    corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    boxes = np.vstack([(corners * s.scale) @ s.rotation.T + s.translation for s in (a, b)])
    lo, hi = boxes.min(axis=0), boxes.max(axis=0)
    pts = rng.uniform(lo, hi, (n, 3))
    ia, ib = a.contains(pts), b.contains(pts)
    union = np.count_nonzero(ia | ib)
    return float(np.count_nonzero(ia & ib) / union) if union else 0.0


def _one_way(a: Superquadric, b: Superquadric, n: int, dense: int) -> float:
    """Mean distance from n surface points of a to the surface of b: nearest of `dense`
    samples of b, refined to the distance to b's tangent plane there (removes most of the
    sampling floor, which would otherwise read ~1 mm for identical shapes)."""
    pa = a.sample_surface(n, 1)
    pb = b.sample_surface(dense, 2)
    normals = _normals(b, pb)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    _, idx = cKDTree(pb).query(pa)
    return float(np.abs(np.einsum("ij,ij->i", pa - pb[idx], normals[idx])).mean())


def chamfer_mm(a: Superquadric, b: Superquadric, n: int = 2000, dense: int = 20000) -> float:
    """Symmetric Chamfer distance between the two surfaces, mm (mean of both ways)."""
    return 500.0 * (_one_way(a, b, n, dense) + _one_way(b, a, n, dense))


def baseline_fit(points: np.ndarray) -> Superquadric:
    """Plain least squares of Eq. 19 from the axis-aligned bounding box, one start."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    half = np.maximum((hi - lo) / 2.0, 1e-4)

    def residuals(x: np.ndarray) -> np.ndarray:
        local = (points - x[5:8]) @ _rot_zyx(*x[8:11])[0]
        f = inside_outside(local, x[:3], x[3:5])
        return np.sqrt(np.prod(x[:3])) * (f ** x[3] - 1.0)  # Eq. 19

    x0 = np.concatenate([half, [1.0, 1.0], (lo + hi) / 2.0, np.zeros(3)])
    e_lo, e_hi = C.EPS_CONVEX_BOUNDS
    lb = np.concatenate([[1e-5] * 3, [e_lo] * 2, [-np.inf] * 6])
    ub = np.concatenate([[np.inf] * 3, [e_hi] * 2, [np.inf] * 6])
    res = least_squares(residuals, x0, bounds=(lb, ub), method="trf", max_nfev=200)
    return Superquadric.from_params(res.x)


def run(n_shapes: int, seed: int, baseline: bool = True) -> None:
    rng = np.random.default_rng(seed)
    shapes = [random_superquadric(rng) for _ in range(n_shapes)]
    methods = {
        "ours": lambda p: fit_superquadric(p),
        "ours Eq.19 only": lambda p: fit_superquadric(p, refine=None),
        "ours soft_l1": lambda p: fit_superquadric(p, loss="soft_l1"),  # + outlier filter
        "baseline bbox-LS": baseline_fit,
    }
    if not baseline:
        del methods["baseline bbox-LS"]
    print(f"{n_shapes} superquadrics per variant, seed {seed}; IoU median / p10, "
          "Chamfer median (mm), time per fit median (wall ms, process CPU ms)")
    print(f"{'variant':9s} {'method':18s} {'IoU med':>8s} {'IoU p10':>8s} "
          f"{'Chamfer':>8s} {'wall':>7s} {'cpu':>7s}")
    for variant in VARIANTS:
        vrng = np.random.default_rng([seed, VARIANTS.index(variant)])
        clouds = [sample_variant(sq, variant, vrng) for sq in shapes]
        for name, fit in methods.items():
            if name == "ours soft_l1" and variant in ("full", "partial"):
                continue
            if name == "ours Eq.19 only" and variant == "full":
                continue
            ious, chamfers, times, cpu = [], [], [], []
            mrng = np.random.default_rng(seed + 1)
            for sq, pts in zip(shapes, clouds, strict=True):
                t0, c0 = time.perf_counter(), time.process_time()
                est = fit(pts)
                times.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
                ious.append(iou(sq, est, mrng))
                chamfers.append(chamfer_mm(sq, est))
            print(f"{variant:9s} {name:18s} {np.median(ious):8.4f} "
                  f"{np.percentile(ious, 10):8.4f} {np.median(chamfers):8.2f} "
                  f"{1e3 * np.median(times):7.1f} {1e3 * np.median(cpu):7.1f}", flush=True)
    # With a prior: the priors paper's classes, 50 points, clean and noisy.
    print("\nwith a shape prior (50 points), 'full' and 'noisy' variants of prior-class shapes")
    for prior, eps in C.SQ_PRIOR_EPS.items():
        for variant in ("full", "noisy"):
            ious, times, cpu = [], [], []
            prng = np.random.default_rng([seed, 7, VARIANTS.index(variant)])
            for sq in shapes[: max(5, n_shapes // 2)]:
                true = Superquadric(sq.scale, eps, sq.translation, sq.rotation)
                pts = sample_variant(true, variant, prng)
                t0, c0 = time.perf_counter(), time.process_time()
                est = fit_superquadric(pts, prior=prior)
                times.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
                ious.append(iou(true, est, prng))
            print(f"{prior:9s} {variant:9s} IoU med {np.median(ious):.4f} p10 "
                  f"{np.percentile(ious, 10):.4f}  {1e3 * np.median(times):.1f} ms/fit wall, "
                  f"{1e3 * np.median(cpu):.1f} ms cpu", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="15 shapes per variant")
    parser.add_argument("--shapes", type=int, default=None)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--skip-baseline", action="store_true",
                        help="development runs only: the baseline fit takes 1-8 s a cloud")
    args = parser.parse_args()
    run(args.shapes or (15 if args.quick else 60), args.seed, not args.skip_baseline)


if __name__ == "__main__":
    main()
