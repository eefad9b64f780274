"""graspkb query / feedback: output, files and exit statuses 0 / 1 / 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from graspkb.decomposition import save_cloud
from graspkb.kb import KnowledgeBase
from graspkb.synthesis.cli import main
from tests.synthesis.shapes import box, cylinder


def _cloud(tmp_path, name, sqs, lift):
    pts = np.vstack([sq.sample_surface(1500, seed=i) for i, sq in enumerate(sqs)])
    pts[:, 2] += lift
    path = tmp_path / name
    save_cloud(path, pts)
    return path


@pytest.fixture
def can_cloud(tmp_path):
    """A standing can: r 3.5 cm, 12 cm tall, on the table."""
    return _cloud(tmp_path, "can.ply", [cylinder(0.035, 0.06, [0, 0, 0])], 0.06)


def test_query_table_json_plot_export(can_cloud, kb_path, tmp_path, capsys):
    out_json, png, glb = tmp_path / "g.json", tmp_path / "g.png", tmp_path / "g.glb"
    status = main(["query", str(can_cloud), "--kb", str(kb_path), "--top", "3",
                   "--json", str(out_json), "--plot", str(png), "--export", str(glb),
                   "--explain"])
    out = capsys.readouterr().out
    assert status == 0
    assert "rank" in out and "wrist x, y, z (world, m)" in out
    assert "discarded:" in out and "top approach to the middle part" in out
    data = json.loads(out_json.read_text())
    assert data["graspkb"] == "grasp-list" and len(data["grasps"]) == 3
    assert [g["rank"] for g in data["grasps"]] == [1, 2, 3]
    assert data["discarded"] and all(g["reason"] for g in data["discarded"])
    assert png.stat().st_size > 1000 and glb.read_bytes()[:4] == b"glTF"


def test_query_with_task_and_left_hand(can_cloud, kb_path, tmp_path, capsys):
    out_json = tmp_path / "left.json"
    assert main(["query", str(can_cloud), "--kb", str(kb_path), "--task", "pick_pour",
                 "--hand", "left", "--top", "40", "--json", str(out_json)]) == 0
    data = json.loads(out_json.read_text())
    assert data["task"] == "pick_pour" and data["hand"] == "left"
    # A left hand approaches a round can from the robot's left (+y) or front, never right.
    variants = {g["variant"] for g in data["grasps"] if g["approach"] == "side"}
    assert variants and variants <= {"left", "front"}
    # pick_pour favours side grasps (approach term 0.7 vs 0.3).
    assert data["grasps"][0]["approach"] == "side"


def test_every_candidate_infeasible_exits_1(tmp_path, kb_path, capsys):
    # A 1 m crate: wider than any grasp's aperture.
    cloud = _cloud(tmp_path, "crate.ply", [box([0.5, 0.45, 0.4], [0, 0, 0])], 0.4)
    assert main(["query", str(cloud), "--kb", str(kb_path)]) == 1
    err = capsys.readouterr().err
    assert "no feasible grasp" in err and "exceeds" in err


def test_user_errors_exit_2(tmp_path, can_cloud, kb_path, capsys):
    tiny = tmp_path / "tiny.xyz"
    tiny.write_text("0 0 0\n0.01 0 0\n0 0.01 0\n")
    assert main(["query", str(tiny), "--kb", str(kb_path)]) == 2
    assert "a query needs at least" in capsys.readouterr().err
    garbage = tmp_path / "not_a_kb.sqlite"
    garbage.write_bytes(b"hello, not sqlite")
    assert main(["query", str(can_cloud), "--kb", str(garbage)]) == 2
    other = tmp_path / "other.sqlite"  # an SQLite file without the KB's tables
    import sqlite3

    with sqlite3.connect(other) as con:
        con.execute("CREATE TABLE t (x)")
    assert main(["query", str(can_cloud), "--kb", str(other)]) == 2
    capsys.readouterr()
    assert main(["query", str(can_cloud), "--kb", str(tmp_path / "missing.sqlite")]) == 2
    assert "does not exist" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["query", str(can_cloud), "--task", "juggle"])
    assert exc.value.code == 2


def test_feedback_updates_the_rank_pool(tmp_path, kb_path, capsys):
    result = tmp_path / "result.json"
    result.write_text(json.dumps({"graspkb": "execution-result", "version": 1,
                                  "task": "pick_lift", "attempts": [
        {"rank": 1, "grasp": "g1", "primitive": "cylinder", "approach": "side",
         "part": "middle", "success": True},
        {"rank": 2, "grasp": "g2", "primitive": "cylinder", "approach": "side",
         "part": "middle", "success": False}]}))
    assert main(["feedback", str(result), "--kb", str(kb_path)]) == 0
    assert "+1 successes, +1 failures" in capsys.readouterr().out
    with KnowledgeBase.open(kb_path) as kb:
        assert kb.outcome_counts("cylinder", "g1", "side", "pick_lift") == (1, 0)
        assert kb.outcome_counts("cylinder", "g2", "side", "pick_lift") == (0, 1)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"graspkb": "execution-result", "attempts": [{"grasp": "g1"}]}))
    assert main(["feedback", str(bad), "--kb", str(kb_path)]) == 2
    assert "attempt 0 lacks primitive, approach, success" in capsys.readouterr().err


def test_query_bundled_sample_with_the_default_kb(capsys):
    from importlib.resources import files

    sample = files("graspkb.datasets") / "data" / "samples" / "bottle_partial.ply"
    assert main(["query", str(sample), "--top", "3"]) == 0
    out = capsys.readouterr().out
    assert "graspable part:" in out and out.count("\n") >= 6


def test_result_files_that_are_missing_binary_or_not_json_exit_2(tmp_path, can_cloud,
                                                                 kb_path, capsys):
    # Each error is one line naming the file and what is wrong with it.
    bad_json = tmp_path / "broken.json"
    bad_json.write_text('{"graspkb": ')
    cases = [
        (["feedback", str(tmp_path / "nope.json"), "--kb", str(kb_path)],
         f"{tmp_path / 'nope.json'} not found"),
        (["feedback", str(tmp_path), "--kb", str(kb_path)],
         f"{tmp_path} is a directory, not a JSON file"),
        (["feedback", str(can_cloud), "--kb", str(kb_path)],
         f"{can_cloud} is not a text file, so not JSON"),
        (["feedback", str(bad_json), "--kb", str(kb_path)],
         f"{bad_json} is not valid JSON (Expecting value at line 1)"),
        (["replay", str(can_cloud)], "is neither an execution result (.json"),
        (["kb", "show", str(tmp_path / "no.sqlite")],
         f"--kb {tmp_path / 'no.sqlite'}`"),  # the path filled into the suggested command
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1 and "Traceback" not in err, err


def test_query_scale_rescues_a_millimetre_cloud(tmp_path, can_cloud, kb_path, capsys):
    from graspkb.decomposition import load_cloud

    mm = tmp_path / "can_mm.ply"
    save_cloud(mm, load_cloud(can_cloud)[0] * 1000.0)
    assert main(["query", str(mm), "--kb", str(kb_path)]) == 2
    assert "in millimetres, scale it by 0.001 (--scale 0.001)" in capsys.readouterr().err
    # The same grasps as the metre cloud's (to the float32 rounding of the files: tied
    # scores may swap places).
    lists = []
    for cloud, extra in ((mm, ["--scale", "0.001"]), (can_cloud, [])):
        out = tmp_path / f"{cloud.stem}.json"
        assert main(["query", str(cloud), "--kb", str(kb_path), "--top", "0", "--json",
                     str(out), *extra]) == 0
        grasps = json.loads(out.read_text())["grasps"]
        lists.append((sorted(g["score"] for g in grasps),
                      sorted((g["grasp"], g["part"], g["approach"]) for g in grasps)))
    (scores_mm, kinds_mm), (scores_m, kinds_m) = lists
    assert kinds_mm == kinds_m and len(kinds_m) > 0
    np.testing.assert_allclose(scores_mm, scores_m, rtol=1e-4)
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["decompose", str(can_cloud), "--scale", "-1"])
    assert exc.value.code == 2 and "expected a positive number" in capsys.readouterr().err
