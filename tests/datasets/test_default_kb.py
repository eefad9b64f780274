"""The bundled default knowledge base and samples: present, small, and reproducible."""

from __future__ import annotations

import numpy as np
import pytest

from graspkb.datasets.default_kb import build_default_kb, bundled_data_dir, default_kb_path
from graspkb.datasets.demos import SHAPE_STUDY_DEMOS
from graspkb.datasets.objects import OBJECTS

COUNT_TABLES = ("pair_counts", "region_counts", "task_primitive_counts",
                "grasp_primitive_counts", "grasp_task_counts", "component_counts",
                "grasp_feature_counts")


def _open(path=None):
    store = pytest.importorskip("graspkb.kb.store")
    return store.KnowledgeBase.open(path)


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


def test_bundled_kb_matches_a_full_rebuild(tmp_path):
    """A seeded rebuild learns byte-identical logs into the same counts as the shipped file.

    This is the check that the bundled KB is current: after a change to the hand model,
    the demonstrations, decomposition or learning, run `graspkb datasets build-default-kb`.
    """
    rebuilt = tmp_path / "kb.sqlite"
    build_default_kb(rebuilt, practice_instances=0)  # the practice: see the test below
    with _open() as shipped, _open(rebuilt) as fresh:
        hashes = []
        for kb in (shipped, fresh):
            prov = kb.table("provenance")
            prov = prov[prov["kind"] != "practice"]
            hashes.append(dict(zip(prov["file"], prov["sha256"], strict=True)))
        assert hashes[0] == hashes[1], "bundled KB is stale: run graspkb datasets build-default-kb"
        for table in COUNT_TABLES:
            a = shipped.table(table).sort_values(list(shipped.table(table).columns))
            b = fresh.table(table).sort_values(list(fresh.table(table).columns))
            assert len(a) == len(b), table
            for column in a.columns:
                if a[column].dtype.kind in "fi":
                    assert np.allclose(a[column].to_numpy(), b[column].to_numpy()), table
                else:
                    assert (a[column].to_numpy() == b[column].to_numpy()).all(), table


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

    from graspkb.datasets.practice import PRACTICE_SEED, tables_digest
    from graspkb.kb import constants as C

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
