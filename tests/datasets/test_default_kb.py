"""The bundled default knowledge base and samples: present, small, and reproducible."""

from __future__ import annotations

import numpy as np
import pytest

from graspkb.datasets.objects import OBJECTS
from graspkb.kb.store import KnowledgeBase
from graspkb.synthesis.experiments.default_kb import (
    build_default_kb,
    bundled_data_dir,
    default_kb_path,
)
from graspkb.synthesis.experiments.demos import SHAPE_STUDY_DEMOS

COUNT_TABLES = ("pair_counts", "region_counts", "task_primitive_counts",
                "grasp_primitive_counts", "grasp_task_counts", "component_counts",
                "grasp_feature_counts")


def _open(path=None):
    return KnowledgeBase.open(path)


def test_bundled_data_is_small():
    total = sum(p.stat().st_size for p in bundled_data_dir().rglob("*") if p.is_file())
    assert total < 10 * 2**20


def test_bundled_kb_holds_the_paper_sized_study():
    with _open() as kb:  # None: the bundled file, read-only
        assert kb.path == default_kb_path()
        assert kb.table("pair_counts")["count"].sum() == 10 * 78
        # Every trial counted once per table: 510 shape + 10 x 16 x 3 task trials.
        assert kb.table("grasp_task_counts")["count"].sum() == 510 + 10 * len(OBJECTS) * 3
        # The shape study is logged as pick_lift (datasets.demos.SHAPE_STUDY_TASK).
        per_task = kb.table("grasp_task_counts").groupby("task")["count"].sum()
        assert per_task["pick_lift"] == sum(SHAPE_STUDY_DEMOS.values()) + 10 * len(OBJECTS)
        assert per_task["pick_pour"] == 10 * len(OBJECTS)
        # Each of the 10 subjects handled every everyday object once per task.
        regions = kb.table("region_counts")
        per_cell = regions.groupby(["task", "object"])["count"].sum()
        assert (per_cell == 10).all() and len(per_cell) == 3 * len(OBJECTS)
        provenance = kb.table("provenance")
        learned = provenance[provenance["kind"] != "practice"]
        assert sorted(learned["file"]) == ["questionnaire.csv", "shape_study.parquet",
                                           "task_study.parquet"]


# The floating statistics of the learned tables (the grasp classifier's per-type feature
# sums, sums of products and dv sums) move with the numerical libraries. Compared per
# labelled grasp (sum / n), in the features' own units (metres, metres squared): between a
# rebuild with numpy 2.2 / scipy 1.15 / pandas 2.3 / trimesh 4.12 and one with the locked
# numpy 2.4 / scipy 1.17 / pandas 3.1 / trimesh 5.2 the means moved by at most 6.0e-7, the
# second moments by 1.4e-7 and dv by 8.7e-9; the KB bundled before the lock file, learned
# by an older graspkb, differed from a rebuild by 4.7e-4, 8.1e-5 and 2.0e-5. The tolerances
# sit between, about 15x above the libraries' drift.
FLOAT_TABLES = {"grasp_feature_sums": 1e-5, "grasp_feature_products": 2e-6,
                "grasp_feature_counts": 2e-7}


def _per_sample(kb, table):
    """``table`` sorted by its keys, its float columns divided by the grasp type's n."""
    frame = kb.table(table)
    keys = [c for c in frame.columns if frame[c].dtype.kind != "f" or c == "n"]
    n = kb.table("grasp_feature_counts").set_index("grasp")["n"]
    frame = frame.sort_values([k for k in keys if k != "n"]).reset_index(drop=True)
    for column in frame.columns:
        if frame[column].dtype.kind == "f" and column != "n":
            frame[column] = frame[column] / frame["grasp"].map(n).to_numpy()
    return frame


def test_bundled_kb_matches_a_full_rebuild(tmp_path):
    """A seeded rebuild learns the same logs into the same counts as the shipped file.

    This is the check that the bundled KB is current: after a change to the hand model,
    the demonstrations, decomposition or learning, run `graspkb datasets build-default-kb`.
    Every count and the list of learned files and trials must be equal exactly; the
    floating classifier statistics within ``FLOAT_TABLES``' tolerances, so that the test
    fails on a stale KB and not on another machine's library versions (the log files' bytes,
    and so their SHA-256, depend on the Parquet writer's version).
    """
    rebuilt = tmp_path / "kb.sqlite"
    build_default_kb(rebuilt, practice_instances=0)  # the practice: see the test below
    with _open() as shipped, _open(rebuilt) as fresh:
        _assert_same_learning(shipped, fresh)


def _assert_same_learning(shipped, fresh):
    stale = "bundled KB is stale: run graspkb datasets build-default-kb"
    learned = []
    for kb in (shipped, fresh):
        prov = kb.table("provenance")
        prov = prov[prov["kind"] != "practice"].sort_values("file")
        learned.append(prov[["kind", "file", "rows", "trials", "trials_used"]].to_numpy().tolist())
    assert learned[0] == learned[1], stale
    for table in COUNT_TABLES:
        a = shipped.table(table).sort_values(list(shipped.table(table).columns))
        b = fresh.table(table).sort_values(list(fresh.table(table).columns))
        assert len(a) == len(b), (table, stale)
        for column in a.columns:
            x, y = a[column].to_numpy(), b[column].to_numpy()
            if a[column].dtype.kind == "f" and table in FLOAT_TABLES:
                continue  # compared per sample below
            assert (x == y).all(), (table, column, stale)
    for table, atol in FLOAT_TABLES.items():
        a, b = _per_sample(shipped, table), _per_sample(fresh, table)
        for column in a.columns:
            x, y = a[column].to_numpy(), b[column].to_numpy()
            if a[column].dtype.kind == "f" and column != "n":
                worst = float(np.max(np.abs(x - y))) if len(x) else 0.0
                assert worst <= atol, (table, column, worst, stale)
            else:
                assert (x == y).all(), (table, column, stale)


def test_the_rebuild_check_catches_a_stale_classifier(tmp_path):
    """A feature mean moved by 1e-4 m (a quarter of what an older learner left) is stale;
    one moved by 1e-7 m (the libraries' drift) is not."""
    import shutil
    import sqlite3

    for shift, stale in ((1e-4, True), (1e-7, False)):
        copy = tmp_path / f"kb_{shift}.sqlite"
        shutil.copy(default_kb_path(), copy)
        with sqlite3.connect(copy) as db:
            n = db.execute("SELECT n FROM grasp_feature_counts WHERE grasp = 'g1'").fetchone()[0]
            db.execute("UPDATE grasp_feature_sums SET value = value + ? "
                       "WHERE grasp = 'g1' AND feature = 0", (shift * n,))
        with _open() as shipped, _open(copy) as moved:
            if stale:
                with pytest.raises(AssertionError, match="grasp_feature_sums"):
                    _assert_same_learning(shipped, moved)
            else:
                _assert_same_learning(shipped, moved)


def test_demo_cloud_is_a_20k_point_partial_mug_view():
    from graspkb.datasets._geometry import closest_point
    from graspkb.datasets.objects import make_object
    from graspkb.decomposition import load_cloud

    points, colors = load_cloud(bundled_data_dir() / "samples" / "mug_partial.ply")
    assert 18_000 < len(points) < 24_000 and colors is not None
    assert points[:, 2].min() > -0.005  # table removed
    _, dist, _ = closest_point(make_object("mug").mesh, points[::50])
    assert np.quantile(dist, 0.99) < 0.004  # Kinect noise at 0.7 m is ~1 mm
    for name in ("bottle", "cereal_box"):
        assert (bundled_data_dir() / "samples" / f"{name}_partial.ply").is_file()


def test_sample_logs_validate():
    from graspkb.learning.logs import read_log

    demos = bundled_data_dir() / "samples" / "demos"
    for path in sorted((demos / "logs").iterdir()):
        assert read_log(path, strict=True).skipped == {}
    assert (demos / "models" / "mug.obj").is_file()
    assert (demos / "ground_truth.json").is_file()


def test_bundled_rank_pool_practised_on_the_bundled_tables():
    """The shipped rank pool (datasets.practice) ranked its candidates with the shipped
    posteriors: after a rebuild of the learned tables the practice must be run again
    (`graspkb datasets build-default-kb` does both)."""
    import hashlib
    import json

    from graspkb.kb import constants as C
    from graspkb.synthesis.experiments.practice import PRACTICE_SEED, tables_digest

    with _open() as kb:
        prov = kb.table("provenance")
        rows = prov[prov["kind"] == "practice"]
        assert len(rows) == 1, "no practice in the bundled KB: run build-default-kb"
        settings = kb.meta("practice")
        assert settings["objects"] == list(OBJECTS) and settings["seed"] == PRACTICE_SEED
        assert settings["instances"] == C.PRACTICE_INSTANCES
        digest = hashlib.sha256(json.dumps(
            {"settings": settings, "learned_tables": tables_digest(kb)},
            sort_keys=True).encode()).hexdigest()
        assert rows.iloc[0]["sha256"] == digest, "rank pool practised on other tables: rebuild"
        trials = kb.table("rank_pool_trials")
        # every attempt of every instance stored: objects x instances x top-k at most
        assert 0 < len(trials) <= len(OBJECTS) * C.PRACTICE_INSTANCES * C.PRACTICE_TOP_K
        assert set(trials["object"]) == set(OBJECTS) and set(trials["source"]) == {"practice"}
