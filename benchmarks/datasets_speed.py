"""Speed of the datasets package: objects, the virtual sensor, simulated demonstrations.

(The file is not called ``datasets.py``: run as a script it would shadow the package.)

Baseline for the sensor (in the same run): casting the same pixel rays by brute force
(Moller-Trumbore against every triangle, vectorised numpy) — what ray casting costs here,
since trimesh's ray engine needs ``rtree`` (absent) and embree is not installed. The
z-buffer rasteriser of ``datasets.sensor`` must return the same points, faster.

    .venv/bin/python benchmarks/datasets_speed.py [--quick]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from graspkb.datasets import OBJECTS, generate_demonstrations, make_object
from graspkb.datasets.sensor import render


def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def _ray_cast(mesh, origin, directions, chunk=256):
    """Nearest hit distance per ray, brute-force Moller-Trumbore; inf where none."""
    tri = mesh.triangles
    v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    out = np.full(len(directions), np.inf)
    s = origin - v0
    for lo in range(0, len(directions), chunk):
        d = directions[lo:lo + chunk, None, :]
        p = np.cross(d, e2)
        det = np.einsum("rtk,tk->rt", p, e1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            u = np.einsum("rtk,tk->rt", p, s) * inv
            q = np.cross(s, e1)
            v = np.einsum("rik,tk->rt", d, q) * inv
            t = np.einsum("tk,tk->t", e2, q)[None, :] * inv
        hit = (np.abs(det) > 1e-12) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        out[lo:lo + chunk] = np.where(hit, t, np.inf).min(axis=1)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the full demonstration set")
    args = parser.parse_args()

    t = time.perf_counter()
    objects = [make_object(name) for name in OBJECTS]
    print(f"make_object: {len(objects)} nominal objects in {time.perf_counter() - t:.2f} s")

    mug = make_object("mug")
    cloud = render(mug, noise="kinect", resolution=(352, 264))
    z_time = _best(lambda: render(mug, noise="kinect", resolution=(352, 264)), 5)
    print(f"render_cloud mug partial, kinect noise, 352x264: {len(cloud.points)} points in "
          f"{1e3 * z_time:.1f} ms (z-buffer)")
    # Baseline: the same rays (the pixels that hit) cast by brute force, on a subset.
    camera = cloud.cameras[0]
    rays = cloud.points - camera.position
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    subset = rays[:: max(1, len(rays) // 2000)]
    t = time.perf_counter()
    dist = _ray_cast(mug.mesh, camera.position, subset)
    per_ray = (time.perf_counter() - t) / len(subset)
    print(f"baseline brute-force ray casting ({len(mug.mesh.faces)} triangles): "
          f"{1e6 * per_ray:.1f} us/ray -> {per_ray * len(rays):.2f} s for the same cloud "
          f"({per_ray * len(rays) / z_time:.0f}x slower)")
    clean = render(mug, resolution=(352, 264))
    sub = clean.points[:: max(1, len(clean.points) // 2000)]
    d_ray = _ray_cast(mug.mesh, camera.position, (sub - camera.position) /
                      np.linalg.norm(sub - camera.position, axis=1, keepdims=True))
    err = np.abs(d_ray - np.linalg.norm(sub - camera.position, axis=1))
    print(f"z-buffer vs ray-cast depth on {len(sub)} noise-free points: max |diff| "
          f"{err.max():.2e} m ({np.isfinite(dist).mean():.3f} of the noisy rays hit)")
    full = _best(lambda: render(mug, view="full"), 3)
    print(f"render_cloud mug full (8 views, 160x120 each): {1e3 * full:.1f} ms")

    with tempfile.TemporaryDirectory() as tmp:
        if args.quick:
            demo = generate_demonstrations(Path(tmp) / "d", subjects=2)
        else:
            demo = generate_demonstrations(Path(tmp) / "d")
        print(f"generate_demonstrations: {demo.n_trials} trials, {demo.n_frames} frames in "
              f"{demo.seconds:.1f} s ({1e3 * demo.seconds / demo.n_trials:.1f} ms/trial)")


if __name__ == "__main__":
    main()
