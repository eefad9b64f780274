"""Write SYNTHETIC grasp records in the Yale Human Grasping Dataset's column layout.

The Yale data set is not on this machine, so the records benchmarks run on records drawn
here: a catalogue of everyday object kinds (pen, bottle, ball, lid, box, ruler, die, …),
each with a size range (cm), a mass density, a Yale ``Type`` and Feix-type preferences
loosely after the published frequencies (Bullock et al. 2013, Feix et al. 2014: medium
wrap, lateral pinch, tripod and thumb-2 finger lead; thin objects take precision and
lateral grasps, thick ones power wraps, spheres sphere grasps, flat ones disk and pinch
grasps). Each object instance draws its own preferences around its kind's (Dirichlet), so
objects of a kind differ; each task shifts them (pouring: power wraps; writing: the
writing tripod). About 1 % of rows are ``platform`` (no Feix type). A ``Source`` column
says "synthetic" (the agreement benchmark prints it). NONE OF IT IS HUMAN DATA: figures
computed on these records say how graspkb's learning and benchmark behave, not how far
any knowledge base agrees with people.

    .venv/bin/python benchmarks/make_records.py /tmp/records_yale.csv --records 100000
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

# kind: Type, (a, b, c) ranges in cm (b, c as fractions of a when below 1.0 is not used:
# plain cm), density g/cm^3, grasp weights by Yale name, tasks (text, group, weight)
_KINDS = {
    "pen": ("cylinder", ((12, 18), (0.7, 1.3), None), 0.6,
            {"writing tripod": 4, "lateral tripod": 2, "tripod": 3, "thumb-2 finger": 3,
             "thumb-index finger": 2, "small diameter": 1, "index finger extension": 1},
            (("writing", "writing", 3), ("pick up pen", "pick up", 2),
             ("put pen in holder", "place", 2), ("click pen", "press", 1))),
    "bottle": ("cylinder", ((15, 30), (5, 9), None), 0.4,
               {"medium wrap": 6, "large diameter": 3, "thumb-4 finger": 2,
                "power sphere": 1, "precision disk": 1, "thumb-3 finger": 1},
               (("pour water", "pour", 3), ("pick up bottle", "pick up", 2),
                ("place bottle on shelf", "place", 2), ("open cap", "open", 2))),
    "mug": ("cylinder", ((8, 12), (7, 10), None), 0.5,
            {"medium wrap": 4, "large diameter": 2, "fixed hook": 2, "thumb-4 finger": 2,
             "tripod": 1, "quadpod": 1},
            (("pour coffee", "pour", 2), ("drink from mug", "drink", 3),
             ("put mug in sink", "place", 2), ("lift mug", "pick up", 1))),
    "handle": ("cylinder", ((20, 40), (2, 3.5), None), 0.5,
               {"small diameter": 4, "medium wrap": 3, "index finger extension": 3,
                "adducted thumb": 2, "light tool": 2},
               (("sweep floor", "sweep", 2), ("cut bread", "cut", 2), ("hammer nail", "hit",
                                                                      1),
                ("pick up tool", "pick up", 2), ("hang tool", "place", 1))),
    "ball": ("sphere", ((4, 10), None, None), 0.3,
             {"power sphere": 4, "precision sphere": 3, "sphere-4 finger": 2,
              "sphere-3 finger": 2, "tripod": 1, "quadpod": 2},
             (("throw ball", "throw", 2), ("pick up ball", "pick up", 3),
              ("place ball in bowl", "place", 2), ("peel orange", "peel", 1))),
    "lid": ("disk", ((4, 12), None, (0.3, 1.5)), 0.7,
            {"precision disk": 5, "power disk": 2, "thumb-2 finger": 2,
             "thumb-index finger": 1, "lateral pinch": 2, "tip pinch": 1},
            (("open jar", "open", 3), ("pick up lid", "pick up", 2),
             ("put lid on pot", "place", 2))),
    "plate": ("disk", ((15, 28), None, (1.0, 3.0)), 0.8,
              {"lateral pinch": 3, "thumb-4 finger": 3, "power disk": 2, "platform": 1,
               "palmar": 1, "precision disk": 1},
              (("carry plate", "carry", 2), ("place plate on table", "place", 3),
               ("pick up plate", "pick up", 2), ("wash plate", "wash", 1))),
    "box": ("short prism", ((10, 25), (6, 18), (2, 8)), 0.3,
            {"thumb-4 finger": 3, "thumb-3 finger": 3, "thumb-2 finger": 2, "palmar": 1,
             "lateral pinch": 1, "large diameter": 1, "medium wrap": 1},
            (("pick up box", "pick up", 3), ("put box on shelf", "place", 3),
             ("open box", "open", 1), ("pour cereal", "pour", 1))),
    "phone": ("short prism", ((11, 16), (5.5, 8), (0.7, 1.2)), 1.2,
              {"thumb-4 finger": 2, "lateral pinch": 2, "thumb-3 finger": 2,
               "medium wrap": 2, "adducted thumb": 1, "palmar": 1},
              (("type message", "type", 3), ("pick up phone", "pick up", 2),
               ("place phone on desk", "place", 2))),
    "ruler": ("long prism", ((15, 40), (1.5, 4), (0.1, 0.5)), 0.9,
              {"lateral pinch": 4, "thumb-2 finger": 3, "thumb-index finger": 2,
               "lateral tripod": 1, "adducted thumb": 1, "tip pinch": 1},
              (("measure", "measure", 2), ("pick up ruler", "pick up", 2),
               ("put ruler in drawer", "place", 2))),
    "key": ("long prism", ((4, 7), (1.5, 2.5), (0.2, 0.3)), 7.0,
            {"lateral pinch": 6, "thumb-index finger": 2, "tip pinch": 2,
             "lateral tripod": 1},
            (("unlock door", "turn", 3), ("pick up key", "pick up", 2),
             ("hang key", "place", 1))),
    "die": ("cubic", ((1.2, 6), None, None), 0.8,
            {"tripod": 3, "thumb-index finger": 2, "tip pinch": 2, "quadpod": 2,
             "thumb-2 finger": 2, "power sphere": 1},
            (("roll die", "throw", 2), ("pick up die", "pick up", 3),
             ("place die on board", "place", 2))),
    "toy": ("irregular", ((5, 15), (3, 10), (2, 8)), 0.4,
            {"medium wrap": 2, "power sphere": 2, "tripod": 2, "thumb-3 finger": 2,
             "lateral pinch": 1},
            (("play with toy", "play", 2), ("pick up toy", "pick up", 2),
             ("put toy in box", "place", 2))),
}
_POWER = {"medium wrap", "large diameter", "small diameter", "power sphere", "power disk",
          "adducted thumb", "light tool", "fixed hook", "palmar", "index finger extension",
          "sphere-4 finger", "sphere-3 finger", "extension type", "ring"}
_SIDE = {"lateral pinch", "lateral tripod", "writing tripod", "adduction", "stick",
         "ventral", "tripod variation"}
_GROUPS = ("Power", "Precision", "Intermediate")
_SOURCE = "synthetic (benchmarks/make_records.py)"
_HEADER = ("Object,A,B,C,GraspedDimension,Rigidity,Roundness,Mass,Shape,Type,Task,Force,"
           "Constraint,Class,Duration,OppType,PIP,Grasp,Grasp_group,Task_group").split(",")


def _zingg(a: float, b: float, c: float) -> str:
    flat, long = c / b < 2 / 3, b / a < 2 / 3
    return {(False, False): "equant", (False, True): "prolate", (True, False): "oblate",
            (True, True): "bladed"}[(flat, long)]


def _object(kind: str, rng: np.random.Generator) -> tuple[float, float, float]:
    type_, (ra, rb, rc), *_ = _KINDS[kind]
    a = rng.uniform(*ra)
    if type_ in ("sphere", "cubic"):
        b, c = a * rng.uniform(0.9, 1.0), a * rng.uniform(0.85, 0.95)
    elif type_ == "disk":
        b, c = a * rng.uniform(0.97, 1.0), rng.uniform(*rc)
    elif type_ == "cylinder":
        b = min(rng.uniform(*rb), a)
        c = b * rng.uniform(0.97, 1.0)
    else:
        b = min(rng.uniform(*rb), a)
        c = min(rng.uniform(*rc), b)
    a, b, c = sorted((a, b, c), reverse=True)
    return round(a, 1), round(b, 1), max(round(c, 1), 0.1)


def _grasped(grasp: str, type_: str) -> str:
    if grasp in ("power sphere", "precision sphere", "sphere-4 finger", "sphere-3 finger"):
        return "a/b/c" if type_ in ("sphere", "cubic") else "b/c"
    if type_ == "disk":
        return "c" if grasp in ("lateral pinch", "thumb-2 finger", "thumb-index finger",
                                "tip pinch", "thumb-4 finger") else "a/b"
    if type_ in ("cylinder",):
        return "b/c"
    if type_ == "cubic":
        return "a/b" if grasp == "tripod" else "b/c"
    return "c" if grasp in ("lateral pinch", "thumb-index finger", "tip pinch") else "b"


def _task_shift(group: str, weights: dict[str, float]) -> dict[str, float]:
    out = dict(weights)
    for g in out:
        if group == "pour" and g in _POWER:
            out[g] *= 2.5
        elif group == "place" and g not in _POWER:
            out[g] *= 1.5
        elif group == "writing" and g == "writing tripod":
            out[g] *= 4.0
    return out


def make_records(n_records: int, n_objects: int = 400, seed: int = 0) -> list[list]:
    """Rows of the Yale layout (strings and numbers), ``n_records`` of ``n_objects``."""
    rng = np.random.default_rng(seed)
    kinds = list(_KINDS)
    objects = []
    for i in range(n_objects):
        kind = kinds[i % len(kinds)]
        type_, _, density, weights, tasks = _KINDS[kind]
        a, b, c = _object(kind, rng)
        names = list(weights)
        prefs = rng.dirichlet(np.array([weights[g] for g in names], dtype=float) * 3.0)
        vol = a * b * c * (0.52 if type_ == "sphere" else 0.78 if type_ in (
            "cylinder", "disk") else 1.0)
        objects.append((f"{kind}_{i:03d}", kind, type_, a, b, c,
                        round(vol * density, 1), dict(zip(names, prefs, strict=True)),
                        tasks))
    rows = []
    which = rng.integers(0, n_objects, size=n_records)
    for k in which:
        name, kind, type_, a, b, c, mass, prefs, tasks = objects[k]
        tw = np.array([t[2] for t in tasks], dtype=float)
        text, group, _ = tasks[rng.choice(len(tasks), p=tw / tw.sum())]
        w = _task_shift(group, prefs)
        if rng.random() < 0.01:
            g = "platform"
        else:
            names = list(w)
            p = np.array([w[x] for x in names])
            g = names[rng.choice(len(names), p=p / p.sum())]
        cls = ("Power" if g in _POWER else "Intermediate" if g in _SIDE
               else "Precision") if g != "platform" else "Power"
        opp = "Side" if g in _SIDE else "Palm" if g in _POWER else "Pad"
        row = [name, a, b, c, _grasped(g, type_), "rigid",
               "a" if type_ in ("cylinder", "sphere", "disk") else "n", mass,
               _zingg(a, b, c), type_, text, "interaction", "uur", "use",
               round(float(rng.gamma(2.0, 5.0)), 1), opp, cls, g, f"{cls} {opp}", group]
        row += [int(cls == grp) for grp in _GROUPS]
        rows.append([*row, _SOURCE])
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("output", type=Path, help="CSV file to write")
    parser.add_argument("--records", type=int, default=5000)
    parser.add_argument("--objects", type=int, default=400)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rows = make_records(args.records, args.objects, args.seed)
    with args.output.open("w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow([*_HEADER, *_GROUPS, "Source"])
        out.writerows(rows)
    print(f"wrote {len(rows)} SYNTHETIC records of {args.objects} objects (Yale layout) to "
          f"{args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
