"""The rank pool's executed trials: kernel-weighted outcomes, storage, feedback, practice."""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pytest

from graspkb.kb import KnowledgeBase
from graspkb.kb import constants as C
from graspkb.kb.rank_pool import kernel_outcomes, kernel_weights
from graspkb.synthesis.planning.query import synthesize
from graspkb.synthesis.ranking import record_feedback
from tests.synthesis.shapes import two_part_object

FEATURES = C.RANK_POOL_FEATURES


def _trial(c, success, **extra):
    return {"primitive": c.primitive, "grasp": c.grasp, "approach": c.approach,
            "task": None, "success": success, **c.features, **extra}


def test_kernel_outcomes_by_hand():
    # features (width, height) with length scales (1 cm, 2 cm); the query at (3 cm, 5 cm)
    trials = [[0.03, 0.05], [0.04, 0.05], [0.03, 0.09]]
    S, F = kernel_outcomes([[0.03, 0.05]], trials, [1, 0, 0], [0.01, 0.02])
    assert S[0] == pytest.approx(1.0)  # the trial in the query's own context counts 1
    # one length scale away in width: exp(-1/2); two in height: exp(-2)
    assert F[0] == pytest.approx(np.exp(-0.5) + np.exp(-2.0))
    S, F = kernel_outcomes([[0.03, 0.05]], trials, [1, 1, 1], [0.01, 0.02],
                           trial_weights=[0.5, 1.0, 0.0])
    assert (S[0], F[0]) == (pytest.approx(0.5 + np.exp(-0.5)), 0.0)
    # per group: trials 0 and 2 in group 0, trial 1 in group 2 (group 1 has none)
    S, F = kernel_outcomes([[0.03, 0.05]], trials, [1, 0, 0], [0.01, 0.02],
                           groups=[0, 2, 0], n_groups=3)
    assert S.shape == F.shape == (1, 3)
    assert S[0].tolist() == pytest.approx([1.0, 0.0, 0.0])
    assert F[0].tolist() == pytest.approx([np.exp(-2.0), 0.0, np.exp(-0.5)])
    assert kernel_weights([[0.0]], np.zeros((0, 1)), [1.0]).shape == (1, 0)
    with pytest.raises(ValueError, match="length_scales must be 2 positive lengths"):
        kernel_outcomes([[0.0, 0.0]], trials, [1, 0, 0], [0.01, 0.0])
    with pytest.raises(ValueError, match="one outcome per trial"):
        kernel_outcomes([[0.0, 0.0]], trials, [1, 0], [0.01, 0.02])


def test_failures_in_a_candidates_context_lower_it(small_kb):  # noqa: F811
    before = synthesize(two_part_object(), small_kb)
    best = before[0]
    assert set(best.features) == set(FEATURES)
    assert best.features["width"] == pytest.approx(best.aperture)
    # the top part's centre is 15 cm above the table (the object's centroid 10 cm up)
    assert best.features["height"] == pytest.approx(0.15)
    assert small_kb.record_trials([_trial(best, False) for _ in range(3)]) == 3
    after = synthesize(two_part_object(), small_kb)
    same = next(c for c in after if (c.grasp, c.part, c.approach, c.variant)
                == (best.grasp, best.part, best.approach, best.variant))
    # three failures at exactly its context: Beta(1, 1) mean 1 / 5, over 0.5
    assert same.factors["rank_pool"] == pytest.approx(0.4)
    assert same.score == pytest.approx(best.score * 0.4)
    assert after[0] is not same and same.rank > 1
    # another grasp type on the same pose keeps its weight
    other = next(c for c in after if c.part == best.part and c.approach == best.approach
                 and c.grasp != best.grasp)
    assert other.factors["rank_pool"] == 1.0


def test_a_trial_far_from_the_context_counts_nothing(small_kb):  # noqa: F811
    best = synthesize(two_part_object(), small_kb)[0]
    far = _trial(best, False)
    far["width"] += 10 * C.RANK_POOL_LENGTH_SCALES[0]  # ten length scales wider
    small_kb.record_trials([far])
    def same():
        return next(c for c in synthesize(two_part_object(), small_kb)
                    if (c.grasp, c.part, c.approach, c.variant)
                    == (best.grasp, best.part, best.approach, best.variant))

    assert same().factors["rank_pool"] == pytest.approx(1.0, abs=1e-9)
    # a trial on another primitive weighs RANK_POOL_OTHER_PRIMITIVE (0.5): one failure
    # gives (0 + 1) / (0.5 + 2) / 0.5 = 0.8
    small_kb.record_trials([_trial(best, False, primitive="box")])
    assert same().factors["rank_pool"] == pytest.approx(
        1.0 / (C.RANK_POOL_OTHER_PRIMITIVE + 2.0) / 0.5)


def test_a_trial_of_the_other_hand_counts_half(small_kb):  # noqa: F811
    # The hammer is chiral (the left hand lifts it, the right does not): a left-hand
    # failure in a right-hand candidate's very context weighs RANK_POOL_OTHER_HAND (0.5),
    # (0 + 1) / (0.5 + 2) / 0.5 = 0.8; for a left-hand query it counts in full, 1 / 3 / 0.5
    best = synthesize(two_part_object(), small_kb)[0]
    small_kb.record_trials([_trial(best, False, hand="left")])

    def weight(hand):
        return next(c for c in synthesize(two_part_object(), small_kb, hand=hand)
                    if (c.grasp, c.part, c.approach, c.features["width"])
                    == (best.grasp, best.part, best.approach, best.features["width"])
                    ).factors["rank_pool"]

    assert weight("right") == pytest.approx(1.0 / (C.RANK_POOL_OTHER_HAND + 2.0) / 0.5)
    assert weight("left") == pytest.approx(1.0 / 3.0 / 0.5)
    assert small_kb.rank_pool_trials()["hand"].tolist() == ["left"]
    with pytest.raises(ValueError, match="trial 0: hand must be 'right' or 'left'"):
        small_kb.record_trials([_trial(best, False, hand="both")])


def test_feedback_stores_trials_with_features_and_counts_without(small_kb):  # noqa: F811
    best = synthesize(two_part_object(), small_kb)[0]
    data = {"graspkb": "execution-result", "task": "pick_lift", "object": "mug",
            "attempts": [
                {"grasp": best.grasp, "primitive": best.primitive, "approach": best.approach,
                 "success": True, "features": dict(best.features)},
                {"grasp": "g2", "primitive": "cylinder", "approach": "side",
                 "success": False}]}
    assert record_feedback(small_kb, data) == {"successes": 1, "failures": 1}
    trials = small_kb.table("rank_pool_trials")
    assert len(trials) == 1
    row = trials.iloc[0]
    assert (row["object"], row["source"], row["task"], row["success"], row["hand"]) == (
        "mug", "feedback", "pick_lift", 1, "right")  # a result without its hand: right
    # a result that names its hand stores it
    record_feedback(small_kb, {**data, "hand": "left", "attempts": data["attempts"][:1]})
    assert small_kb.table("rank_pool_trials")["hand"].tolist() == ["right", "left"]
    with pytest.raises(ValueError, match="the result's hand must be 'right' or 'left'"):
        record_feedback(small_kb, {**data, "hand": "third"})
    assert row["width"] == pytest.approx(best.features["width"])
    assert small_kb.outcome_counts("cylinder", "g2", "side", "pick_lift") == (0, 1)
    # an attempt without features counts for the result's hand only
    record_feedback(small_kb, {**data, "hand": "left", "attempts": data["attempts"][1:]})
    assert small_kb.outcome_counts("cylinder", "g2", "side", "pick_lift", "left") == (0, 1)
    assert small_kb.outcome_counts("cylinder", "g2", "side", "pick_lift") == (0, 1)


def test_trials_validation_and_all_or_nothing(small_kb):  # noqa: F811
    best = synthesize(two_part_object(), small_kb)[0]
    bad = _trial(best, True)
    del bad["lever"]
    with pytest.raises(ValueError, match="trial 1 lacks lever"):
        small_kb.record_trials([_trial(best, True), bad])
    assert len(small_kb.table("rank_pool_trials")) == 0
    nan = _trial(best, True, width=float("nan"))
    with pytest.raises(ValueError, match="trial 0: feature width must be a finite length "
                                         ">= 0 \\(metres\\), got nan"):
        small_kb.record_trials([nan])
    with pytest.raises(ValueError, match="trial 0: feature lever must be a finite length "
                                         ">= 0 \\(metres\\), got -0.01"):
        small_kb.record_trials([_trial(best, True, lever=-0.01)])
    with pytest.raises(ValueError, match="trial 0: feature length must be a number "
                                         "\\(metres\\), got '0.1'"):
        small_kb.record_trials([_trial(best, True, length="0.1")])
    # a part centre below the table (a cloud reaching into it) is a height, not an error
    assert small_kb.record_trials([_trial(best, True, height=-0.002)]) == 1
    # "false" is truthy: an outcome is a JSON boolean (or 0 / 1), nothing else
    with pytest.raises(ValueError, match="trial 0: success must be true or false, got "
                                         "'false'"):
        small_kb.record_trials([_trial(best, "false")])
    with pytest.raises(ValueError, match="success must be true or false, got 2"):
        small_kb.record_trials([_trial(best, 2)])
    assert small_kb.record_trials([_trial(best, 0)]) == 1
    assert small_kb.rank_pool_trials()["success"].tolist() == [True, False]
    with pytest.raises(ValueError, match="unknown grasp"):
        small_kb.record_trials([_trial(best, True, grasp="g99")])


def test_a_file_without_the_trials_table_reads_empty_and_gains_it(tmp_path):
    path = tmp_path / "old.sqlite"
    KnowledgeBase.open(path, create=True).close()
    con = sqlite3.connect(path)
    con.execute("DROP TABLE rank_pool_trials")
    con.commit()
    con.close()
    with KnowledgeBase.open(path, readonly=True) as kb:
        trials = kb.rank_pool_trials()
        assert trials["features"].shape == (0, len(FEATURES)) and len(trials["grasp"]) == 0
    before = path.read_bytes()
    with KnowledgeBase.open(path) as kb:  # writable, only read: the file stays as it was
        assert len(kb.rank_pool_trials()["grasp"]) == 0
    assert path.read_bytes() == before
    with KnowledgeBase.open(path) as kb:  # the first write adds the table
        kb.record_trials([{"primitive": "box", "grasp": "g2", "approach": "side",
                           "success": True, **dict.fromkeys(FEATURES, 0.04)}])
        assert "rank_pool_trials" in kb.tables()
        assert kb.rank_pool_trials()["success"].tolist() == [True]


def test_a_file_whose_trials_lack_the_hand_reads_them_as_the_right_hands(tmp_path):
    # trials recorded before the hand column: one row, then read-only and writable opens
    path = tmp_path / "old.sqlite"
    KnowledgeBase.open(path, create=True).close()
    con = sqlite3.connect(path)
    con.execute("DROP TABLE rank_pool_trials")
    con.execute("CREATE TABLE rank_pool_trials (id INTEGER PRIMARY KEY AUTOINCREMENT, "
                + ", ".join(f"{k} TEXT NOT NULL" for k in ("object", "source", "primitive",
                                                           "grasp", "approach", "task"))
                + ", " + ", ".join(f"{f} REAL NOT NULL" for f in FEATURES)
                + ", success INTEGER NOT NULL)")
    con.execute("INSERT INTO rank_pool_trials (object, source, primitive, grasp, approach, "
                f"task, {', '.join(FEATURES)}, success) VALUES ('mug', 'practice', "
                f"'cylinder', 'g1', 'top', '', {', '.join(['0.05'] * len(FEATURES))}, 1)")
    con.commit()
    con.close()
    with KnowledgeBase.open(path, readonly=True) as kb:
        assert kb.rank_pool_trials()["hand"].tolist() == ["right"]
    with KnowledgeBase.open(path) as kb:  # a write adds the column, right by default
        kb.record_trials([{"primitive": "box", "grasp": "g2", "approach": "side",
                           "success": False, "hand": "left",
                           **dict.fromkeys(FEATURES, 0.04)}])
        assert kb.rank_pool_trials()["hand"].tolist() == ["right", "left"]


def test_practice_runs_executes_and_stores_its_trials(tmp_path):
    from graspkb.synthesis.experiments.practice import practice, tables_digest

    path = tmp_path / "kb.sqlite"
    KnowledgeBase.open(path, create=True).close()
    with pytest.raises(ValueError, match="seed 0 is the evaluation's"):
        practice(path, ["can"], 1, seed=0)
    with pytest.raises(ValueError, match="unknown objects"):
        practice(path, ["teapot"], 1)
    result = practice(path, ["can"], 1, top_k=2, workers=1)
    assert result["trials"] == 2 and result["per_object"]["can"][1] == 2
    with KnowledgeBase.open(path) as kb:
        trials = kb.table("rank_pool_trials")
        assert list(trials["source"]) == ["practice"] * 2
        assert set(trials["object"]) == {"can"} and set(trials["task"]) == {"pick_lift"}
        assert np.isfinite(trials[list(FEATURES)].to_numpy()).all()
        prov = kb.table("provenance")
        row = prov[prov["kind"] == "practice"].iloc[0]
        settings = kb.meta("practice")
        assert settings["instances"] == 1 and settings["top_k"] == 2
        import hashlib

        expected = hashlib.sha256(json.dumps(
            {"settings": settings, "learned_tables": tables_digest(kb)},
            sort_keys=True).encode()).hexdigest()
        assert row["sha256"] == expected
        first = trials.iloc[0]
        kb.record_trials([{**first.to_dict(), "source": "feedback"}])  # a user's outcome
    # a second practice replaces the first; the feedback stays
    practice(path, ["can"], 1, top_k=1, workers=1)
    with KnowledgeBase.open(path) as kb:
        assert sorted(kb.table("rank_pool_trials")["source"]) == ["feedback", "practice"]
        assert (kb.table("provenance")["kind"] == "practice").sum() == 1
    with pytest.raises(ValueError, match="read-only"):
        practice("default", ["can"], 1)


def test_evaluation_pool_views_filter_trials(small_kb):  # noqa: F811
    from graspkb.synthesis.evaluation import _pool_view

    best = synthesize(two_part_object(), small_kb)[0]
    small_kb.record_trials([_trial(best, False, object="mug"),
                            _trial(best, True, object="can")])
    assert _pool_view(small_kb, "all", "mug") is small_kb
    assert list(_pool_view(small_kb, "other-objects", "mug").rank_pool_trials()["object"]) \
        == ["can"]
    assert len(_pool_view(small_kb, "none", "mug").rank_pool_trials()["object"]) == 0
    # the view still answers every other KB query
    assert _pool_view(small_kb, "none", "mug").outcome_counts("cylinder", "g1", "top") == (0, 0)


_CONTEXT = {"width": 0.06, "height": 0.05, "part_height": 0.1, "length": 0.12, "lever": 0.0}


def _result(path, **attempt):
    """An execution-result file of one attempt (the keys of `graspkb execute --json`)."""
    doc = {"graspkb": "execution-result", "version": 1, "task": "pick_lift", "object": "mug",
           "hand": "right", "attempts": [
               {"rank": 1, "grasp": "g27", "approach": "top", "part": "middle",
                "primitive": "cylinder", "success": True, "features": dict(_CONTEXT),
                **attempt}]}
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize("change, error", [
    ({"success": "false"}, "attempt 0: success must be true or false, got 'false'"),
    ({"success": None}, "attempt 0 lacks success"),
    ({"part": "handlebar"}, "attempt 0: unknown region 'handlebar'; valid regions: top"),
    ({"features": {**_CONTEXT, "width": -0.01}},
     "attempt 0: feature width must be a finite length >= 0 (metres), got -0.01"),
    ({"features": {**_CONTEXT, "lever": float("inf")}},
     "attempt 0: feature lever must be a finite length >= 0 (metres), got inf"),
    ({"features": {"width": 0.06}}, "attempt 0: features lack height, part_height, length, "
                                    "lever; give all of"),
    ({"features": [0.06]}, "attempt 0: features must be an object of width"),
    ({"approach": "below"}, "attempt 0: unknown approach 'below'; valid approaches: top, side"),
])
def test_feedback_refuses_a_malformed_attempt_and_writes_nothing(tmp_path, capsys, change,
                                                                 error):
    from graspkb.synthesis.cli import main

    kb_path = tmp_path / "kb.sqlite"
    KnowledgeBase.open(kb_path, create=True).close()
    before = kb_path.read_bytes()
    result = _result(tmp_path / "result.json", **change)
    assert main(["feedback", str(result), "--kb", str(kb_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("graspkb: error: ") and error in err and err.count("\n") == 1
    assert kb_path.read_bytes() == before


def test_feedback_refuses_attempts_that_are_not_objects_and_unknown_versions(tmp_path,
                                                                              capsys):
    from graspkb.synthesis.cli import main

    kb_path = tmp_path / "kb.sqlite"
    KnowledgeBase.open(kb_path, create=True).close()
    before = kb_path.read_bytes()
    result = _result(tmp_path / "result.json")
    doc = json.loads(result.read_text())
    result.write_text(json.dumps({**doc, "attempts": ["x"]}))
    assert main(["feedback", str(result), "--kb", str(kb_path)]) == 2
    assert "attempt 0 is str 'x', not an object" in capsys.readouterr().err
    result.write_text(json.dumps({**doc, "version": 7}))
    assert main(["feedback", str(result), "--kb", str(kb_path)]) == 2
    assert "result.json: execution-result version 7 is not supported (expected 1)" in \
        capsys.readouterr().err
    assert kb_path.read_bytes() == before
    # a JSON 0 / 1 is an outcome too (a hand-written result may leave out its version)
    del doc["version"]
    result.write_text(json.dumps({**doc, "attempts": [{**doc["attempts"][0], "success": 0}]}))
    assert main(["feedback", str(result), "--kb", str(kb_path)]) == 0
    assert "+0 successes, +1 failures" in capsys.readouterr().out


def test_the_same_result_is_counted_once_unless_forced(tmp_path, capsys):
    from graspkb.synthesis.cli import main
    from graspkb.synthesis.formats.result import read_execution_result

    kb_path = tmp_path / "kb.sqlite"
    KnowledgeBase.open(kb_path, create=True).close()
    result = _result(tmp_path / "result.json")
    assert main(["feedback", str(result), "--kb", str(kb_path)]) == 0
    capsys.readouterr()
    before = kb_path.read_bytes()
    assert main(["feedback", str(result), "--kb", str(kb_path)]) == 2
    err = capsys.readouterr().err
    assert f"result.json was already fed to {kb_path} on " in err
    assert "its outcomes are counted once; pass --force to count them again" in err
    assert kb_path.read_bytes() == before
    # a copy under another name is the same result
    copy = tmp_path / "copy.json"
    copy.write_bytes(result.read_bytes())
    with KnowledgeBase.open(kb_path) as kb:
        with pytest.raises(ValueError, match="copy.json was already fed"):
            record_feedback(kb, read_execution_result(copy))
        assert record_feedback(kb, read_execution_result(copy), force=True) == {
            "successes": 1, "failures": 0}
        assert kb.rank_pool_trials()["success"].tolist() == [True, True]
        assert kb.table("provenance")["file"].tolist() == ["result.json", "copy.json"]
        # a dict built in Python has no file: nothing to compare, it is counted
        assert record_feedback(kb, json.loads(result.read_text()))["successes"] == 1
    assert main(["feedback", str(result), "--kb", str(kb_path), "--force"]) == 0
    assert "+1 successes, +0 failures" in capsys.readouterr().out


def test_feedback_into_a_damaged_or_unwritable_kb_is_a_one_line_error(tmp_path, capsys,
                                                                      monkeypatch, damage_kb):
    import graspkb.kb.store as store
    from graspkb.synthesis.cli import main

    result = _result(tmp_path / "result.json")
    kb_path = tmp_path / "kb.sqlite"
    KnowledgeBase.open(kb_path, create=True).close()
    monkeypatch.setattr(store, "_may_write", lambda path: False)  # a read-only mount
    assert main(["feedback", str(result), "--kb", str(kb_path)]) == 2
    assert capsys.readouterr().err == (f"graspkb: error: knowledge base {kb_path} cannot be "
                                       "written (read-only file or folder); copy it "
                                       "somewhere writable\n")
    monkeypatch.undo()
    damage_kb(kb_path, "grasp_primitive_counts")  # not a table feedback writes
    before = kb_path.read_bytes()
    assert main(["feedback", str(result), "--kb", str(kb_path)]) == 2
    assert capsys.readouterr().err == (f"graspkb: error: knowledge base {kb_path} is damaged "
                                       "(database disk image is malformed); rebuild it with "
                                       "`graspkb learn` or restore a copy\n")
    assert kb_path.read_bytes() == before
