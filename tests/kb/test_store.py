"""kb.store.KnowledgeBase: schema, counts, transactions, errors and KB-level inference."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pandas as pd
import pytest

import graspkb.kb.store as store
from graspkb.kb import KnowledgeBase, KnowledgeBaseError


@pytest.fixture
def kb_path(tmp_path):
    path = tmp_path / "kb.sqlite"
    KnowledgeBase.open(path, create=True).close()
    return path


def _frame(**columns):
    return pd.DataFrame(columns)


def _one_answer(path):
    """One questionnaire answer (cylinder over box): inference on an empty KB is refused."""
    with KnowledgeBase.open(path) as kb:
        kb.add_counts("pair_counts", _frame(primitive=["cylinder"], other=["box"], count=[1]))


def test_create_has_every_table_and_all_states(kb_path):
    with KnowledgeBase.open(kb_path) as kb:
        assert {"schema_version", "pair_counts", "grasp_primitive_counts", "rank_pool",
                "psi_thresholds", "provenance", "inference_results"} <= set(kb.tables())
        # All 13 x 33 states present, all zero.
        gq = kb.table("grasp_primitive_counts")
        assert len(gq) == 13 * 33 and gq["count"].sum() == 0
        assert len(kb.table("pair_counts")) == 13 * 13
        assert len(kb.table("grasp_task_counts")) == 3 * 33


def test_counts_add_up_and_are_canonicalised(kb_path):
    with KnowledgeBase.open(kb_path) as kb:
        kb.add_counts("grasp_primitive_counts",
                      _frame(primitive=["cylinder", "Cylinder"], grasp=["g1", "large diameter"],
                             count=[2, 3]))
        kb.add_counts("component_counts",
                      _frame(object=["mug"], region=["top"], primitive=["cylinder"], count=[1]))
    with KnowledgeBase.open(kb_path) as kb:
        gq = kb.table("grasp_primitive_counts").set_index(["primitive", "grasp"])["count"]
        assert gq[("cylinder", "g1")] == 5
        # A new object gets every region x primitive state.
        assert len(kb.table("component_counts")) == 4 * 13
        # P(g1 | cylinder) = (5 + 1) / (5 + 33), Eq. 29.
        assert kb.grasp_posterior("cylinder")["g1"] == pytest.approx(6 / 38)


def test_add_counts_validation(kb_path):
    with KnowledgeBase.open(kb_path) as kb:
        with pytest.raises(KnowledgeBaseError, match="unknown grasp type 'g99'"):
            kb.add_counts("grasp_task_counts", _frame(task=["pick_pour"], grasp=["g99"],
                                                      count=[1]))
        with pytest.raises(KnowledgeBaseError, match="non-negative integers"):
            kb.add_counts("grasp_task_counts", _frame(task=["pick_pour"], grasp=["g1"],
                                                      count=[-1]))
        with pytest.raises(KnowledgeBaseError, match="lack columns count"):
            kb.add_counts("grasp_task_counts", _frame(task=["pick_pour"], grasp=["g1"]))
        with pytest.raises(KnowledgeBaseError, match="not a count table"):
            kb.add_counts("provenance", _frame(count=[1]))
        with pytest.raises(KnowledgeBaseError, match="no table 'nope'"):
            kb.table("nope")


def test_rank_pool_outcomes(kb_path):
    with KnowledgeBase.open(kb_path) as kb:
        kb.record_outcome("cylinder", "g1", "side", "pick_pour", success=True, count=2)
        kb.record_outcome("cylinder", "g1", "side", "pick_pour", success=False)
        kb.record_outcome("cylinder", "g1", "side", None, success=False)
        assert kb.outcome_counts("cylinder", "g1", "side", "pick_pour") == (2, 1)
        assert kb.outcome_counts("cylinder", "g1", "side") == (0, 1)
        assert kb.outcome_counts("box", "g2", "top", "pick_lift") == (0, 0)


def test_rank_pool_outcomes_are_kept_per_hand(kb_path):
    with KnowledgeBase.open(kb_path) as kb:
        kb.record_outcome("cylinder", "g1", "top", None, success=True, count=3)
        kb.record_outcome("cylinder", "g1", "top", None, success=False, hand="left")
        assert kb.outcome_counts("cylinder", "g1", "top") == (3, 0)
        assert kb.outcome_counts("cylinder", "g1", "top", hand="left") == (0, 1)
        assert kb.outcome_table(hand="right") == {("cylinder", "g1", "top"): (3, 0)}
        assert kb.outcome_table() == {("cylinder", "g1", "top"): (3, 1)}  # both hands
        with pytest.raises(ValueError, match="hand"):
            kb.record_outcome("cylinder", "g1", "top", None, success=True, hand="middle")


def _as_version_1(path):
    """Rewrite a KB file as schema 1 wrote it: the counted rank pool without ``hand``."""
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE old (primitive TEXT NOT NULL, grasp TEXT NOT NULL, approach "
                "TEXT NOT NULL, task TEXT NOT NULL, successes INTEGER NOT NULL DEFAULT 0, "
                "failures INTEGER NOT NULL DEFAULT 0, PRIMARY KEY (primitive, grasp, "
                "approach, task))")
    con.execute("INSERT INTO old SELECT primitive, grasp, approach, task, successes, "
                "failures FROM rank_pool")
    con.execute("DROP TABLE rank_pool")
    con.execute("ALTER TABLE old RENAME TO rank_pool")
    con.execute("UPDATE schema_version SET version = 1")
    con.commit()
    con.close()


def test_a_version_1_file_reads_as_the_right_hand_and_is_upgraded_on_write(kb_path):
    with KnowledgeBase.open(kb_path) as kb:
        kb.record_outcome("box", "g27", "top", "pick_lift", success=True, count=2)
    _as_version_1(kb_path)
    before = kb_path.read_bytes()
    with KnowledgeBase.open(kb_path, readonly=True) as kb:
        assert kb.outcome_counts("box", "g27", "top", "pick_lift") == (2, 0)
        assert kb.outcome_counts("box", "g27", "top", "pick_lift", hand="left") == (0, 0)
        assert kb.outcome_table("pick_lift", "right") == {("box", "g27", "top"): (2, 0)}
    assert kb_path.read_bytes() == before
    with KnowledgeBase.open(kb_path) as kb:  # writable, but only read: left as it was
        assert kb.outcome_counts("box", "g27", "top", "pick_lift") == (2, 0)
        with pytest.raises(RuntimeError, match="injected"):  # a failed write rolls back
            with kb.transaction():             # the upgrade with it
                kb.record_outcome("box", "g27", "top", "pick_lift", success=True)
                raise RuntimeError("injected")
        assert kb.outcome_counts("box", "g27", "top", "pick_lift") == (2, 0)
    assert kb_path.read_bytes() == before
    with KnowledgeBase.open(kb_path) as kb:  # a write: rebuilt with the hand, version 3
        kb.record_outcome("box", "g27", "top", "pick_lift", success=False, hand="left")
        assert kb.outcome_counts("box", "g27", "top", "pick_lift") == (2, 0)
        assert kb.outcome_counts("box", "g27", "top", "pick_lift", hand="left") == (0, 1)
    con = sqlite3.connect(kb_path)
    assert con.execute("SELECT version FROM schema_version").fetchone() == (3,)
    assert "hand" in [r[1] for r in con.execute("PRAGMA table_info(rank_pool)")]
    con.close()


def test_failed_transaction_leaves_file_byte_identical(kb_path):
    with KnowledgeBase.open(kb_path) as kb:
        kb.add_counts("grasp_task_counts", _frame(task=["pick_lift"], grasp=["g3"], count=[1]))
    before = kb_path.read_bytes()
    with KnowledgeBase.open(kb_path) as kb:
        with pytest.raises(RuntimeError, match="injected"):
            with kb.transaction():
                kb.add_counts("grasp_task_counts",
                              _frame(task=["pick_lift"], grasp=["g3"], count=[7]))
                kb.rebuild_inference()
                raise RuntimeError("injected")
        assert kb.table("grasp_task_counts").query("grasp == 'g3' and task == 'pick_lift'")[
            "count"].item() == 1
    assert kb_path.read_bytes() == before


def test_not_sqlite_and_not_a_kb(tmp_path):
    bad = tmp_path / "bad.sqlite"
    bad.write_text("trial,subject\n1,2\n")
    with pytest.raises(KnowledgeBaseError, match="not an SQLite file"):
        KnowledgeBase.open(bad)
    other = tmp_path / "other.sqlite"
    con = sqlite3.connect(other)
    con.execute("CREATE TABLE x (a)")
    con.commit()
    con.close()
    with pytest.raises(KnowledgeBaseError, match="not a graspkb knowledge base"):
        KnowledgeBase.open(other)
    with pytest.raises(FileNotFoundError, match="graspkb learn"):
        KnowledgeBase.open(tmp_path / "missing.sqlite")


def test_newer_schema_is_refused(kb_path):
    con = sqlite3.connect(kb_path)
    con.execute("UPDATE schema_version SET version = ?", (store.SCHEMA_VERSION + 1,))
    con.commit()
    con.close()
    with pytest.raises(KnowledgeBaseError, match="newer than this graspkb.*upgrade graspkb"):
        KnowledgeBase.open(kb_path)


def test_missing_table_for_a_query(kb_path):
    con = sqlite3.connect(kb_path)
    con.execute("DROP TABLE rank_pool")
    con.commit()
    con.close()
    with KnowledgeBase.open(kb_path) as kb:
        with pytest.raises(KnowledgeBaseError, match="no table 'rank_pool'.*graspkb learn"):
            kb.outcome_counts("box", "g1", "top")


def test_locked_kb_is_a_clear_error(kb_path, monkeypatch):
    monkeypatch.setattr(store.constants, "KB_BUSY_TIMEOUT", 0.05)
    other = sqlite3.connect(kb_path, isolation_level=None)
    other.execute("BEGIN IMMEDIATE")
    try:
        with KnowledgeBase.open(kb_path) as kb:
            with pytest.raises(KnowledgeBaseError, match="locked by another process"):
                kb.record_outcome("box", "g1", "top", None, success=True)
    finally:
        other.execute("ROLLBACK")
        other.close()


def test_readonly_refuses_writes(kb_path):
    with KnowledgeBase.open(kb_path) as kb:
        kb.add_counts("grasp_primitive_counts", _frame(primitive=["box"], grasp=["g2"],
                                                       count=[1]))
    with KnowledgeBase.open(kb_path, readonly=True) as kb:
        assert kb.grasp_posterior("box")["g1"] == pytest.approx(1 / 34)  # Eq. 29
        with pytest.raises(KnowledgeBaseError, match="read-only.*--kb"):
            kb.record_outcome("box", "g1", "top", None, success=True)


def test_missing_default_kb_says_how_to_build_it(tmp_path, monkeypatch):
    monkeypatch.setattr(store, "default_kb_path", lambda: tmp_path / "default_kb.sqlite")
    with pytest.raises(FileNotFoundError, match="build-default-kb"):
        KnowledgeBase.open()


def _toy_kb(path):
    kb = KnowledgeBase.open(path, create=True)
    kb.add_counts("pair_counts", _frame(primitive=["cylinder", "box"],
                                        other=["box", "cylinder"], count=[3, 1]))
    kb.add_counts("region_counts", _frame(task=["pick_lift", "pick_lift", "pick_pour",
                                                "pick_pour"],
                                          object=["mug"] * 4,
                                          region=["top", "bottom", "top", "bottom"],
                                          count=[2, 2, 1, 6]))
    kb.add_counts("task_primitive_counts", _frame(task=["pick_pour"], primitive=["box"],
                                                  count=[4]))
    kb.add_counts("component_counts", _frame(object=["mug", "mug", "can"],
                                             region=["top", "bottom", "top"],
                                             primitive=["cylinder", "box", "sphere"],
                                             count=[1, 1, 1]))
    return kb


def test_kb_level_posteriors_match_the_hand_worked_ones(tmp_path):
    with _toy_kb(tmp_path / "kb.sqlite") as kb:
        # Pair table W[cyl, box] = 2/3; vertical: top 0.8, bottom 0.2 (see test_inference).
        assert kb.part_posterior(["cylinder", "box"], vertical=True) == pytest.approx(
            {"top": 0.8, "bottom": 0.2})
        winner, stages = kb.dual_combination(["cylinder", "box"])
        assert winner == "top" and stages[0]["top"] == pytest.approx(2 / 3)
        # Eq. 28 on the mug's own table (pour: top 1, bottom 6; lift 2, 2):
        # top ∝ (2/6)(4/13), bottom ∝ (7/11)(9/13) -> 44/233.
        post = kb.part_posterior_task(["cylinder", "box"], None, "pick_pour", "mug")
        assert post["top"] == pytest.approx(44 / 233)
        # Unknown object: the primitives' table (box chosen 4 times for pouring):
        # P(pour | box) = 5/7, P(pour | cyl) = 1/3; P(box) = 5/17, P(cyl) = 1/17
        # -> top ∝ 1/51, bottom ∝ 25/119 -> top = 7/82.
        post = kb.part_posterior_task(["cylinder", "box"], None, "pick_pour", "vase")
        assert post["top"] == pytest.approx(7 / 82)
        # Eq. 32: mug (cylinder over box) vs can (sphere top, nothing at the bottom):
        # mug ∝ 2/14·2/14, can ∝ 1/14·1/13 -> mug = (4/196)/(4/196 + 1/182) = 26/33.
        post = kb.object_posterior(["cylinder", "box"])
        assert post["mug"] == pytest.approx(26 / 33)


def test_infer_and_precomputed_results(tmp_path):
    with _toy_kb(tmp_path / "kb.sqlite") as kb:
        assert kb.rebuild_inference() > 13 * 33
        stored = kb.precomputed("grasp|primitive", "box;pick_pour")
        assert stored == pytest.approx(kb.grasp_posterior("box", task="pick_pour"))
        result = kb.infer("cylinder,box", task="pick_pour", vertical=True, top=10)
        assert set(result) == {"part", "grasp", "object"} and len(result["grasp"]) == 10
        assert sum(result["part"].values()) == pytest.approx(1.0)
        with pytest.raises(KnowledgeBaseError, match="no precomputed result"):
            kb.precomputed("grasp|primitive", "teapot")


def test_inference_argument_errors(kb_path):
    _one_answer(kb_path)
    with KnowledgeBase.open(kb_path) as kb:
        with pytest.raises(ValueError, match="unknown primitive 'teapot'"):
            kb.grasp_posterior("teapot")
        with pytest.raises(ValueError, match="one region per part"):
            kb.part_posterior(["box", "box"], regions=["top"])
        with pytest.raises(ValueError, match="unknown task"):
            kb.part_posterior_task(["box"], None, "juggle")
        with pytest.raises(KnowledgeBaseError, match="no object component counts"):
            kb.object_posterior(["box"])


def test_a_damaged_kb_is_a_one_line_error_and_is_never_written(kb_path, damage_kb):
    damage_kb(kb_path, "grasp_primitive_counts")
    before = kb_path.read_bytes()
    damaged = r"kb.sqlite is damaged \(database disk image is malformed\); rebuild it"
    with KnowledgeBase.open(kb_path) as kb:
        assert len(kb.table("pair_counts")) == 13 * 13  # the intact tables still read
        with pytest.raises(KnowledgeBaseError, match=damaged):
            kb.table("grasp_primitive_counts")
        with pytest.raises(KnowledgeBaseError, match=damaged):
            kb.grasp_posterior("box")
        # the rank pool's pages are intact, so the write itself would succeed: the
        # quick_check before the session's first write refuses it
        with pytest.raises(KnowledgeBaseError, match=damaged):
            kb.record_outcome("box", "g1", "top", None, success=True)
    assert kb_path.read_bytes() == before


def test_a_healthy_kb_is_checked_once_a_session(kb_path):
    with KnowledgeBase.open(kb_path) as kb:
        statements = []
        kb._con.set_trace_callback(statements.append)
        kb.record_outcome("box", "g1", "top", None, success=True)
        kb.record_outcome("box", "g1", "top", None, success=False)
        assert kb.outcome_counts("box", "g1", "top") == (1, 1)
        assert sum("quick_check" in s for s in statements) == 1  # ~5 ms on the 1 MB KB


def test_an_unwritable_kb_says_so_and_is_left_as_it_was(kb_path, monkeypatch):
    _one_answer(kb_path)
    before = kb_path.read_bytes()
    unwritable = r"kb.sqlite cannot be written \(read-only file or folder\); copy it"
    # the file system refuses writing (a read-only mount): opened read-only, still readable
    monkeypatch.setattr(store, "_may_write", lambda path: False)
    with KnowledgeBase.open(kb_path) as kb:
        assert kb.readonly and kb.grasp_posterior("box")["g1"] == pytest.approx(1 / 33)
        with pytest.raises(KnowledgeBaseError, match=unwritable):
            kb.record_outcome("box", "g1", "top", None, success=True)
    monkeypatch.undo()
    # ... and when only SQLite finds out (the file opens, the write fails)
    connect = sqlite3.connect
    monkeypatch.setattr(store.sqlite3, "connect",
                        lambda db, **kw: connect(db.replace("mode=rwc", "mode=ro"), **kw))
    with KnowledgeBase.open(kb_path) as kb:
        assert not kb.readonly
        with pytest.raises(KnowledgeBaseError, match=unwritable):
            kb.record_outcome("box", "g1", "top", None, success=True)
        assert kb.outcome_counts("box", "g1", "top") == (0, 0)  # rolled back, still usable
    assert kb_path.read_bytes() == before


def test_a_kb_that_cannot_be_created_names_its_path(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(KnowledgeBaseError, match=r"cannot create knowledge base .*file/kb."
                                                 r"sqlite: cannot make its folder"):
        KnowledgeBase.open(tmp_path / "file" / "kb.sqlite", create=True)
    if Path("/proc/self").is_dir():  # a folder SQLite cannot create files in
        with pytest.raises(KnowledgeBaseError,
                           match=r"cannot create knowledge base /proc/graspkb-kb.sqlite "
                                 r"\(unable to open database file\); pick a file in a "
                                 "writable folder"):
            KnowledgeBase.open("/proc/graspkb-kb.sqlite", create=True)


def test_primitives_with_an_empty_entry_are_refused(kb_path):
    _one_answer(kb_path)
    with KnowledgeBase.open(kb_path) as kb:
        with pytest.raises(ValueError, match="primitives 'cylinder,,box' have an empty "
                                             "entry; give one primitive per part"):
            kb.part_posterior("cylinder,,box")
        assert list(kb.part_posterior("cylinder, box")) == ["top", "bottom"]


def test_provenance_of_a_file_by_kind(kb_path):
    with KnowledgeBase.open(kb_path) as kb:
        assert kb.provenance_of("ab" * 32) is None and not kb.has_log("ab" * 32)
        kb.add_provenance("feedback", "result.json", "ab" * 32, 2, 2, 2)
        row = kb.provenance_of("ab" * 32, "feedback")
        assert (row["kind"], row["file"], row["rows"]) == ("feedback", "result.json", 2)
        assert kb.has_log("ab" * 32) and not kb.has_log("ab" * 32, kind="log")
