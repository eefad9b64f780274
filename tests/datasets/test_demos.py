"""Simulated demonstrations: schema, study shape, contacts on the surface, recoverability."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from graspkb.datasets._geometry import closest_point
from graspkb.datasets.demos import (
    SHAPE_GRASPS,
    SHAPE_STUDY_DEMOS,
    generate_demonstrations,
    log_columns,
)
from graspkb.kb.vocabulary import FINGERS, PRIMITIVE_IDS


@pytest.fixture(scope="module")
def small_set(tmp_path_factory):
    out = tmp_path_factory.mktemp("demos") / "set"
    return generate_demonstrations(out, subjects=2, objects=["bottle", "mug"],
                                   primitives=["cylinder", "box"], seed=3)


def test_paper_sized_study_tables():
    assert sum(SHAPE_STUDY_DEMOS.values()) == 510
    assert set(SHAPE_GRASPS) == set(PRIMITIVE_IDS)
    sizes = {q: len(t) for q, t in SHAPE_GRASPS.items()}
    assert min(sizes.values()) >= 1 and max(sizes.values()) <= 10
    top5 = sorted(sizes, key=lambda q: (-sizes[q], PRIMITIVE_IDS.index(q)))[:5]
    assert set(top5) == {"cylinder", "box", "cube", "cuboid", "sphere"}
    expected: dict[str, float] = {}
    for q, table in SHAPE_GRASPS.items():
        assert sum(table.values()) == pytest.approx(1.0)
        for g, p in table.items():
            expected[g] = expected.get(g, 0.0) + SHAPE_STUDY_DEMOS[q] * p
    ranking = sorted(expected, key=expected.get, reverse=True)[:5]
    assert ranking == ["g27", "g13", "g1", "g3", "g31"]  # core Section 4.5


def test_logs_follow_the_design_schema(small_set):
    assert [p.name for p in small_set.logs] == ["shape_study.parquet", "task_study.parquet"]
    for path in small_set.logs:
        frame = pd.read_parquet(path)
        assert list(frame.columns) == log_columns()
        assert frame["trial"].dtype == np.int64
        numeric = [c for c in frame.columns
                   if c not in ("trial", "subject", "object", "task", "grasp", "region")]
        assert all(frame[c].dtype == np.float64 for c in numeric)
        assert frame[numeric].notna().all().all()
        assert set(frame["task"]) <= {"pick_place", "pick_lift", "pick_pour"}
        # 120 Hz frames, each trial starting at t = 0.
        dt = frame.groupby("trial")["t"].diff().dropna()
        assert np.allclose(dt, 1 / 120)
        assert (frame.groupby("trial")["t"].min() == 0).all()
    learning_logs = pytest.importorskip("graspkb.learning.logs")
    for path in small_set.logs:
        log = learning_logs.read_log(path, strict=True)
        assert log.skipped == {}


def test_questionnaire_has_every_pair_for_every_subject(small_set):
    answers = pd.read_csv(small_set.questionnaire)
    assert list(answers.columns) == ["subject", "primitive_a", "primitive_b", "choice"]
    assert len(answers) == 2 * 78
    for _, rows in answers.groupby("subject"):
        pairs = {frozenset(p) for p in zip(rows.primitive_a, rows.primitive_b, strict=True)}
        assert len(pairs) == 78
    assert ((answers.choice == answers.primitive_a) | (answers.choice == answers.primitive_b)).all()


def test_models_and_ground_truth_are_written(small_set):
    models = sorted(p.name for p in small_set.models_dir.iterdir())
    assert models == ["bottle.obj", "box.obj", "cylinder.obj", "mug.obj"]
    bottle = trimesh.load(small_set.models_dir / "bottle.obj", force="mesh")
    assert np.allclose(bottle.centroid, 0.0, atol=1e-4)  # model frame: origin at centroid
    truth = json.loads(small_set.ground_truth.read_text())
    assert truth["region_given_task_object"]["pick_lift"]["bottle"]["middle"] == \
        pytest.approx(0.8)
    assert len(truth["pair_preference"]) == 78
    cyl_box = next(r for r in truth["pair_preference"] if {r["a"], r["b"]} ==
                   {"cylinder", "box"})
    assert 0.5 < (cyl_box["p_a"] if cyl_box["a"] == "cylinder" else 1 - cyl_box["p_a"]) < 0.8
    # psi of Eq. 26: the mean Eq. 25 D_v (m^2) of the noise-free grasps of each type.
    trials = pd.read_csv(small_set.trials_csv)
    assert truth["psi"] == pytest.approx(trials.groupby("grasp")["d_v"].mean().to_dict())
    assert all(0 < v < 0.02 for v in truth["psi"].values())  # fingertips < 14 cm apart


def test_touching_fingertips_lie_on_the_chosen_region(small_set):
    frame = pd.read_parquet(small_set.logs[1])
    trials = pd.read_csv(small_set.trials_csv).set_index("trial")
    mesh = trimesh.load(small_set.models_dir / "mug.obj", force="mesh")
    from graspkb.datasets.objects import region_bounds, region_labels

    axis = int(np.argmax(mesh.extents))
    bounds = region_bounds(mesh.bounds[0, axis], mesh.bounds[1, axis])
    mug = frame[(frame.object == "mug") & (frame.thumb_force > 0.5)]
    assert len(mug) > 100
    obj_T = np.tile(np.eye(4), (len(mug), 1, 1))
    obj_T[:, :3, :3] = Rotation.from_euler(
        "ZYX", mug[["object_yaw", "object_pitch", "object_roll"]].to_numpy()).as_matrix()
    obj_T[:, :3, 3] = mug[["object_x", "object_y", "object_z"]].to_numpy()
    tips = np.stack([mug[[f"{f}_x", f"{f}_y", f"{f}_z"]].to_numpy() for f in FINGERS], 1)
    local = np.einsum("nji,nkj->nki", obj_T[:, :3, :3], tips - obj_T[:, None, :3, 3])
    touching = np.stack([mug[f"{f}_force"].to_numpy() > 0.5 for f in FINGERS], 1)
    pts = local[touching]
    _, dist, _ = closest_point(mesh, pts[::7])
    # Tracker noise 0.8 mm per coordinate on fingertip and object poses.
    assert np.sqrt(np.mean(dist**2)) < 0.003 and np.quantile(dist, 0.99) < 0.006
    regions = region_labels(local[..., axis], bounds)
    logged = trials.loc[mug["trial"].to_numpy(), "region"].to_numpy()
    agree = (regions == logged[:, None])[touching]
    assert agree.mean() > 0.95


def test_same_seed_same_data_and_existing_folder_refused(tmp_path):
    a = generate_demonstrations(tmp_path / "a", subjects=1, objects=["can"], primitives=[],
                                seed=5)
    b = generate_demonstrations(tmp_path / "b", subjects=1, objects=["can"], primitives=[],
                                seed=5)
    fa, fb = pd.read_parquet(a.logs[0]), pd.read_parquet(b.logs[0])
    pd.testing.assert_frame_equal(fa, fb)
    assert a.n_trials == 3  # one per task
    with pytest.raises(FileExistsError, match=r"exists; pass --overwrite \(overwrite=True\)"):
        generate_demonstrations(tmp_path / "a", subjects=1, objects=["can"], primitives=[])
    c = generate_demonstrations(tmp_path / "a", subjects=1, objects=["can"], primitives=[],
                                seed=6, overwrite=True)
    assert not pd.read_parquet(c.logs[0]).equals(fa)


def test_trials_csv_names_the_log_of_each_trial(small_set):
    trials = pd.read_csv(small_set.trials_csv)
    assert list(trials.columns[:2]) == ["trial", "log"]
    assert set(trials["log"]) == {"logs/shape_study.parquet", "logs/task_study.parquet"}
    # 2 objects x 3 tasks x 2 subjects in the task study; each id is in the log named
    task = trials[trials["log"] == "logs/task_study.parquet"]
    assert len(task) == 12 and set(task["object"]) == {"bottle", "mug"}
    for row in trials.iloc[[0, -1]].itertuples():
        log = pd.read_parquet(small_set.out_dir / row.log, columns=["trial", "object"])
        assert set(log.loc[log["trial"] == row.trial, "object"]) == {row.object}


def test_overwrite_replaces_only_what_it_wrote(tmp_path):
    from graspkb.datasets.demos import DEMO_MANIFEST, demo_set_contents

    a = generate_demonstrations(tmp_path / "a", subjects=1, objects=["can"], primitives=[])
    manifest = json.loads((a.out_dir / DEMO_MANIFEST).read_text())
    assert manifest["graspkb"] == "demo-set" and manifest["files"] == [
        "models/can.obj", "logs/task_study.parquet", "questionnaire.csv", "trials.csv",
        "ground_truth.json"]
    assert [p.relative_to(a.out_dir).as_posix() for p in demo_set_contents(a.out_dir)] == [
        "ground_truth.json", "logs/task_study.parquet", "models/can.obj",
        "questionnaire.csv", "trials.csv", DEMO_MANIFEST, "logs", "models"]
    (tmp_path / "a" / "models" / "notes.txt").write_text("mine")
    (tmp_path / "a" / "photos").mkdir()
    with pytest.raises(FileExistsError, match=r"a is not a demonstration set written by "
                                              r"graspkb datasets demos \(it holds "
                                              r"models/notes.txt, photos/, which its "
                                              r"graspkb_demo_set.json does not list\); "
                                              r"nothing was deleted"):
        generate_demonstrations(tmp_path / "a", subjects=1, objects=["can"], primitives=[],
                                overwrite=True)
    assert (tmp_path / "a" / "models" / "notes.txt").exists() and a.trials_csv.exists()
    (tmp_path / "file").write_text("x")
    with pytest.raises(NotADirectoryError, match="file exists and is not a folder"):
        generate_demonstrations(tmp_path / "file", subjects=1, overwrite=True)
    (tmp_path / "empty").mkdir()  # an empty folder holds nothing to lose
    assert generate_demonstrations(tmp_path / "empty", subjects=1, objects=["can"],
                                   primitives=[], overwrite=True).n_trials == 3


def test_a_folder_of_empty_set_folders_is_named_so(tmp_path):
    (tmp_path / "d" / "logs").mkdir(parents=True)
    with pytest.raises(FileExistsError, match=r"it holds an empty logs/ folder, and no "):
        generate_demonstrations(tmp_path / "d", subjects=1, objects=["mug"], overwrite=True)
    assert not (tmp_path / "d" / "graspkb_demo_set.json.part").exists()


def test_overwrite_needs_the_manifest_not_just_the_names(tmp_path):
    # One's own scans under the names a set uses: they used to be deleted by --overwrite
    mine = tmp_path / "mine"
    (mine / "models").mkdir(parents=True)
    (mine / "models" / "my_scanned_cup.obj").write_text("v 0 0 0\n")
    (mine / "questionnaire.csv").write_text("subject,answer\n")
    with pytest.raises(FileExistsError, match=r"mine is not a demonstration set written by "
                                              r"graspkb datasets demos \(it holds "
                                              r"models/my_scanned_cup.obj, questionnaire.csv, "
                                              r"and no graspkb_demo_set.json\); nothing was "
                                              r"deleted: .*delete it by hand"):
        generate_demonstrations(mine, subjects=1, objects=["mug"], overwrite=True)
    assert (mine / "models" / "my_scanned_cup.obj").read_text() == "v 0 0 0\n"
    assert sorted(p.name for p in mine.rglob("*")) == [
        "models", "my_scanned_cup.obj", "questionnaire.csv"]
    # a manifest that is not graspkb's, or lists a path outside the set, is refused
    for text in ('{"files": ["questionnaire.csv"]}',
                 '{"graspkb": "demo-set", "files": ["../questionnaire.csv"]}', "{"):
        (mine / "graspkb_demo_set.json").write_text(text)
        with pytest.raises(FileExistsError, match="nothing was deleted"):
            generate_demonstrations(mine, subjects=1, objects=["mug"], overwrite=True)
    assert (mine / "questionnaire.csv").exists()
    # a set whose run stopped half-way (its manifest lists files never written) is replaced
    (mine / "models" / "my_scanned_cup.obj").unlink()
    (mine / "graspkb_demo_set.json").write_text(
        '{"graspkb": "demo-set", "version": 1, "files": ["questionnaire.csv", '
        '"models/mug.obj", "logs/task_study.parquet"]}')
    demo = generate_demonstrations(mine, subjects=1, objects=["mug"], primitives=[],
                                   overwrite=True)
    assert demo.n_trials == 3 and (mine / "models" / "mug.obj").exists()


def test_bad_arguments_are_refused(tmp_path):
    with pytest.raises(ValueError, match="subjects must be an integer in 1..100"):
        generate_demonstrations(tmp_path / "x", subjects=0)
    with pytest.raises(ValueError, match="trials must be an integer in 1..50"):
        generate_demonstrations(tmp_path / "x", trials=-2)
    with pytest.raises(ValueError, match="unknown object 'teapot'"):
        generate_demonstrations(tmp_path / "x", objects=["teapot"])
    with pytest.raises(ValueError, match="rate must be a tracker frame rate"):
        generate_demonstrations(tmp_path / "x", rate=10)
    assert not (tmp_path / "x").exists()


def _tv(p: dict[str, float], q: dict[str, float]) -> float:
    keys = set(p) | set(q)
    return 0.5 * sum(abs(p.get(k, 0.0) - q.get(k, 0.0)) for k in keys)


def test_learning_recovers_the_generating_tables_better_with_more_trials(tmp_path):
    learning = pytest.importorskip("learning")
    from graspkb.kb.store import KnowledgeBase

    results = {}
    models = None
    for label, subjects, sessions in (("few", 2, 1), ("many", 6, 2)):
        demo = generate_demonstrations(tmp_path / label, subjects=subjects, trials=sessions,
                                       objects=["bottle", "mug"],
                                       primitives=["cylinder", "sphere"], seed=7)
        models = models or demo.models_dir  # same files: decompose them once
        truth = json.loads(demo.ground_truth.read_text())
        shape_kb, task_kb = tmp_path / f"{label}_shape.sqlite", tmp_path / f"{label}_task.sqlite"
        learning.learn([demo.logs[0]], models, shape_kb, questionnaire=demo.questionnaire)
        learning.learn([demo.logs[1]], models, task_kb)
        with KnowledgeBase.open(shape_kb) as kb:
            counts = kb.table("grasp_primitive_counts")
            pairs = kb.table("pair_counts").set_index(["primitive", "other"])["count"]
        chosen = [pairs[(r["a"], r["b"])] / (pairs[(r["a"], r["b"])] + pairs[(r["b"], r["a"])])
                  for r in truth["pair_preference"]]
        pair_error = np.mean(np.abs(np.array(chosen) -
                                    [r["p_a"] for r in truth["pair_preference"]]))
        tv_shape = []
        for q in ("cylinder", "sphere"):
            rows = counts[counts.primitive == q]
            learned = dict(zip(rows.grasp, rows["count"] / rows["count"].sum(), strict=True))
            tv_shape.append(_tv(learned, truth["grasp_given_primitive"][q]))
        with KnowledgeBase.open(task_kb) as kb:
            regions = kb.table("region_counts")
            by_task = kb.table("grasp_task_counts")
        tv_task = []
        for task, rows in by_task.groupby("task"):
            learned = dict(zip(rows.grasp, rows["count"] / rows["count"].sum(), strict=True))
            tv_task.append(_tv(learned, truth["grasp_given_task"][task]))
        tv_region = []
        for (task, obj), rows in regions.groupby(["task", "object"]):
            if rows["count"].sum() == 0:
                continue
            learned = dict(zip(rows.region, rows["count"] / rows["count"].sum(), strict=True))
            tv_region.append(_tv(learned, truth["region_given_task_object"][task][obj]))
        results[label] = np.array([np.mean(tv_shape), np.mean(tv_region), np.mean(tv_task),
                                   pair_error])
    few, many = results["few"], results["many"]
    # P(G | Q), P(region | task, object), P(G | task) and the pair table all get closer.
    assert np.all(many < few), (few, many)
    # 24 trials per task over ~15 grasp types leave P(G | task) the noisiest.
    assert np.all(many < [0.2, 0.25, 0.35, 0.15]), many
