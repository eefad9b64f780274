"""Benchmark of `learning.learn` on 1 000 000 tracker frames, and of one KB `infer` call.

Generates ~4 000 synthetic demonstration trials (250 frames at 100 Hz each) of a hand
grasping three object models, writes them as one Parquet log, and times

* ``pandas.read_parquet`` of the file (the in-run baseline: the bare cost of the bytes),
* ``learning.learn`` of the same file into a fresh knowledge base (goal < 10 s),
* one ``KnowledgeBase.infer`` call on an open knowledge base (goal < 1 ms).

The generator is vectorised numpy (no per-frame loop). It uses ``datasets.demos`` when
that module is present and ``--generator datasets`` is asked for; by default the built-in
one, whose fingertips sit on the models' surfaces so contacts land on known parts.

Run: ``.venv/bin/python benchmarks/learning.py`` (``--quick``: 100 000 frames).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

# Run as a script, this file's folder comes first on sys.path and its name, learning.py,
# would shadow the `learning` package; drop that entry (nothing else is imported from it).
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from graspkb.kb.vocabulary import FINGERS, TASKS  # noqa: E402

HALF_WIDTH = 0.03  # m: contact surfaces at x = ±3 cm for every model below
GRASP_SPREAD = {"g1": 0.010, "g3": 0.02, "g9": 0.035, "g13": 0.05, "g27": 0.065, "g31": 0.08}


def write_models(folder: Path) -> list[str]:
    import trimesh

    folder.mkdir(parents=True, exist_ok=True)
    trimesh.creation.cylinder(radius=HALF_WIDTH, height=0.2, sections=64).export(
        folder / "bottle.obj")
    trimesh.creation.box(extents=(2 * HALF_WIDTH, 0.1, 0.16)).export(folder / "carton.obj")
    trimesh.creation.cylinder(radius=HALF_WIDTH, height=0.12, sections=64).export(
        folder / "cylinder.obj")
    return ["bottle", "carton", "cylinder"]


def _euler(mats: np.ndarray) -> np.ndarray:
    """(n, 3, 3) -> (n, 3) roll, pitch, yaw (intrinsic ZYX)."""
    ypr = Rotation.from_matrix(mats).as_euler("ZYX")
    return ypr[:, ::-1]


def generate(n_trials: int, frames: int, objects: list[str], seed: int = 0) -> pd.DataFrame:
    """Synthetic demonstrations, one row per frame (DESIGN.md log format)."""
    rng = np.random.default_rng(seed)
    n = n_trials * frames
    grasps = np.array(list(GRASP_SPREAD))
    g = rng.integers(len(grasps), size=n_trials)
    spread = np.array(list(GRASP_SPREAD.values()))[g]
    z = rng.choice([0.06, 0.0, -0.06], size=n_trials) * rng.uniform(0.8, 1.0, n_trials)
    obj = np.array(objects)[rng.integers(len(objects), size=n_trials)]
    yaw_o = rng.uniform(-np.pi, np.pi, n_trials)
    pos_o = np.c_[rng.uniform(0.3, 0.7, n_trials), rng.uniform(-0.2, 0.2, n_trials),
                  np.full(n_trials, 0.1)]
    r_o = Rotation.from_euler("z", yaw_o[:, None]).as_matrix()  # (T, 3, 3)
    # Object-frame fingertips (T, 5, 3): thumb and index on the x = ±3 cm faces, middle
    # beside the index, ring and little further by the grasp's spread.
    tips = np.zeros((n_trials, 5, 3))
    tips[:, 0] = np.c_[np.full(n_trials, HALF_WIDTH), np.zeros(n_trials), z]
    tips[:, 1] = np.c_[np.full(n_trials, -HALF_WIDTH), np.zeros(n_trials), z]
    tips[:, 2] = np.c_[np.full(n_trials, -HALF_WIDTH), np.full(n_trials, 0.015), z]
    tips[:, 3] = np.c_[-HALF_WIDTH - spread, 0.02 + spread, z - spread / 2]
    tips[:, 4] = np.c_[-HALF_WIDTH - 1.5 * spread, 0.04 + spread, z - spread]
    # Per-frame tracker jitter of 1 mm (the hand holds still during the grasp).
    noise = rng.normal(0.0, 0.001, (n_trials, frames, 5, 3))
    tips_t = (np.einsum("tij,tkj->tki", r_o, tips)[:, None] + pos_o[:, None, None] + noise)
    # Wrist 12 cm out along the object's +x, turned to face it.
    wrist_o = np.c_[np.full(n_trials, 0.12), np.zeros(n_trials), z]
    wrist_t = np.einsum("tij,tj->ti", r_o, wrist_o) + pos_o
    r_w = Rotation.from_euler("ZYX", np.c_[yaw_o + np.pi, np.zeros(n_trials),
                                           rng.uniform(-0.3, 0.3, n_trials)]).as_matrix()
    t = np.tile(np.arange(frames) / 100.0, n_trials)
    touch = np.zeros(frames)
    touch[frames // 5: 4 * frames // 5] = 2.0
    cols: dict[str, np.ndarray] = {
        "trial": np.repeat(np.arange(n_trials), frames),
        "subject": np.repeat(np.array([f"s{i}" for i in rng.integers(10, size=n_trials)]),
                             frames),
        "object": np.repeat(obj, frames),
        "task": np.repeat(np.array(TASKS)[rng.integers(len(TASKS), size=n_trials)], frames),
        "t": t,
    }
    rep = np.repeat
    w_rpy = _euler(r_w)
    for k, c in enumerate("xyz"):
        cols[f"wrist_{c}"] = rep(wrist_t[:, k], frames)
    for k, c in enumerate(("roll", "pitch", "yaw")):
        cols[f"wrist_{c}"] = rep(w_rpy[:, k], frames)
    for i, f in enumerate(FINGERS):
        for k, c in enumerate("xyz"):
            cols[f"{f}_{c}"] = tips_t[:, :, i, k].ravel()
        for k, c in enumerate(("roll", "pitch", "yaw")):
            cols[f"{f}_{c}"] = rep(w_rpy[:, k], frames)
        cols[f"{f}_force"] = np.tile(touch if i < 3 else np.zeros(frames), n_trials)
    o_rpy = _euler(r_o)
    for k, c in enumerate("xyz"):
        cols[f"object_{c}"] = rep(pos_o[:, k], frames)
    for k, c in enumerate(("roll", "pitch", "yaw")):
        cols[f"object_{c}"] = rep(o_rpy[:, k], frames)
    label = np.where(rng.random(n_trials) < 0.5, grasps[g], None)
    cols["grasp"] = rep(label, frames)
    frame = pd.DataFrame(cols)
    assert len(frame) == n
    return frame


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="100 000 frames")
    parser.add_argument("--frames", type=int, default=250, help="frames per trial")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    total = 100_000 if args.quick else 1_000_000
    n_trials = total // args.frames

    from graspkb.kb import KnowledgeBase
    from graspkb.learning import learn

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        objects = write_models(tmp / "models")
        t0 = time.perf_counter()
        frame = generate(n_trials, args.frames, objects, seed=args.seed)
        log = tmp / "demos.parquet"
        frame.to_parquet(log)
        print(f"generated {len(frame):,} frames, {n_trials:,} trials in "
              f"{time.perf_counter() - t0:.2f} s ({log.stat().st_size / 1e6:.1f} MB parquet)")
        del frame

        t0 = time.perf_counter()
        pd.read_parquet(log)
        t_read = time.perf_counter() - t0
        print(f"baseline pandas.read_parquet: {t_read:.3f} s")

        # Decomposing the three models happens once per object; time it apart, as a
        # cold learn pays it and a warm one (cached models) does not.
        t0 = time.perf_counter()
        summary = learn([log], tmp / "models", tmp / "kb.sqlite")
        t_learn = time.perf_counter() - t0
        print(summary.format())
        print(f"learn (cold, decomposes {len(objects)} models): {t_learn:.3f} s  "
              f"= {t_learn / t_read:.1f} x read_parquet  (goal < 10 s)")
        t0 = time.perf_counter()
        learn([log], tmp / "models", tmp / "kb2.sqlite")
        t_warm = time.perf_counter() - t0
        print(f"learn (warm, models cached):         {t_warm:.3f} s  "
              f"= {t_warm / t_read:.1f} x read_parquet")

        with KnowledgeBase.open(tmp / "kb.sqlite") as kb:
            kb.infer(["cylinder", "cylinder", "box"], task="pick_pour", vertical=True)  # warm
            n_calls = 2000
            t0 = time.perf_counter()
            for _ in range(n_calls):
                kb.infer(["cylinder", "cylinder", "box"], task="pick_pour", vertical=True,
                         object_name="bottle")
            t_infer = (time.perf_counter() - t0) / n_calls
        print(f"one infer call on an open KB: {t_infer * 1e3:.3f} ms (goal < 1 ms)")


if __name__ == "__main__":
    main()
