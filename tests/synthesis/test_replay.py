import json

import numpy as np
import pandas as pd
import pytest

from graspkb.kb.vocabulary import FINGERS
from graspkb.synthesis.hand import HandModel
from graspkb.synthesis.replay import replay_log, retarget
from tests.synthesis.shapes import standing_box_urdf, top_grasp, write_grasp_list


@pytest.fixture(scope="module")
def hand():
    return HandModel("right")


@pytest.mark.parametrize("gid", ["g1", "g24", "g27"])
def test_retarget_reaches_fingertip_targets(hand, gid):
    q_true = hand.grasp_posture(gid, 0.04)
    targets = hand.fingertip_positions(q_true)
    q, errors = retarget(hand, targets)  # from the flat hand
    assert errors.shape == (5,)
    assert np.all(errors < 1e-3)
    np.testing.assert_allclose(hand.fingertip_positions(q), targets, atol=1e-3)


def test_retarget_ignores_missing_fingers(hand):
    targets = hand.fingertip_positions(hand.grasp_posture("g24", 0.02))
    targets[2:] = np.nan  # middle, ring, little not tracked
    q, errors = retarget(hand, targets)
    assert np.all(errors[:2] < 1e-3) and np.all(np.isnan(errors[2:]))


def test_retarget_validates_targets(hand):
    with pytest.raises(ValueError, match=r"targets must have shape \(5, 3\)"):
        retarget(hand, np.zeros((4, 3)))


def _log(hand, path):
    """Three frames of a trial: the wrist 0.3 m above the table, the hand closing."""
    rows = []
    for k, s in enumerate((0.0, 0.5, 1.0)):
        tips = hand.fingertip_positions(hand.synergy_postures("g3", s)) + [0.0, 0.0, 0.3]
        row = {"trial": "t1", "subject": "s1", "object": "can", "task": "pick_lift",
               "t": k / 120, "wrist_x": 0.0, "wrist_y": 0.0, "wrist_z": 0.3, "wrist_roll": 0.0,
               "wrist_pitch": 0.0, "wrist_yaw": 0.0, "object_x": 0.0, "object_y": 0.0,
               "object_z": 0.0, "object_roll": 0.0, "object_pitch": 0.0, "object_yaw": 0.0}
        for f, (x, y, z) in zip(FINGERS, tips, strict=True):
            row.update({f"{f}_x": x, f"{f}_y": y, f"{f}_z": z, f"{f}_roll": 0.0,
                        f"{f}_pitch": 0.0, f"{f}_yaw": 0.0, f"{f}_force": 1.0})
        rows.append(row)
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def test_replay_log_retargets_a_trial(hand, tmp_path):
    log = _log(hand, tmp_path / "demo.csv")
    out = replay_log(log, "t1", every=1, record=tmp_path / "replay.gif")
    assert out["frames"] == 3
    assert out["max_error"] < 1e-3
    assert (tmp_path / "replay.gif").stat().st_size > 0
    with pytest.raises(ValueError, match="trial 'nope' is not in demo.csv"):
        replay_log(log, "nope")


# ----------------------------------------------------------------------------- results


@pytest.fixture
def executed(tmp_path):
    """A box, its grasp list (one top power grasp g3) and the result of executing it."""
    from graspkb.synthesis.cli import main

    box = standing_box_urdf(tmp_path)
    grasps = write_grasp_list(tmp_path / "grasps.json", [top_grasp()])
    result = tmp_path / "result.json"
    assert main(["execute", str(box), "--grasps", str(grasps), "--json", str(result)]) == 0
    return box, grasps, result


def _requery(grasps):
    """Overwrite the grasp list, as `graspkb query` on another object would: rank 1 is
    now a lateral pinch (g16) 0.5 m away."""
    write_grasp_list(grasps, [top_grasp("g16", offset=(0.0, 0.5, 0.0))])


def test_replay_runs_the_executed_grasps_not_the_list_as_it_is_now(executed, capsys):
    from graspkb.synthesis.cli import main

    _, grasps, result = executed
    capsys.readouterr()
    _requery(grasps)
    assert main(["replay", str(result)]) == 0
    out = capsys.readouterr().out
    assert "g3 " in out and "g16" not in out and "lifted" in out


def _older(result, keep_hash=False):
    """The result as graspkb wrote it before results held their grasps."""
    doc = json.loads(result.read_text())
    for key in ("world_T_object", "model", "seed") + (() if keep_hash else ("grasps_sha256",)):
        doc.pop(key, None)
    for a in doc["attempts"]:
        for key in ("object_T_pregrasp", "object_T_grasp", "aperture", "depth"):
            a.pop(key, None)
    path = result.with_name("hashed.json" if keep_hash else "older.json")
    path.write_text(json.dumps(doc))
    return path


def test_an_older_result_replays_from_its_list_while_the_list_holds_its_grasps(executed,
                                                                               capsys):
    from graspkb.synthesis.cli import main

    _, grasps, result = executed
    older, hashed = _older(result), _older(result, keep_hash=True)
    capsys.readouterr()
    assert main(["replay", str(older)]) == 0
    assert "lifted" in capsys.readouterr().out
    _requery(grasps)
    assert main(["replay", str(older)]) == 2
    assert ("grasps.json changed since older.json was executed: rank 1 was g3 top on whole, "
            "is now g16 top on whole") in capsys.readouterr().err
    assert main(["replay", str(hashed)]) == 2
    assert "(its hash differs)" in capsys.readouterr().err


@pytest.mark.parametrize(("attempts", "message"), [
    (["x"], ": attempts/0: must be an object, got 'x'"),
    ([], ": attempts: must hold at least 1 items, got 0"),
    ([{"rank": "1", "grasp": "g3"}], ": attempts/0/rank: must be an integer, got '1'"),
    ([{"rank": 1}], ': attempts/0: lacks "grasp"'),
    ([{"rank": 0, "grasp": "g3"}], ": attempts/0/rank: must be >= 1, got 0"),
])
def test_a_malformed_result_is_one_line_exit_2(tmp_path, capsys, attempts, message):
    from graspkb.synthesis.cli import main

    path = tmp_path / "r.json"
    path.write_text(json.dumps({"graspkb": "execution-result", "version": 1,
                                "object": "mug", "attempts": attempts}))
    assert main(["replay", str(path)]) == 2
    err = capsys.readouterr().err
    assert err == f"graspkb: error: {path}{message}\n"


def test_a_result_of_execute_task_replays(tmp_path, capsys):
    from graspkb.synthesis.cli import main

    result = tmp_path / "rmug.json"
    assert main(["execute", "mug", "--task", "pick_lift", "--attempts", "1", "--seed", "2",
                 "--json", str(result)]) == 0
    first = capsys.readouterr().out.splitlines()[1]  # the attempt's row
    doc = json.loads(result.read_text())
    assert doc["grasps"] is None and doc["seed"] == 2 and doc["model"]["parts"]
    assert main(["replay", str(result)]) == 0
    again = capsys.readouterr().out.splitlines()[1]
    # the same grasp on the same instance (seed 2), with the same outcome
    assert again.split()[:7] == first.split()[:7]  # all but the wall time and reason


def _replayed_hand(monkeypatch):
    import graspkb.synthesis.execution

    hands = []
    monkeypatch.setattr(graspkb.synthesis.execution, "execute",
                        lambda grasps, obj, **kw: hands.append(kw["hand"]) or [])
    return hands


def test_an_older_result_replays_with_its_lists_hand(executed, monkeypatch):
    # Results written before they recorded the hand: the grasp list's (as replay did then)
    from graspkb.synthesis.replay import replay_result

    _, grasps, result = executed
    older = _older(result)
    doc = json.loads(older.read_text())
    del doc["hand"]
    older.write_text(json.dumps(doc))
    listed = json.loads(grasps.read_text())
    listed["hand"] = "left"
    grasps.write_text(json.dumps(listed))
    hands = _replayed_hand(monkeypatch)
    replay_result(older)
    replay_result(result)  # it records the right hand: that one, whatever the list says
    listed["hand"] = None
    grasps.write_text(json.dumps(listed))
    replay_result(older)  # neither says: the right hand
    assert hands == ["left", "right", "right"]


@pytest.mark.parametrize(("edit", "message"), [
    ({"seed": True}, ": seed: must be an integer, got true"),
    ({"seed": -1}, ": seed: must be >= 0, got -1"),
    ({"seed": 1.5}, ": seed: must be an integer, got 1.5"),
    ({"hand": "both"}, ": hand: must be one of null, right, left, got 'both'"),
    ({"model": [1]}, ": model: must be an object or null, got a list of 1"),
    ({"model": {"parts": [1]}}, ": model/parts/0: must be an object, got 1"),
    ({"attempts.aperture": [1]}, ': grasp 1: "aperture" must be a number (m), got [1]'),
    ({"attempts.depth": {}}, ': grasp 1: "depth" must be a number (m), got {}'),
])
def test_a_malformed_result_field_is_one_line_exit_2(executed, capsys, edit, message):
    from graspkb.synthesis.cli import main

    _, _, result = executed
    doc = json.loads(result.read_text())
    for key, value in edit.items():
        if key.startswith("attempts."):
            doc["attempts"][0][key.split(".")[1]] = value
        else:
            doc[key] = value
    result.write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["replay", str(result)]) == 2
    assert capsys.readouterr().err == f"graspkb: error: {result}{message}\n"


def test_a_cloud_result_replays_from_another_folder_and_says_when_its_cloud_is_gone(
        tmp_path, monkeypatch, capsys):
    # The result names its cloud from its own folder (object.ply): replay finds it there
    # from any folder; a cloud found nowhere says --object; a scale of 0 in
    # the result is refused (the list's must be > 0 too).
    import shutil

    from graspkb.synthesis.cli import main
    from graspkb.synthesis.experiments.default_kb import bundled_data_dir

    shutil.copy(bundled_data_dir() / "samples" / "mug_partial.ply", tmp_path / "object.ply")
    monkeypatch.chdir(tmp_path)
    assert main(["query", "object.ply", "--json", "grasps.json"]) == 0
    assert main(["execute", "object.ply", "--grasps", "grasps.json", "--attempts", "1",
                 "--json", "result.json"]) == 0
    (tmp_path / "other").mkdir()
    monkeypatch.chdir(tmp_path / "other")
    capsys.readouterr()
    assert main(["replay", "../result.json"]) == 0
    assert "lifted" in capsys.readouterr().out
    doc = json.loads((tmp_path / "result.json").read_text())
    (tmp_path / "zero.json").write_text(json.dumps({**doc, "scale": 0}))
    assert main(["replay", "../zero.json"]) == 2
    assert 'scale: must be > 0, got 0' in capsys.readouterr().err
    (tmp_path / "object.ply").rename(tmp_path / "moved.ply")
    assert main(["replay", "../result.json"]) == 2
    assert capsys.readouterr().err == (
        "graspkb: error: ../result.json was executed on an object file that is not in its "
        "folder; pass --object CLOUD_OR_OBJECT\n")


def test_the_files_a_result_names_are_read_only_in_its_folder(executed, tmp_path, capsys):
    # A result names its object and grasp list from its own folder. Moved into sub/ and
    # naming ../box.urdf (or an absolute path, or a link out of sub/), it is refused with
    # one line naming the option; --allow-outside follows the name.
    from graspkb.synthesis.cli import main

    box, grasps, result = executed
    doc = json.loads(result.read_text())
    assert (doc["object"], doc["grasps"]) == ("box.urdf", "grasps.json")
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "link.urdf").symlink_to(box)
    moved = sub / "r.json"
    refused = (f"graspkb: error: {moved} names its object outside its own folder; graspkb "
               "follows such paths only with --allow-outside (or name the object on the "
               "command line)\n")
    capsys.readouterr()
    for name in ("../box.urdf", str(box), "link.urdf", "/etc/passwd"):
        moved.write_text(json.dumps({**doc, "object": name}))
        assert main(["replay", str(moved)]) == 2
        assert capsys.readouterr().err == refused
    moved.write_text(json.dumps({**doc, "object": "../box.urdf"}))
    assert main(["replay", str(moved), "--allow-outside"]) == 0
    assert "lifted" in capsys.readouterr().out
    # an older result (no poses) reads its grasp list: in its folder only, too
    older = json.loads(_older(result).read_text())
    moved.write_text(json.dumps({**older, "object": "link.urdf", "grasps": "../grasps.json"}))
    assert main(["replay", str(moved)]) == 2
    assert capsys.readouterr().err == (
        f"graspkb: error: {moved} names its grasp list outside its own folder; graspkb "
        "follows such paths only with --allow-outside (or name the grasp list on the "
        "command line)\n")


def test_a_cloud_a_result_names_is_not_quoted_when_it_cannot_be_read(executed, tmp_path,
                                                                       capsys):
    # The reader's message could quote the file's lines; the error says what it is only.
    from graspkb.synthesis.cli import main

    _, _, result = executed
    doc = json.loads(result.read_text())
    secret = tmp_path / "secret.ply"
    secret.write_text("ply\nformat root:x:0:0:SECRET 1.0\nend_header\n")
    sq = {"a1": 0.03, "a2": 0.03, "a3": 0.06, "e1": 0.1, "e2": 0.1, "px": 0.0, "py": 0.0,
          "pz": 0.06, "phi": 0.0, "theta": 0.0, "psi": 0.0}
    result.write_text(json.dumps({**doc, "object": "secret.ply", "object_sha256": "0" * 64,
                                  "model": {"parts": [{"region": "whole",
                                                       "superquadric": sq}]}}))
    capsys.readouterr()
    assert main(["replay", str(result)]) == 2
    assert capsys.readouterr().err == (f"graspkb: error: {result}: the cloud it names cannot "
                                       "be read as a point cloud; pass --object CLOUD\n")
