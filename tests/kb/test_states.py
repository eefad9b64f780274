"""The states a knowledge-base file can be in: a hot journal left by a process killed in a
write, no learned counts, count columns that hold no numbers, and ``--kb default``."""

from __future__ import annotations

import multiprocessing
import os
import signal
import sqlite3
from importlib.resources import files

import pandas as pd
import pytest

import graspkb.kb.store as store
from graspkb.kb import KnowledgeBase, KnowledgeBaseError
from graspkb.synthesis.cli import main

CONTEXT = multiprocessing.get_context("fork")  # the child shares this process's imports
SAMPLE = str(files("datasets") / "data" / "samples" / "bottle_partial.ply")


@pytest.fixture
def kb_path(tmp_path):
    """A KB with 5 × g1 and 3 × g2 on a cylinder and one questionnaire answer."""
    path = tmp_path / "kb.sqlite"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.add_counts("grasp_primitive_counts", pd.DataFrame(
            {"primitive": ["cylinder", "cylinder"], "grasp": ["g1", "g2"], "count": [5, 3]}))
        kb.add_counts("pair_counts", pd.DataFrame(
            {"primitive": ["cylinder"], "other": ["box"], "count": [1]}))
    return path


def _g1_count(path):
    with KnowledgeBase.open(path, readonly=True) as kb:
        t = kb.table("grasp_primitive_counts").set_index(["primitive", "grasp"])["count"]
        return int(t[("cylinder", "g1")]), int(t.sum())


def _die_inside_a_write(path):
    """Add 40 000 rows in one transaction with a 10-page cache, so SQLite spills changed
    pages into the file before the commit, then SIGKILL this process: the file is half
    written and the rollback journal beside it is hot, as after a crash in a commit."""
    with KnowledgeBase.open(path) as kb:
        kb._con.execute("PRAGMA cache_size = 10")
        with kb.transaction():
            kb._con.execute("UPDATE grasp_primitive_counts SET count = count + 1000")
            kb._con.executemany("INSERT INTO meta VALUES (?, ?)",
                                [(f"filler{i}", "x" * 200) for i in range(40_000)])
            os.kill(os.getpid(), signal.SIGKILL)


@pytest.fixture
def hot(kb_path):
    """``kb_path`` after a process was killed inside a write: ``(path, bytes before)``."""
    before = kb_path.read_bytes()
    child = CONTEXT.Process(target=_die_inside_a_write, args=(kb_path,))
    child.start()
    child.join(60)
    assert child.exitcode == -signal.SIGKILL
    journal = kb_path.with_name(kb_path.name + "-journal")
    assert journal.stat().st_size > 0  # the hot journal
    assert kb_path.read_bytes()[:len(before)] != before  # pages of the write are in it
    return kb_path, journal


def test_read_only_commands_read_a_hot_journal_kb(hot, capsys):
    path, journal = hot
    assert main(["kb", "show", str(path), "grasp_primitive_counts", "--limit", "2"]) == 0
    assert "attempt to write a readonly database" not in capsys.readouterr().err
    assert not journal.exists()  # the folder is writable: rolled back in place
    assert _g1_count(path) == (5, 8)  # the state before the killed write, not +1000
    assert main(["infer", str(path), "--parts", "cylinder", "--top", "1"]) == 0
    # Eq. 29: P(g1 | cylinder) = (5 + 1) / (8 + 33)
    assert f"{6 / 41:.4f}" in capsys.readouterr().out


def test_an_unwritable_hot_journal_kb_is_read_from_a_rolled_back_copy(hot, monkeypatch):
    path, journal = hot
    on_disk = path.read_bytes(), journal.read_bytes()
    monkeypatch.setattr(store, "_may_write", lambda p: False)  # e.g. the installed package
    with KnowledgeBase.open(path, readonly=True) as kb:
        assert kb.grasp_posterior("cylinder")["g1"] == pytest.approx(6 / 41)
        assert len(kb.table("meta")) == 0  # none of the killed write's 40 000 rows
    assert (path.read_bytes(), journal.read_bytes()) == on_disk  # left untouched
    monkeypatch.undo()
    with KnowledgeBase.open(path) as kb:  # a writer rolls it back as always
        kb.record_outcome("box", "g1", "top", None, success=True)
    assert not journal.exists() and _g1_count(path) == (5, 8)


def test_a_kb_without_counts_is_an_error_for_infer_and_query(tmp_path, capsys):
    empty = tmp_path / "empty.sqlite"
    KnowledgeBase.open(empty, create=True).close()
    message = (f"graspkb: error: knowledge base {empty} holds no learned counts (empty, or a "
               f"learn that never finished); run `graspkb learn LOG --models DIR --kb "
               f"{empty}` first\n")
    assert main(["infer", str(empty), "--parts", "cylinder"]) == 2
    assert capsys.readouterr().err == message
    assert main(["query", SAMPLE, "--kb", str(empty)]) == 2
    assert capsys.readouterr().err == message
    with KnowledgeBase.open(empty) as kb:
        with pytest.raises(KnowledgeBaseError, match="holds no learned counts"):
            kb.grasp_posterior("cylinder")
        kb.allow_empty = True  # the practice explores from flat posteriors on purpose
        assert kb.grasp_posterior("cylinder")["g1"] == pytest.approx(1 / 33)


def _loosen(path, table):
    """Re-make ``table`` without its NOT NULL and type constraints (a file some other tool
    wrote), keeping its rows."""
    con = sqlite3.connect(path)
    cols = [r[1] for r in con.execute(f"PRAGMA table_info({table})")]
    con.execute(f"ALTER TABLE {table} RENAME TO old")
    con.execute(f"CREATE TABLE {table} ({', '.join(cols)})")
    con.execute(f"INSERT INTO {table} SELECT * FROM old")
    con.execute("DROP TABLE old")
    con.commit()
    return con


@pytest.mark.parametrize(("table", "sql", "shown"), [
    ("grasp_primitive_counts", "UPDATE grasp_primitive_counts SET count = 'many' WHERE "
     "grasp = 'g1' AND primitive = 'cylinder'", "'many', not a count >= 0"),
    ("grasp_primitive_counts", "UPDATE grasp_primitive_counts SET count = NULL WHERE "
     "grasp = 'g2' AND primitive = 'cylinder'", "None, not a count >= 0"),
    ("pair_counts", "UPDATE pair_counts SET count = -2 WHERE primitive = 'cylinder' AND "
     "other = 'box'", "-2.0, not a count >= 0"),
    ("region_counts", "INSERT INTO region_counts VALUES ('juggle', 'mug', 'top', 1)",
     "column task holds 'juggle', not a graspkb name"),
])
def test_count_tables_holding_no_numbers_are_one_line_errors(kb_path, table, sql, shown,
                                                             capsys):
    con = _loosen(kb_path, table)
    con.execute(sql)
    con.commit()
    con.close()
    assert main(["infer", str(kb_path), "--parts", "cylinder"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"knowledge base {kb_path}: table {table} " in err and shown in err
    assert "rebuild it with `graspkb learn` or restore a copy" in err
    assert main(["query", SAMPLE, "--kb", str(kb_path)]) == 2
    assert f"table {table} " in capsys.readouterr().err


def test_rank_pool_and_trials_holding_no_numbers_are_one_line_errors(kb_path):
    with KnowledgeBase.open(kb_path) as kb:
        kb.record_outcome("cylinder", "g1", "side", "pick_lift", success=True)
        kb.record_trials([{"primitive": "cylinder", "grasp": "g1", "approach": "side",
                           "success": True, "width": 0.06, "part_height": 0.1,
                           "length": 0.1, "lever": 0.0, "height": 0.05}])
    con = _loosen(kb_path, "rank_pool")
    con.execute("UPDATE rank_pool SET successes = 'lots'")  # SQL SUM() would read it as 0
    con.commit()
    con.close()
    con = _loosen(kb_path, "rank_pool_trials")
    con.execute("UPDATE rank_pool_trials SET width = NULL")
    con.commit()
    con.close()
    with KnowledgeBase.open(kb_path, readonly=True) as kb:
        with pytest.raises(KnowledgeBaseError, match=r"kb\.sqlite: table rank_pool column "
                                                     r"successes holds 'lots'"):
            kb.outcome_table("pick_lift")
        with pytest.raises(KnowledgeBaseError, match="table rank_pool column successes"):
            kb.outcome_counts("cylinder", "g1", "side", "pick_lift")
        with pytest.raises(KnowledgeBaseError, match="table rank_pool_trials column width "
                                                     "holds None, not a finite number"):
            kb.rank_pool_trials()


def test_kb_default_is_the_bundled_kb_for_every_reader(capsys):
    bundled = store.default_kb_path()
    with KnowledgeBase.open("default") as kb:
        assert kb.path == bundled and kb.readonly
    assert main(["kb", "show", "default"]) == 0
    assert f"knowledge base {bundled}" in capsys.readouterr().out
    assert main(["infer", "default", "--parts", "cylinder", "--top", "1"]) == 0
    assert main(["query", SAMPLE, "--kb", "default", "--top", "1"]) == 0
    capsys.readouterr()


def test_kb_default_is_refused_by_every_writer(tmp_path, capsys, write_result):
    result = write_result(tmp_path / "result.json")
    refused = "graspkb: error: --kb default is the bundled knowledge base ("
    before = store.default_kb_path().read_bytes()
    for argv in (["feedback", str(result), "--kb", "default"],
                 ["learn", str(result), "--kb", "default"],
                 ["datasets", "practice", "--kb", "default", "--objects", "can"]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith(refused) and "read-only: graspkb never writes it; copy it to " \
            "a file of yours" in err, argv
    with pytest.raises(KnowledgeBaseError, match="--kb default is the bundled"):
        KnowledgeBase.open("default", write=True)
    with pytest.raises(KnowledgeBaseError, match="--kb default is the bundled"):
        KnowledgeBase.open(None, create=True)
    assert store.default_kb_path().read_bytes() == before


def test_every_kb_option_of_the_cli_goes_through_knowledge_base_open():
    """Each command module taking ``--kb`` opens it with ``KnowledgeBase.open`` (or hands
    it to a function that does), never by testing the path itself."""
    from pathlib import Path

    import graspkb.synthesis.commands as commands

    folder = Path(commands.__file__).parent
    takers = [p for p in sorted(folder.glob("*.py")) if '"--kb"' in p.read_text()]
    assert {p.stem for p in takers} >= {"knowledge", "query", "sim", "datasets"}
    for p in takers:
        text = p.read_text()
        assert "Path(args.kb)" not in text and "_kb_arg" not in text, p.name
