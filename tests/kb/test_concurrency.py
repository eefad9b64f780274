"""Exactly-once counting: ``graspkb feedback`` processes started together, forced re-counts,
the UNIQUE provenance index and the version-3 upgrade of a file that holds duplicates."""

from __future__ import annotations

import sqlite3

import pandas as pd
import pytest

from graspkb.kb import KnowledgeBase
from graspkb.kb.store import AlreadyCountedError


@pytest.fixture
def kb_path(tmp_path):
    path = tmp_path / "kb.sqlite"
    KnowledgeBase.open(path, create=True).close()
    return path


def _pool(path):
    with KnowledgeBase.open(path, readonly=True) as kb:
        return kb.outcome_table("pick_lift")


def _feedback_rows(path):
    con = sqlite3.connect(path)
    try:
        return con.execute("SELECT file, recount FROM provenance WHERE kind = 'feedback' "
                           "ORDER BY id").fetchall()
    finally:
        con.close()


def test_one_result_fed_by_six_processes_at_once_counts_once(kb_path, tmp_path, together,
                                                             write_result):
    result = write_result(tmp_path / "result.json")
    out = together([["feedback", str(result), "--kb", str(kb_path)]] * 6)
    statuses = sorted(s for s, _ in out)
    assert statuses == [0, 2, 2, 2, 2, 2]
    assert all("was already fed to" in err and "pass --force" in err
               for s, err in out if s == 2)
    # one success of g1 and one failure of g2, as the file holds: not 2-4 of each
    assert _pool(kb_path) == {("cylinder", "g1", "side"): (1, 0),
                              ("cylinder", "g2", "side"): (0, 1)}
    assert _feedback_rows(kb_path) == [("result.json", 0)]


def test_different_results_fed_at_once_are_all_counted(kb_path, tmp_path, together,
                                                       write_result):
    # five files, each one success of g1 (the texts differ by the number of failures of g3)
    files = [write_result(tmp_path / f"r{i}.json", [(True, "g1")] + [(False, "g3")] * i)
             for i in range(5)]
    out = together([["feedback", str(f), "--kb", str(kb_path)] for f in files])
    assert [s for s, _ in out] == [0] * 5
    assert _pool(kb_path) == {("cylinder", "g1", "side"): (5, 0),
                              ("cylinder", "g3", "side"): (0, 0 + 1 + 2 + 3 + 4)}
    assert sorted(_feedback_rows(kb_path)) == [(f"r{i}.json", 0) for i in range(5)]


def test_forced_recounts_are_rows_of_their_own(kb_path, tmp_path, together, write_result):
    result = write_result(tmp_path / "result.json", [(True, "g1")])
    args = ["feedback", str(result), "--kb", str(kb_path)]
    assert together([args])[0][0] == 0
    # two forced re-counts at once: each counts once more, numbered 1 and 2
    assert [s for s, _ in together([args + ["--force"]] * 2)] == [0, 0]
    assert _pool(kb_path) == {("cylinder", "g1", "side"): (3, 0)}
    assert _feedback_rows(kb_path) == [("result.json", 0), ("result.json", 1),
                                       ("result.json", 2)]
    status, err = together([args])[0]  # without --force: refused, nothing added
    assert status == 2 and "already fed to" in err
    assert _pool(kb_path) == {("cylinder", "g1", "side"): (3, 0)}


def test_kb_show_marks_the_recounts(kb_path, tmp_path, write_result, capsys):
    from graspkb.synthesis.cli import main

    result = write_result(tmp_path / "result.json", [(True, "g1")])
    args = ["feedback", str(result), "--kb", str(kb_path)]
    assert main(args) == 0 and main(args + ["--force"]) == 0
    capsys.readouterr()
    assert main(["kb", "show", str(kb_path)]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if "result.json" in ln]
    assert [ln.split("  ")[-1] for ln in lines] == ["attempts 1",
                                                    "attempts 1, re-count 1 (--force)"]


def test_add_provenance_checks_inside_the_transaction_and_rolls_it_back(kb_path):
    sha = "ab" * 32
    with KnowledgeBase.open(kb_path) as kb:
        assert kb.add_provenance("log", "demo.csv", sha, 10, 2, 2) == 0
        with pytest.raises(AlreadyCountedError,
                           match=r"demo\.csv was already learned into .*kb\.sqlite on .*"
                                 r"\(SHA-256 abababababab…\); pass --force"):
            with kb.transaction():
                kb.record_outcome("box", "g1", "top", None, success=True)
                kb.add_provenance("log", "demo.csv", sha, 10, 2, 2)
        assert kb.outcome_counts("box", "g1", "top") == (0, 0)  # rolled back with it
        # another kind of the same bytes is another count
        assert kb.add_provenance("questionnaire", "demo.csv", sha, 10, 0, 10) == 0
        assert kb.add_provenance("log", "demo.csv", sha, 10, 2, 2, recount=True) == 1


def test_the_unique_index_refuses_a_second_first_count(kb_path):
    # what backs the check when a writer bypasses it (another program, an old graspkb)
    con = sqlite3.connect(kb_path)
    row = ("feedback", "r.json", "cd" * 32, 1, 1, 1, "2026-01-01T00:00:00+00:00")
    sql = ("INSERT INTO provenance (kind, file, sha256, rows, trials, trials_used, "
           "learned_at) VALUES (?, ?, ?, ?, ?, ?, ?)")
    con.execute(sql, row)
    with pytest.raises(sqlite3.IntegrityError, match="UNIQUE constraint failed"):
        con.execute(sql, row)
    con.close()


def _as_version_2_with_duplicates(path):
    """The provenance as graspkb 2 made it (no recount, no index) after the old race
    counted r.json three times and a.csv once."""
    con = sqlite3.connect(path)
    con.execute("DROP INDEX provenance_once")
    con.execute("ALTER TABLE provenance DROP COLUMN recount")
    rows = [("feedback", "r.json", "cd" * 32), ("log", "a.csv", "ef" * 32),
            ("feedback", "r.json", "cd" * 32), ("feedback", "r.json", "cd" * 32)]
    con.executemany("INSERT INTO provenance (kind, file, sha256, rows, trials, trials_used, "
                    "learned_at) VALUES (?, ?, ?, 1, 1, 1, '2026-01-01T00:00:00+00:00')", rows)
    con.execute("UPDATE schema_version SET version = 2")
    con.commit()
    con.close()


def test_a_version_2_file_with_duplicates_keeps_them_as_recounts(kb_path, caplog):
    with KnowledgeBase.open(kb_path) as kb:
        kb.add_counts("grasp_primitive_counts", pd.DataFrame(
            {"primitive": ["box"], "grasp": ["g1"], "count": [3]}))
    _as_version_2_with_duplicates(kb_path)
    before = kb_path.read_bytes()
    with KnowledgeBase.open(kb_path, readonly=True) as kb:  # reads as it is, unchanged
        assert kb.provenance_of("cd" * 32, "feedback")["file"] == "r.json"
        assert kb.has_log("ef" * 32, "log")
    assert kb_path.read_bytes() == before
    with KnowledgeBase.open(kb_path) as kb, caplog.at_level("WARNING"):
        with pytest.raises(AlreadyCountedError, match="r.json was already fed to"):
            kb.add_provenance("feedback", "r.json", "cd" * 32, 1, 1, 1)
        # the failed write rolled the upgrade back with it
        assert kb_path.read_bytes() == before
        kb.add_provenance("feedback", "s.json", "12" * 32, 1, 1, 1)  # upgrades
    assert "2 of 4 provenance rows count a file again" in caplog.text
    con = sqlite3.connect(kb_path)
    assert con.execute("SELECT version FROM schema_version").fetchone() == (3,)
    assert con.execute("SELECT file, recount FROM provenance ORDER BY id").fetchall() == [
        ("r.json", 0), ("a.csv", 0), ("r.json", 1), ("r.json", 2), ("s.json", 0)]
    assert con.execute("SELECT name FROM sqlite_master WHERE type = 'index' AND name = "
                       "'provenance_once'").fetchone() == ("provenance_once",)
    # the counts the duplicates stand for are left as they are (3 of g1 on a box)
    assert con.execute("SELECT count FROM grasp_primitive_counts WHERE primitive = 'box' "
                       "AND grasp = 'g1'").fetchone() == (3,)
    con.close()
