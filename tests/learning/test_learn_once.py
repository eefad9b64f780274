"""`graspkb learn` counts each log exactly once, also when processes learn at the same time,
and a killed learn leaves the knowledge base as it was (or, for a new one, none at all)."""

from __future__ import annotations

import contextlib
import io
import multiprocessing
import os
import signal
import sqlite3

import pytest

from graspkb.kb import KnowledgeBase
from graspkb.synthesis.cli import main

from .conftest import make_log

CONTEXT = multiprocessing.get_context("fork")  # children share the imports: a real race


def _log(path, grasp="g1", n=3):
    make_log([((f"{grasp}-{i}", f"s{i}"), {"grasp": grasp}) for i in range(n)]).to_csv(
        path, index=False)
    return path


def _grasps(path):
    """grasp -> count of grasp_primitive_counts, and the provenance's (file, recount)."""
    con = sqlite3.connect(path)
    try:
        counts = dict(con.execute("SELECT grasp, SUM(count) FROM grasp_primitive_counts "
                                  "GROUP BY grasp HAVING SUM(count) > 0"))
        prov = con.execute("SELECT file, recount FROM provenance ORDER BY file").fetchall()
    finally:
        con.close()
    return counts, prov


@pytest.mark.parametrize("existing", [True, False], ids=["existing-kb", "new-kb"])
def test_two_processes_learning_one_log_count_it_once(tmp_path, models_dir, existing, together):
    log = _log(tmp_path / "demo.csv")
    kb = tmp_path / "kb.sqlite"
    if existing:
        _log(tmp_path / "first.csv", "g9", 2)
        assert main(["learn", str(tmp_path / "first.csv"), "--models", str(models_dir),
                     "--kb", str(kb)]) == 0
    out = together([["learn", str(log), "--models", str(models_dir), "--kb", str(kb)]] * 2)
    assert sorted(s for s, _ in out) == [0, 2]
    assert "demo.csv was already learned into" in [e for s, e in out if s == 2][0]
    counts, prov = _grasps(kb)
    # three g1 trials, once (not six); the first learn's two g9 trials untouched
    assert counts == ({"g1": 3, "g9": 2} if existing else {"g1": 3})
    assert prov == ([("demo.csv", 0), ("first.csv", 0)] if existing else [("demo.csv", 0)])
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".kb")) == []


def test_two_processes_learning_different_logs_into_a_new_kb_count_both(tmp_path,
                                                                        models_dir,
                                                                        together):
    a, b = _log(tmp_path / "a.csv", "g1", 3), _log(tmp_path / "b.csv", "g9", 2)
    kb = tmp_path / "new" / "kb.sqlite"
    out = together([["learn", str(p), "--models", str(models_dir), "--kb", str(kb)]
                     for p in (a, b)])
    assert [s for s, _ in out] == [0, 0]
    assert _grasps(kb) == ({"g1": 3, "g9": 2}, [("a.csv", 0), ("b.csv", 0)])


def _killed_learn(argv):
    """Learn, and SIGKILL this process inside the write transaction (after the counts
    were added, before the commit)."""
    from graspkb.kb.store import KnowledgeBase as KB

    def die(self):
        os.kill(os.getpid(), signal.SIGKILL)

    KB.rebuild_inference = die
    with contextlib.redirect_stdout(io.StringIO()):
        main(argv)


def _kill_inside_learn(argv):
    child = CONTEXT.Process(target=_killed_learn, args=(argv,))
    child.start()
    child.join(120)
    assert child.exitcode == -signal.SIGKILL


def test_a_killed_learn_into_a_new_path_leaves_no_kb(tmp_path, models_dir, capsys):
    log = _log(tmp_path / "demo.csv")
    kb = tmp_path / "kb.sqlite"
    _kill_inside_learn(["learn", str(log), "--models", str(models_dir), "--kb", str(kb)])
    assert not kb.exists()
    assert main(["infer", str(kb), "--parts", "cylinder"]) == 2
    assert f"knowledge base {kb} not found" in capsys.readouterr().err
    # the same log learns afterwards: nothing of the killed learn counted it
    assert main(["learn", str(log), "--models", str(models_dir), "--kb", str(kb)]) == 0
    assert _grasps(kb) == ({"g1": 3}, [("demo.csv", 0)])


def test_a_killed_learn_into_an_existing_kb_leaves_it_as_it_was(tmp_path, models_dir):
    first, log = _log(tmp_path / "first.csv", "g9", 2), _log(tmp_path / "demo.csv")
    kb = tmp_path / "kb.sqlite"
    assert main(["learn", str(first), "--models", str(models_dir), "--kb", str(kb)]) == 0
    _kill_inside_learn(["learn", str(log), "--models", str(models_dir), "--kb", str(kb)])
    with KnowledgeBase.open(kb, readonly=True) as opened:  # rolls back the hot journal
        assert opened.grasp_posterior("cylinder")["g9"] == pytest.approx(3 / 35)  # Eq. 29
    assert _grasps(kb) == ({"g9": 2}, [("first.csv", 0)])


def test_learn_force_records_a_recount(tmp_path, models_dir):
    log = _log(tmp_path / "demo.csv", "g1", 2)
    kb = tmp_path / "kb.sqlite"
    args = ["learn", str(log), "--models", str(models_dir), "--kb", str(kb)]
    assert main(args) == 0 and main(args + ["--force"]) == 0
    assert _grasps(kb) == ({"g1": 4}, [("demo.csv", 0), ("demo.csv", 1)])
