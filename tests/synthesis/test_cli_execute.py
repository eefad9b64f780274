"""graspkb execute / evaluate / replay on the command line: what is simulated, what is
refused (one line, exit status 2) and what is written."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from graspkb.decomposition import save_cloud
from graspkb.synthesis.cli import main
from tests.synthesis.shapes import box, cylinder, standing_box_urdf, top_grasp, write_grasp_list


def _cloud(path, sq, lift, n=3000):
    pts = sq.sample_surface(n, seed=0)
    pts[:, 2] += lift
    save_cloud(path, pts)
    return path


@pytest.fixture
def queried(tmp_path, kb_path):
    """A standing can (r 3.5 cm, 12 cm tall) and its grasp list."""
    can = _cloud(tmp_path / "can.ply", cylinder(0.035, 0.06, [0, 0, 0]), 0.06)
    grasps = tmp_path / "grasps.json"
    assert main(["query", str(can), "--kb", str(kb_path), "--json", str(grasps)]) == 0
    return can, grasps


def _error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("graspkb: error: "), err
    return err


# ----------------------------------------------------------------------------- --grasps


def test_a_cloud_other_than_the_lists_is_refused(queried, tmp_path, capsys):
    # The body of a cloud is built from the list's superquadrics: a 9 x 6 x 4 cm brick
    # given with the can's list would be simulated as the can, and recorded as the brick.
    _, grasps = queried
    brick = _cloud(tmp_path / "brick.ply", box([0.045, 0.03, 0.02], [0, 0, 0]), 0.02, 2000)
    capsys.readouterr()
    assert main(["execute", str(brick), "--grasps", str(grasps), "--attempts", "1"]) == 2
    assert ("brick.ply is not the cloud grasps.json was computed on (can.ply): it has 2000 "
            "points, that one 3000; pass that cloud, or query brick.ply first") in _error(capsys)
    # as many points, but a 14 cm tall box: its points lie centimetres off the can's parts
    tall = _cloud(tmp_path / "tall.ply", box([0.05, 0.05, 0.07], [0, 0, 0]), 0.07)
    assert main(["execute", str(tall), "--grasps", str(grasps), "--attempts", "1"]) == 2
    assert "tall.ply is not the cloud grasps.json was computed on (can.ply): its points " \
           "lie" in _error(capsys)


def _no_simulation(monkeypatch):
    """execute records what it was given instead of simulating (the checks come first)."""
    import graspkb.synthesis.execution

    calls = []
    monkeypatch.setattr(graspkb.synthesis.execution, "execute",
                        lambda grasps, obj, **kw: calls.append((obj, kw)) or [])
    return calls


def test_the_lists_cloud_rewritten_under_its_name_is_refused(queried, tmp_path, monkeypatch,
                                                             capsys):
    # c.ply queried, then another cloud saved over c.ply: the name matches, the bytes do
    # not, so the cloud is checked, and it is not the can's (the review's mug and bottle)
    can, grasps = queried
    calls = _no_simulation(monkeypatch)
    copy = tmp_path / "copy.ply"
    copy.write_bytes(can.read_bytes())
    assert main(["execute", str(copy), "--grasps", str(grasps)]) == 0  # the same bytes
    assert len(calls) == 1
    _cloud(can, box([0.05, 0.05, 0.07], [0, 0, 0]), 0.07)  # 3000 points, 14 cm tall
    capsys.readouterr()
    assert main(["execute", str(can), "--grasps", str(grasps)]) == 2
    assert ("can.ply is not the cloud grasps.json was computed on (the file changed since): "
            "its points lie") in _error(capsys)
    assert len(calls) == 1


def test_a_cloud_queried_in_millimetres_executes_at_its_scale(
        tmp_path, kb_path, monkeypatch, capsys):
    pts = cylinder(0.035, 0.06, [0, 0, 0]).sample_surface(3000, seed=0) + [0.0, 0.0, 0.06]
    mm = save_cloud(tmp_path / "can_mm.ply", pts * 1000.0)
    grasps = tmp_path / "g.json"
    assert main(["query", str(mm), "--scale", "0.001", "--kb", str(kb_path), "--json",
                 str(grasps)]) == 0
    calls = _no_simulation(monkeypatch)
    assert main(["execute", str(mm), "--grasps", str(grasps)]) == 0  # its hash
    assert main(["execute", str(mm), "--grasps", str(grasps), "--scale", "0.001"]) == 0
    # the same points in another file: checked against the parts, at the scale given
    pcd = save_cloud(tmp_path / "can_mm.pcd", pts * 1000.0)
    capsys.readouterr()
    assert main(["execute", str(pcd), "--grasps", str(grasps), "--scale", "0.001"]) == 0
    assert len(calls) == 3
    assert json.loads(grasps.read_text())["scale"] == 0.001  # query keeps its --scale
    # a list that holds its scale: the cloud is read at it, and --scale must agree
    assert main(["execute", str(pcd), "--grasps", str(grasps)]) == 0
    assert main(["execute", str(pcd), "--grasps", str(grasps), "--scale", "0.01"]) == 2
    assert ("--scale 0.01 differs from the scale 0.001 g.json was queried at; leave --scale "
            "out") in _error(capsys)
    assert len(calls) == 4
    # a list written without its scale (by Python, or an older graspkb): a hint
    _edited(grasps, lambda d: d.pop("scale"))
    assert main(["execute", str(pcd), "--grasps", str(grasps)]) == 2
    assert "(in millimetres? add --scale 0.001)" in _error(capsys)
    assert len(calls) == 4


def test_replay_refuses_the_cloud_rewritten_since_it_was_executed(queried, tmp_path,
                                                                  monkeypatch, capsys):
    can, grasps = queried
    result = tmp_path / "r.json"
    assert main(["execute", str(can), "--grasps", str(grasps), "--attempts", "1", "--json",
                 str(result)]) == 0
    doc = json.loads(result.read_text())
    assert doc["object_points"] == 3000 and len(doc["object_sha256"]) == 64
    calls = _no_simulation(monkeypatch)
    assert main(["replay", str(result)]) == 0 and len(calls) == 1
    _cloud(can, box([0.05, 0.05, 0.07], [0, 0, 0]), 0.07)
    capsys.readouterr()
    assert main(["replay", str(result)]) == 2
    assert "can.ply is not the cloud r.json was computed on" in _error(capsys)
    doc["object_sha256"] = 5
    result.write_text(json.dumps(doc))
    assert main(["replay", str(result)]) == 2
    assert f'{result}: object_sha256: must be text or null, got 5' in _error(capsys)


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d.update(object=[1]), ": object: must be an object or null, got a list of 1"),
    (lambda d: d["object"].update(parts="abc"),
     ": object/parts: must be a list or null, got 'abc'"),
    (lambda d: d["object"]["parts"].__setitem__(0, [1]),
     ": object/parts/0: must be an object, got a list of 1"),
    (lambda d: d["object"]["parts"][0].update(points="many"),
     ": object/parts/0/points: must be an integer or null, got 'many'"),
])
def test_a_malformed_object_in_the_list_is_one_line(queried, capsys, edit, message):
    assert message in _execute_edited(queried, capsys, edit)


def _execute_edited(queried, capsys, edit):
    """Edit the queried can's grasp list, execute it: exit status 2; the one-line error."""
    can, grasps = queried
    _edited(grasps, edit)
    capsys.readouterr()
    assert main(["execute", str(can), "--grasps", str(grasps)]) == 2
    return _error(capsys)


def _edited(grasps, edit):
    doc = json.loads(grasps.read_text())
    edit(doc)
    grasps.write_text(json.dumps(doc))
    return grasps


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d.pop("world_T_object"),
     ': lacks "world_T_object"'),
    (lambda d: d.pop("grasps"), ': lacks "grasps"'),
    (lambda d: d["grasps"][0].update(approach="bottom"),
     ": grasps/0/approach: must be one of top, side, got 'bottom'"),
    (lambda d: d["grasps"][0].update(part="handle"),  # no region
     ": grasps/0/part: must be one of top, middle, bottom, whole, got 'handle'"),
    (lambda d: d["grasps"][0].update(part="whole"),  # a region, not one of the can's parts
     ": grasps[0] (rank 1): \"part\" must be one of the object's parts top, middle, bottom, "
     "got 'whole'"),
    (lambda d: d["grasps"][0].update(variant="under"),
     ": grasps/0/variant: must be one of null, right, left, front, back, got 'under'"),
    (lambda d: d.update(hand="middle"),
     ": hand: must be one of null, right, left, got 'middle'"),
    (lambda d: d["grasps"].__setitem__(0, "x"), ": grasps/0: must be an object, got 'x'"),
    (lambda d: d["grasps"][0].pop("object_T_grasp"),
     ': grasps/0: lacks "object_T_grasp"'),
])
def test_a_malformed_grasp_list_names_its_file_and_field(queried, capsys, edit, message):
    _, grasps = queried
    assert f"{grasps}{message}" in _execute_edited(queried, capsys, edit)


def test_kb_applies_to_task_only(queried, capsys):
    can, grasps = queried
    capsys.readouterr()
    assert main(["execute", str(can), "--grasps", str(grasps), "--kb", "nosuch.sqlite"]) == 2
    assert "--kb applies to --task" in _error(capsys)


# ----------------------------------------------------------------------------- --task


def test_task_on_a_mesh_queries_the_sensors_view_and_simulates_the_mesh(tmp_path, capsys):
    import trimesh

    mesh = tmp_path / "brick.obj"
    trimesh.creation.box(extents=(0.05, 0.05, 0.10)).export(mesh)  # centred: half below z=0
    result = tmp_path / "r.json"
    assert main(["execute", str(mesh), "--task", "pick_lift", "--attempts", "1",
                 "--json", str(result)]) == 0
    assert "attempt(s)" in capsys.readouterr().out
    doc = json.loads(result.read_text())
    assert doc["object"] == "brick.obj" and len(doc["attempts"]) == 1
    # the grasps' frame is in the mesh's own, where the brick's centre is at z = 0: the
    # view's centroid lies within 2 cm of it (5.1 cm up in the table frame the view was
    # taken in; the simulation raises the body and the frame by that again)
    assert abs(doc["world_T_object"][2][3]) < 0.02


def test_task_names_what_it_takes(tmp_path, capsys):
    urdf = standing_box_urdf(tmp_path)
    assert main(["execute", str(urdf), "--task", "pick_lift"]) == 2
    assert "box.urdf: a URDF needs --grasps" in _error(capsys)
    assert main(["execute", str(tmp_path / "nosuch.ply"), "--task", "pick_lift"]) == 2
    assert f"object file not found: {tmp_path / 'nosuch.ply'}" in _error(capsys)
    assert main(["execute", "teapot", "--task", "pick_lift"]) == 2
    assert "unknown object 'teapot': without --grasps the object is a point cloud, a " \
           "triangle mesh or a bundled object (bottle" in _error(capsys)


def test_task_tries_the_5_best_unless_attempts_says_otherwise(monkeypatch, capsys):
    import graspkb.synthesis.planning.query

    asked = []
    monkeypatch.setattr(graspkb.synthesis.planning.query, "synthesize",
                        lambda *a, top_k=None, **k: asked.append(top_k) or [])
    assert main(["execute", "can", "--task", "pick_lift"]) == 1  # no grasp: exit 1
    assert main(["execute", "can", "--task", "pick_lift", "--attempts", "7"]) == 1
    assert asked == [5, 7]
    with pytest.raises(SystemExit):
        main(["execute", "-h"])
    assert "(default: every grasp of --grasps; with --task the 5 best)" in " ".join(
        capsys.readouterr().out.split())


# ----------------------------------------------------------------------------- evaluate


@pytest.mark.parametrize("objects", ["", ","])
def test_evaluate_without_objects_exits_2(objects, capsys):
    assert main(["evaluate", "--objects", objects, "--instances", "1"]) == 2
    assert f"--objects {objects!r} names no object" in _error(capsys)


# ----------------------------------------------------------------------------- outputs


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux's /proc")
def test_unwritable_outputs_fail_before_the_work(queried, monkeypatch, capsys):
    import graspkb.synthesis.evaluation
    import graspkb.synthesis.execution

    def no_work(*args, **kwargs):
        raise AssertionError("the command ran before its output was checked")

    monkeypatch.setattr(graspkb.synthesis.evaluation, "evaluate", no_work)
    monkeypatch.setattr(graspkb.synthesis.execution, "execute", no_work)
    can, grasps = queried
    capsys.readouterr()
    for argv in (["execute", str(can), "--grasps", str(grasps), "--json", "/proc/x.json"],
                 ["evaluate", "--objects", "mug", "--instances", "1", "--json", "/proc/e.json"],
                 ["query", str(can), "--json", "/proc/x.json"],
                 ["decompose", str(can), "--json", "/proc/x.json"],
                 ["clean", str(can), "-o", "/proc/c.ply"],
                 ["clean", str(can), "-o", str(can.with_name("c.ply")), "--level",
                  "--transform", "/proc/t.json"]):
        assert main(argv) == 2, argv
        path = argv[-1]
        assert f"cannot write {path}: its folder /proc is not writable" in _error(capsys)


def test_an_output_file_that_is_a_folder_is_refused(queried, tmp_path, capsys):
    can, _ = queried
    (tmp_path / "out").mkdir()
    capsys.readouterr()
    assert main(["query", str(can), "--json", str(tmp_path / "out")]) == 2
    assert f"cannot write {tmp_path / 'out'}: it is a directory" in _error(capsys)


def test_record_without_a_suffix_is_a_folder_of_frames(tmp_path, monkeypatch, capsys):
    box_urdf = standing_box_urdf(tmp_path)
    grasps = write_grasp_list(tmp_path / "grasps.json", [top_grasp()])
    monkeypatch.chdir(tmp_path)
    assert main(["execute", str(box_urdf), "--grasps", str(grasps), "--attempts", "1",
                 "--record", "DIR"]) == 0
    frames = sorted(p.name for p in (tmp_path / "DIR").iterdir())
    out = capsys.readouterr().out
    assert f"wrote {len(frames)} frames to DIR/ (frame_0000.png ... {frames[-1]})" in out
    assert len(frames) > 20 and frames[0] == "frame_0000.png"
    assert not list(tmp_path.glob("DIR_*.png"))  # none beside it


# ----------------------------------------------------------------------------- query --frame


def test_a_frame_file_of_another_version_is_refused(queried, tmp_path, capsys):
    can, _ = queried
    frame = tmp_path / "frame.json"
    frame.write_text(json.dumps({"graspkb": "frame", "version": 2,
                                 "world_T_input": np.eye(4).tolist()}))
    capsys.readouterr()
    assert main(["query", str(can), "--frame", str(frame), "--json",
                 str(tmp_path / "g.json")]) == 2
    assert f"{frame}: frame-file version 2 is not supported (expected 1)" in _error(capsys)
