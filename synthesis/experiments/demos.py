"""Simulated human grasp demonstrations: a documented generative model of how people grasp.

The model reproduces the shape of the core paper's human study (Section 4) so that the
learning code can be run, and checked, without a lab:

**Subjects.** ``subjects`` right-handed people (the paper's 10: 9 men, 1 woman, 22-33
years). Each has a hand size (the five-finger model of :mod:`synthesis.hand` scaled by
``N(1, 0.05)``, clipped to 0.88-1.12) and their own preferences: every preference table
below is, for that subject, a draw from a Dirichlet distribution centred on the table
(concentration :data:`SUBJECT_CONCENTRATION`). The Dirichlet mean is the table itself, so
pooled over subjects the trials follow the table exactly: the tables are the ground truth
learning must recover.

**Shape study** (core Section 4.5, Figs. 18-19). Each subject demonstrates grasps on the 13
primitive shapes (objects named by primitive id, ``models/<primitive>.obj`` superquadric
meshes): per subject and primitive 1 to 10 demonstrations, 510 for 10 subjects, each grasp
type drawn from the subject's ``P(G | Q)``, the shape picked up by its middle and lifted
(logged with task ``pick_lift``, :data:`SHAPE_STUDY_TASK`). The tables give cylinder, box,
cube, cuboid and sphere the most grasp types and make g27 quadpod, g13 precision sphere,
g1 large diameter, g3 medium wrap and g31 ring the most frequent grasps, as the paper
reports.

**Task study** (core Section 4.4, Figs. 16-17). Each subject performs pick_place, pick_lift
and pick_pour once per everyday object of :mod:`datasets.objects` per session: the region
held is drawn from ``P(region | task, object)`` (the object's ``part_preferences``), the grasp
type from ``P(G | task, object, region)``: the object's ``grasp_preferences`` for that region,
reweighted by grasp class for the task (:data:`TASK_CLASS_WEIGHT`: pouring favours power
grasps, placing precision ones).

**Questionnaire** (core Section 4.3, Figs. 12-13). Every subject answers all 78 pairs of
primitives. A Thurstone (case V) model: primitive q has a latent graspability
:data:`GRASPABILITY` ``s_q``; a subject perceives ``s_q + N(0, sigma_s)`` (fixed for that
subject) and each answer adds ``N(0, sigma_a)`` per shape, so that
``P(a chosen over b) = Phi((s_a - s_b) / sqrt(2 sigma_s^2 + 2 sigma_a^2))`` pooled over
subjects — the ground-truth pair table.

**Trials** are tracker frames and tactile forces simulated by :mod:`datasets.demo_trial`
(reach, closing along the hand model's synergy, the task's motion, release; tracker and
tactile noise); the output folder's manifest and what ``overwrite`` may replace are
:mod:`datasets.demo_set`'s.

Outputs of :func:`generate_demonstrations` in ``out_dir``: ``logs/shape_study.parquet`` and
``logs/task_study.parquet`` (the DESIGN.md log columns, with ``grasp`` and ``region``),
``trials.csv`` (one row per trial: what was drawn, and ``log``, the log file that holds it,
relative to ``out_dir``), ``questionnaire.csv``, ``models/`` (the
everyday objects and the 13 primitives, each in its own frame: origin at the surface
centroid, upright, z up), ``ground_truth.json`` (the generating tables) and
``graspkb_demo_set.json`` (written first: the files of the set, what ``overwrite`` may
delete).
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.stats import norm

from graspkb.datasets import _geometry as geo
from graspkb.datasets.demo_set import (
    DEMO_MANIFEST,
    demo_set_contents,
    planned_files,
    prepare_demo_folder,
)
from graspkb.datasets.objects import OBJECTS, EverydayObject, check_object_name, make_object
from graspkb.kb import constants
from graspkb.kb.files import atomic_write
from graspkb.kb.vocabulary import FINGERS, GRASP_IDS, PRIMITIVE_IDS, TASKS, grasp, primitive
from graspkb.synthesis.experiments.demo_trial import (
    TRACKER_ANGLE_SIGMA,
    TRACKER_POSITION_SIGMA,
    DemoModel,
    Draw,
    Subject,
    demo_model,
    simulate_trial,
)
from graspkb.synthesis.hand import HandModel

__all__ = [
    "GRASPABILITY",
    "SHAPE_GRASPS",
    "SHAPE_STUDY_DEMOS",
    "TASK_CLASS_WEIGHT",
    "DEMO_MANIFEST",
    "DemoSet",
    "demo_set_contents",
    "generate_demonstrations",
    "log_columns",
    "primitive_mesh",
    "task_grasp_table",
]

logger = logging.getLogger(__name__)

# --------------------------------------------------------------------------- the tables

# P(G | Q) of the shape study (core Figs. 18-19): per primitive 1-10 grasp types.
SHAPE_GRASPS: dict[str, dict[str, float]] = {
    "cylinder": {"g3": 0.20, "g1": 0.18, "g27": 0.12, "g13": 0.10, "g2": 0.10, "g31": 0.08,
                 "g14": 0.07, "g4": 0.06, "g6": 0.05, "g12": 0.04},
    "box": {"g27": 0.18, "g6": 0.14, "g3": 0.12, "g1": 0.12, "g13": 0.10, "g22": 0.10,
            "g31": 0.08, "g7": 0.06, "g30": 0.05, "g9": 0.05},
    "cube": {"g27": 0.22, "g13": 0.18, "g1": 0.10, "g14": 0.10, "g7": 0.10, "g31": 0.10,
             "g26": 0.08, "g9": 0.07, "g3": 0.05},
    "cuboid": {"g27": 0.20, "g3": 0.16, "g13": 0.14, "g1": 0.12, "g31": 0.10, "g6": 0.10,
               "g2": 0.08, "g22": 0.05, "g14": 0.05},
    "sphere": {"g13": 0.30, "g11": 0.18, "g27": 0.15, "g26": 0.12, "g1": 0.10, "g28": 0.08,
               "g14": 0.04, "g31": 0.03},
    "rounded_box": {"g27": 0.25, "g13": 0.20, "g3": 0.20, "g1": 0.15, "g31": 0.10, "g6": 0.10},
    "ellipsoid": {"g13": 0.25, "g27": 0.20, "g11": 0.15, "g1": 0.15, "g3": 0.15, "g31": 0.10},
    "octahedron": {"g27": 0.35, "g13": 0.30, "g14": 0.20, "g31": 0.15},
    "rounded_spinning_top": {"g13": 0.35, "g27": 0.30, "g1": 0.20, "g31": 0.15},
    "squared_spinning_top": {"g27": 0.40, "g3": 0.30, "g1": 0.30},
    "star_spinning_top": {"g27": 0.60, "g14": 0.40},
    "spherical_arch": {"g31": 0.35, "g15": 0.35, "g27": 0.30},
    "butterfly": {"g27": 1.0},
}
# Demonstrations per primitive in the paper-sized study (10 subjects): 510 in all.
SHAPE_STUDY_DEMOS: dict[str, int] = {
    "cylinder": 62, "box": 56, "cube": 52, "cuboid": 48, "sphere": 46, "rounded_box": 40,
    "ellipsoid": 38, "octahedron": 30, "rounded_spinning_top": 30, "squared_spinning_top": 28,
    "star_spinning_top": 26, "spherical_arch": 28, "butterfly": 26,
}
PAPER_SUBJECTS = 10
# The subjects picked each shape up to show a grasp: the shape study's task label (logs
# need one; its region and grasp tables are those of the shape study, not the task study).
SHAPE_STUDY_TASK = "pick_lift"

# Sizes of the primitive shapes shown to the subjects: superquadric semi-axes (m).
PRIMITIVE_SCALES: dict[str, tuple[float, float, float]] = {
    # a3 (vertical) exceeds a1 and a2 by >= 10 % so Eq. 2 picks z without a tie; the
    # "alike" shapes stay alike (max / min <= 1.2).
    "box": (0.035, 0.025, 0.05), "cuboid": (0.025, 0.025, 0.05), "cube": (0.033, 0.033, 0.037),
    "rounded_box": (0.035, 0.028, 0.045), "cylinder": (0.03, 0.03, 0.06),
    "ellipsoid": (0.035, 0.028, 0.05), "sphere": (0.036, 0.036, 0.04),
    "octahedron": (0.04, 0.04, 0.046), "rounded_spinning_top": (0.04, 0.04, 0.046),
    "squared_spinning_top": (0.04, 0.04, 0.046), "star_spinning_top": (0.045, 0.045, 0.052),
    "spherical_arch": (0.04, 0.04, 0.046), "butterfly": (0.04, 0.04, 0.046),
}

# Latent graspability of each primitive (Thurstone scale; questionnaire of core Sec. 4.3):
# shapes that are "easier to grasp or could be grasped in more different ways" score higher.
GRASPABILITY: dict[str, float] = {
    "cylinder": 1.0, "box": 0.85, "cuboid": 0.8, "cube": 0.7, "sphere": 0.65,
    "rounded_box": 0.6, "ellipsoid": 0.55, "rounded_spinning_top": 0.2,
    "squared_spinning_top": 0.15, "octahedron": 0.1, "spherical_arch": 0.05,
    "star_spinning_top": -0.2, "butterfly": -0.3,
}
GRASPABILITY_SUBJECT_SIGMA = 0.15  # sigma_s: a subject's own view of the scale
GRASPABILITY_ANSWER_SIGMA = 0.2  # sigma_a: per-answer noise

# Grasp-class weights per task (multiplied into the region's grasp table, renormalised).
TASK_CLASS_WEIGHT: dict[str, dict[str, float]] = {
    "pick_place": {"power": 1.0, "intermediate": 1.0, "precision": 1.5},
    "pick_lift": {"power": 1.3, "intermediate": 1.0, "precision": 1.0},
    "pick_pour": {"power": 2.0, "intermediate": 1.0, "precision": 0.5},
}

SUBJECT_CONCENTRATION = 40.0  # Dirichlet concentration of a subject's tables
HAND_SCALE_SIGMA = 0.05
HAND_SCALE_RANGE = (0.88, 1.12)


def log_columns() -> list[str]:
    """The log columns of DESIGN.md, in order (``grasp`` and ``region`` last).

    Returns
    -------
    list of str
        ``trial, subject, object, task, t``, then per sensor (wrist, the five fingers)
        ``x, y, z`` (m), ``roll, pitch, yaw`` (rad) and for the fingers ``force`` (N),
        then the object's pose, ``grasp`` and ``region``.
    """
    cols = ["trial", "subject", "object", "task", "t"]
    for prefix in ("wrist", *FINGERS):
        cols += [f"{prefix}_{s}" for s in ("x", "y", "z", "roll", "pitch", "yaw")]
        if prefix != "wrist":
            cols.append(f"{prefix}_force")
    cols += [f"object_{s}" for s in ("x", "y", "z", "roll", "pitch", "yaw")]
    return cols + ["grasp", "region"]


def primitive_mesh(primitive_id: str) -> trimesh.Trimesh:
    """The shape shown to the subjects for a primitive: its prototype superquadric, centred.

    Parameters
    ----------
    primitive_id : str
        One of the 13 primitives (``"cylinder"`` …).

    Returns
    -------
    trimesh.Trimesh
        Semi-axes :data:`PRIMITIVE_SCALES`, m.
    """
    p = primitive(primitive_id)
    return geo.superquadric_mesh(PRIMITIVE_SCALES[p.id], p.eps)


@dataclass(frozen=True)
class Trial:
    """What was drawn for one trial (a row of ``trials.csv``).

    Attributes
    ----------
    trial : int
    subject, object, task, grasp, region, approach : str
    aperture : float
        Width grasped across, m.
    d_v : float
        Eq. 25 of the noise-free stable grasp, m².
    """

    trial: int
    subject: str
    object: str
    task: str
    grasp: str
    region: str
    approach: str
    aperture: float
    d_v: float


# --------------------------------------------------------------------------- studies


def _subject_table(table: dict[str, float], rng: np.random.Generator) -> dict[str, float]:
    keys = list(table)
    p = np.array([table[k] for k in keys], dtype=float)
    p = p / p.sum()
    if len(keys) == 1:
        return {keys[0]: 1.0}
    draw = rng.dirichlet(SUBJECT_CONCENTRATION * p)
    return dict(zip(keys, draw, strict=True))


def _choice(table: dict[str, float], rng: np.random.Generator) -> str:
    keys = list(table)
    p = np.array([table[k] for k in keys], dtype=float)
    return keys[int(rng.choice(len(keys), p=p / p.sum()))]


def _shape_allocation(subjects: int, rng: np.random.Generator) -> dict[str, NDArray]:
    """Demonstrations per (primitive, subject): 1..10 each, paper totals scaled."""
    out = {}
    for prim, total10 in SHAPE_STUDY_DEMOS.items():
        total = int(round(total10 * subjects / PAPER_SUBJECTS))
        total = int(np.clip(total, subjects, 10 * subjects))
        counts = np.ones(subjects, dtype=int)
        for _ in range(total - subjects):
            open_ = np.flatnonzero(counts < 10)
            counts[rng.choice(open_)] += 1
        out[prim] = counts
    return out


def task_grasp_table(obj: EverydayObject, task: str, region: str) -> dict[str, float]:
    """``P(G | task, object, region)``: the region's grasp table reweighted for the task.

    Parameters
    ----------
    obj : EverydayObject
    task : str
        A task of :data:`kb.vocabulary.TASKS`.
    region : str
        One of ``obj.regions``.

    Returns
    -------
    dict of str to float
        Grasp id -> probability (summing to 1), weighted by :data:`TASK_CLASS_WEIGHT`.
    """
    weights = {g: p * TASK_CLASS_WEIGHT[task][grasp(g).grasp_class]
               for g, p in obj.grasp_preferences[region].items()}
    total = sum(weights.values())
    return {g: w / total for g, w in weights.items()}


def _pair_probability(a: str, b: str) -> float:
    scale = math.sqrt(2 * GRASPABILITY_SUBJECT_SIGMA**2 + 2 * GRASPABILITY_ANSWER_SIGMA**2)
    return float(norm.cdf((GRASPABILITY[a] - GRASPABILITY[b]) / scale))


@dataclass(frozen=True)
class DemoSet:
    """What :func:`generate_demonstrations` wrote.

    Attributes
    ----------
    out_dir, logs, questionnaire, models_dir, ground_truth, trials_csv : Path
    n_trials, n_frames : int
    seconds : float
    """

    out_dir: Path
    logs: tuple[Path, ...]
    questionnaire: Path
    models_dir: Path
    ground_truth: Path
    trials_csv: Path
    n_trials: int
    n_frames: int
    seconds: float


def _check_count(value: Any, what: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not \
            lo <= value <= hi:
        raise ValueError(f"{what} must be an integer in {lo}..{hi}, got {value!r}")
    return int(value)


def generate_demonstrations(
    out_dir: str | Path,
    subjects: int = PAPER_SUBJECTS,
    trials: int | None = None,
    seed: int = 0,
    overwrite: bool = False,
    *,
    objects: Sequence[str] | None = None,
    primitives: Sequence[str] | None = None,
    rate: float = 120.0,
    log_format: str = "parquet",
) -> DemoSet:
    """Draw a demonstration data set (module docstring) into ``out_dir``.

    The nine options are those of ``graspkb datasets demos``, one to one, each with its
    default but ``out_dir``: an options object would only rename them.

    Parameters
    ----------
    out_dir : path
        Created; an existing folder is refused unless ``overwrite``, and then replaced
        only if it holds nothing but a demonstration set that this function wrote (its
        :data:`DEMO_MANIFEST` lists the files; :func:`demo_set_contents`).
    subjects : int
        Number of subjects (1-100).
    trials : int, optional
        Sessions per subject (1-50): each session is one shape study (51 demonstrations
        per subject on average, 1-10 per primitive) and one trial per everyday object and
        task. None = 1, the paper's study: 510 shape demonstrations for 10 subjects.
    seed : int
        Everything is deterministic given the seed.
    overwrite : bool
    objects : sequence of str, optional
        Everyday objects of the task study (default all of :data:`datasets.OBJECTS`; an
        empty sequence skips the task study).
    primitives : sequence of str, optional
        Primitive shapes of the shape study (default all 13; empty skips the study).
    rate : float
        Tracker frame rate, Hz (120-240).
    log_format : {"parquet", "csv"}

    Returns
    -------
    DemoSet
    """
    start = time.perf_counter()
    subjects = _check_count(subjects, "subjects", 1, 100)
    sessions = 1 if trials is None else _check_count(trials, "trials", 1, 50)
    seed = _check_count(seed, "seed", 0, 2**32 - 1)
    if not 60.0 <= float(rate) <= 1000.0:
        raise ValueError(f"rate must be a tracker frame rate in 60..1000 Hz, got {rate!r}")
    if log_format not in ("parquet", "csv"):
        raise ValueError(f"log_format must be 'parquet' or 'csv', got {log_format!r}")
    names = list(OBJECTS) if objects is None else [check_object_name(o) for o in objects]
    shapes = list(PRIMITIVE_IDS) if primitives is None else [primitive(q).id for q in primitives]
    out = prepare_demo_folder(out_dir, overwrite, planned_files(names, shapes, log_format))

    rng = np.random.default_rng(seed)
    everyday, models = _write_models(out, names, shapes)
    people = _draw_subjects(subjects, rng)
    allocations = [_shape_allocation(subjects, rng) for _ in range(sessions)]
    rows, meta, answers = _run_studies(people, everyday, models, names, shapes, allocations,
                                       float(rate))
    logs, n_frames = _write_logs(out, rows, meta, log_format)
    questionnaire, trials_csv = _write_tables(out, answers, meta, log_format)
    truth = _ground_truth(everyday, names, people, meta, seed, sessions, rate)
    gt_path = out / "ground_truth.json"
    with atomic_write(gt_path, "w") as fh:
        fh.write(json.dumps(truth, indent=1, sort_keys=False))
    n_trials = sum(len(m) for m in meta.values())
    seconds = time.perf_counter() - start
    logger.info("generated %d trials (%d frames) in %.1f s", n_trials, n_frames, seconds)
    return DemoSet(out, tuple(logs), questionnaire, out / "models", gt_path, trials_csv,
                   n_trials, n_frames, seconds)


def _write_models(out: Path, names: list[str], shapes: list[str]
                  ) -> tuple[dict[str, EverydayObject], dict[str, DemoModel]]:
    """Write ``models/`` (each model in its own frame) and build the demonstration models
    of the everyday objects and the primitives."""
    everyday = {name: make_object(name) for name in names}
    models: dict[str, DemoModel] = {}
    for name, obj in everyday.items():
        obj.to_obj(out / "models" / f"{name}.obj", centered=True)
        models[name] = demo_model(name, obj.mesh)
    for pid in shapes:
        mesh = primitive_mesh(pid)
        geo.write_obj(mesh, out / "models" / f"{pid}.obj", include_normals=False)
        lifted = mesh.copy()
        lifted.apply_translation([0.0, 0.0, -mesh.bounds[0, 2]])
        models[pid] = demo_model(pid, lifted)
    return everyday, models


def _draw_subjects(subjects: int, rng: np.random.Generator) -> list[Subject]:
    """The subjects: a hand scale N(1, HAND_SCALE_SIGMA), clipped, and a seed each."""
    people = []
    for i in range(subjects):
        scale = float(np.clip(rng.normal(1.0, HAND_SCALE_SIGMA), *HAND_SCALE_RANGE))
        people.append(Subject(f"s{i + 1:02d}", scale, HandModel("right", scale),
                              int(rng.integers(2**31))))
    return people


def _questionnaire(person: Subject) -> list[tuple[str, str, str, str]]:
    """A subject's 78 answers (subject, shown first, shown second, chosen), drawn from its
    own stream: the same answers whatever the trials."""
    qrng = np.random.default_rng([person.rng_seed, 1])
    perceived = {q: s + qrng.normal(0.0, GRASPABILITY_SUBJECT_SIGMA)
                 for q, s in GRASPABILITY.items()}
    answers = []
    for a, b in combinations(PRIMITIVE_IDS, 2):  # 78 pairs, each once
        ua = perceived[a] + qrng.normal(0.0, GRASPABILITY_ANSWER_SIGMA)
        ub = perceived[b] + qrng.normal(0.0, GRASPABILITY_ANSWER_SIGMA)
        first, second = (a, b) if qrng.random() < 0.5 else (b, a)  # shown in random order
        answers.append((person.id, first, second, a if ua >= ub else b))
    return answers


@dataclass(frozen=True)
class _Tables:
    """One subject's own preference tables (Dirichlet draws around the ground truth)."""

    shape: dict[str, dict[str, float]]  # primitive -> P(G | Q)
    region: dict[tuple[str, str], dict[str, float]]  # (object, task) -> P(region)
    grasp: dict[tuple[str, str, str], dict[str, float]]  # (object, task, region) -> P(G)


def _subject_tables(everyday: dict[str, EverydayObject], names: list[str],
                    prng: np.random.Generator) -> _Tables:
    """Draw a subject's tables, in a fixed order (shapes, regions, grasps) from its stream."""
    shape = {q: _subject_table(t, prng) for q, t in SHAPE_GRASPS.items()}
    region = {(o, t): _subject_table(dict(everyday[o].part_preferences[t]), prng)
              for o in names for t in TASKS}
    grasps = {(o, t, r): _subject_table(task_grasp_table(everyday[o], t, r), prng)
              for o in names for t in TASKS for r in everyday[o].regions}
    return _Tables(shape, region, grasps)


def _draw_trial(model: DemoModel, task: str, tables: _Tables, prng: np.random.Generator
                ) -> tuple[str, Draw]:
    """The study of a trial on ``model``, and its grasp type, region and approach."""
    if model.name in SHAPE_GRASPS:
        g = _choice(tables.shape[model.name], prng)
        region = "middle" if "middle" in model.bounds else next(iter(model.bounds))
        top_p = 0.3
        study = "shape_study"
    else:
        region = _choice(tables.region[(model.name, task)], prng)
        g = _choice(tables.grasp[(model.name, task, region)], prng)
        top_p = 0.85 if model.lying else (0.5 if region == "top" and model.axis == 2 else 0.15)
        study = "task_study"
    approach = "top" if prng.random() < top_p else "side"
    return study, Draw(task, g, region, approach)


def _run_studies(people: list[Subject], everyday: dict[str, EverydayObject],
                 models: dict[str, DemoModel], names: list[str], shapes: list[str],
                 allocations: list[dict[str, NDArray]], rate: float
                 ) -> tuple[dict[str, list[dict[str, NDArray]]], dict[str, list[Trial]],
                            list[tuple[str, str, str, str]]]:
    """Every subject's questionnaire and sessions: the trials' frames and draws per study."""
    rows: dict[str, list[dict[str, NDArray]]] = {"shape_study": [], "task_study": []}
    meta: dict[str, list[Trial]] = {"shape_study": [], "task_study": []}
    answers = []
    trial_id = 0
    for k, person in enumerate(people):
        prng = np.random.default_rng(person.rng_seed)
        cache: dict = {}
        tables = _subject_tables(everyday, names, prng)
        answers += _questionnaire(person)
        for alloc in allocations:
            plan = [(q, SHAPE_STUDY_TASK) for q in shapes for _ in range(alloc[q][k])]
            plan += [(o, t) for o in names for t in TASKS]
            for obj_name, task in plan:
                model = models[obj_name]
                study, draw = _draw_trial(model, task, tables, prng)
                frames, aperture, d_v = simulate_trial(model, person, draw, rate, prng, cache)
                frames["trial"] = np.full(len(frames["t"]), trial_id)
                rows[study].append(frames)
                meta[study].append(Trial(trial_id, person.id, obj_name, task, draw.grasp,
                                         draw.region, draw.approach, aperture, d_v))
                trial_id += 1
    return rows, meta, answers


def _write_logs(out: Path, rows: dict[str, list[dict[str, NDArray]]],
                meta: dict[str, list[Trial]], log_format: str) -> tuple[list[Path], int]:
    """``logs/<study>.<format>`` of the studies that ran; their paths and frame count."""
    logs = []
    n_frames = 0
    for study in ("shape_study", "task_study"):
        if not rows[study]:
            continue
        frame = _frames_table(rows[study], meta[study])
        n_frames += len(frame)
        path = out / "logs" / f"{study}.{log_format}"
        if log_format == "parquet":
            # Dictionary-encode the label columns only: pyarrow's attempt on the noisy
            # float columns (all values distinct) takes 85 % of the write time for nothing.
            with atomic_write(path, "wb") as fh:
                frame.to_parquet(fh, index=False, use_dictionary=list(_LABEL_COLUMNS))
        else:
            with atomic_write(path, "w", newline="") as fh:
                frame.to_csv(fh, index=False, float_format="%.6g")
        logs.append(path)
    return logs, n_frames


def _write_tables(out: Path, answers: list[tuple[str, str, str, str]],
                  meta: dict[str, list[Trial]], log_format: str) -> tuple[Path, Path]:
    """``questionnaire.csv`` and ``trials.csv`` (each trial with the log that holds it,
    for ``graspkb replay LOG --trial ID``)."""
    import pandas as pd

    questionnaire = out / "questionnaire.csv"
    with atomic_write(questionnaire, "w", newline="") as fh:
        pd.DataFrame(answers, columns=["subject", "primitive_a", "primitive_b", "choice"]
                     ).to_csv(fh, index=False)
    trial_rows = [{"trial": t.trial, "log": f"logs/{study}.{log_format}",
                   **{k: v for k, v in asdict(t).items() if k != "trial"}}
                  for study, trials in meta.items() for t in trials]
    trials_csv = out / "trials.csv"
    with atomic_write(trials_csv, "w", newline="") as fh:
        pd.DataFrame(trial_rows).to_csv(fh, index=False)
    return questionnaire, trials_csv


_LABEL_COLUMNS = ("subject", "object", "task", "grasp", "region")


def _frames_table(rows: list[dict[str, NDArray]], meta: list[Trial]):
    import pandas as pd

    lengths = [len(r["t"]) for r in rows]
    data: dict[str, Any] = {}
    cols = log_columns()
    for c in cols:
        if c in _LABEL_COLUMNS:
            values = [getattr(m, c) for m in meta]
            data[c] = np.repeat(np.array(values, dtype=object), lengths)
        else:
            data[c] = np.concatenate([r[c] for r in rows])
    frame = pd.DataFrame(data, columns=cols)
    frame["trial"] = frame["trial"].astype(np.int64)
    for c in _LABEL_COLUMNS:
        frame[c] = frame[c].astype("string")
    return frame


def _grasp_given_task(everyday: dict[str, EverydayObject], names: list[str]
                      ) -> dict[str, dict[str, float]]:
    """``P(G | T)`` of the task study, objects equally likely, most likely grasp first."""
    n_obj = len(names)
    out = {}
    for task in TASKS:
        acc: dict[str, float] = {}
        for o in names:
            obj = everyday[o]
            for r, pr in obj.part_preferences[task].items():
                for g, pg in task_grasp_table(obj, task, r).items():
                    acc[g] = acc.get(g, 0.0) + pr * pg / n_obj
        out[task] = dict(sorted(acc.items(), key=lambda kv: -kv[1]))
    return out


def _grasp_given_task_logged(meta: dict[str, list[Trial]], shape_counts: dict[str, int],
                             grasp_given_task: dict[str, dict[str, float]]
                             ) -> dict[str, dict[str, float]]:
    """What a learner counting every logged trial by its task recovers: the task study's
    P(G | T) mixed, for SHAPE_STUDY_TASK, with the shape study's P(G | Q) by trial counts."""
    n_task = {t: sum(1 for m in meta["task_study"] if m.task == t) for t in TASKS}
    logged = {}
    for task in TASKS:
        acc = {g: p * n_task[task] for g, p in grasp_given_task[task].items()}
        if task == SHAPE_STUDY_TASK:
            for q, n in shape_counts.items():
                for g, p in SHAPE_GRASPS[q].items():
                    acc[g] = acc.get(g, 0.0) + n * p
        total = sum(acc.values())
        if total > 0:
            logged[task] = dict(sorted(((g, v / total) for g, v in acc.items()),
                                       key=lambda kv: -kv[1]))
    return logged


def _ground_truth(everyday: dict[str, EverydayObject], names: list[str],
                  people: list[Subject], meta: dict[str, list[Trial]], seed: int,
                  sessions: int, rate: float) -> dict[str, Any]:
    """The content of ``ground_truth.json``: the generating tables and what was drawn."""
    shape_counts: dict[str, int] = {}
    for t in meta["shape_study"]:
        shape_counts[t.object] = shape_counts.get(t.object, 0) + 1
    psi: dict[str, list[float]] = {}
    for study in meta.values():
        for t in study:
            psi.setdefault(t.grasp, []).append(t.d_v)
    # Over the task study: the shape study's pick_lift trials follow P(G | Q) instead.
    grasp_given_task = _grasp_given_task(everyday, names)
    logged = _grasp_given_task_logged(meta, shape_counts, grasp_given_task)
    return {
        "graspkb": "demonstration-ground-truth",
        "version": 1,
        "generator": {"seed": seed, "subjects": len(people), "sessions": sessions,
                      "rate_hz": rate, "subject_concentration": SUBJECT_CONCENTRATION,
                      "tracker_position_sigma_m": TRACKER_POSITION_SIGMA,
                      "tracker_angle_sigma_rad": TRACKER_ANGLE_SIGMA},
        "subjects": [{"id": p.id, "hand_scale": round(p.hand_scale, 4)} for p in people],
        "grasp_given_primitive": {q: dict(t) for q, t in SHAPE_GRASPS.items()},
        "shape_study_demonstrations": shape_counts,
        "graspability": dict(GRASPABILITY),
        "pair_preference": [{"a": a, "b": b, "p_a": round(_pair_probability(a, b), 6)}
                            for a, b in combinations(PRIMITIVE_IDS, 2)],
        "region_given_task_object": {
            t: {o: dict(everyday[o].part_preferences[t]) for o in names} for t in TASKS},
        "grasp_given_task_object_region": {
            t: {o: {r: task_grasp_table(everyday[o], t, r) for r in everyday[o].regions}
                for o in names} for t in TASKS},
        "grasp_given_task": grasp_given_task,
        "grasp_given_task_logged": logged,
        "psi": {g: float(np.mean(v)) for g, v in sorted(psi.items(),
                                                        key=lambda kv: GRASP_IDS.index(kv[0]))},
        "object_parts": {o: {p.name: p.region for p in everyday[o].parts} for o in names},
        "object_regions": {o: list(everyday[o].regions) for o in names},
        "constants": {"segment_three_parts_min_length": constants.SEGMENT_THREE_PARTS_MIN_LENGTH,
                      "segment_two_parts_min_length": constants.SEGMENT_TWO_PARTS_MIN_LENGTH},
    }
