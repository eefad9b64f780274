"""``graspkb datasets …`` commands: outputs, and exit status 2 on bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd

from graspkb.synthesis.cli import main


def test_objects_lists_sizes_parts_and_mass(capsys):
    assert main(["datasets", "objects"]) == 0
    out = capsys.readouterr().out
    assert "bottle" in out and "neck (top)" in out and "0.530" in out
    assert "mug" in out and "handle (top)" in out


def test_mesh_writes_obj_and_urdf(tmp_path, capsys):
    assert main(["datasets", "mesh", "can", "-o", str(tmp_path / "can.obj")]) == 0
    assert (tmp_path / "can.obj").stat().st_size > 1000
    assert main(["datasets", "mesh", "hammer", "--seed", "2", "-o",
                 str(tmp_path / "u" / "hammer.urdf")]) == 0
    assert len(list((tmp_path / "u").glob("hammer_collision_*.obj"))) == 3
    assert "3 convex pieces" in capsys.readouterr().out


def test_cloud_writes_a_ply_that_loads(tmp_path):
    from graspkb.decomposition import load_cloud

    out = tmp_path / "bottle.ply"
    assert main(["datasets", "cloud", "bottle", "--resolution", "160x120", "-o", str(out)]) == 0
    points, colors = load_cloud(out)
    assert len(points) > 1000 and colors is not None
    assert points[:, 2].max() < 0.215 and points[:, 2].min() > -0.005


def test_a_camera_frame_scan_levelled_by_clean_is_the_world_cloud(tmp_path, capsys):
    # The sensor's own frame (z forward, y down), table included, then graspkb clean
    # --level: the levelled cloud is the world-frame one up to a yaw and a shift on the
    # table, so heights and horizontal distances from the camera's foot are the same.
    import numpy as np

    from graspkb.decomposition import load_cloud

    args = ["datasets", "cloud", "can", "--resolution", "160x120", "--noise", "none"]
    world, scan, level = (tmp_path / f"{n}.ply" for n in ("world", "scan", "level"))
    assert main([*args, "-o", str(world)]) == 0
    assert main([*args, "--table", "--frame", "camera", "-o", str(scan)]) == 0
    assert "camera frame" in capsys.readouterr().out
    cam_points, _ = load_cloud(scan)
    assert cam_points[:, 2].min() > 0.3  # depth along the view: the scan is not z up
    frame = tmp_path / "frame.json"
    assert main(["clean", str(scan), "-o", str(level), "--level", "--transform",
                 str(frame)]) == 0
    assert "sensor 0.400 m above the table" in capsys.readouterr().out  # SENSOR_DEFAULT_OFFSET
    got, _ = load_cloud(level)
    ref, _ = load_cloud(world)
    ref = ref[ref[:, 2] > 0.006]  # clean keeps what is clear of the table band
    assert abs(len(got) - len(ref)) < 0.02 * len(ref)
    for q in (0.05, 0.5, 0.95):
        assert abs(np.quantile(got[:, 2], q) - np.quantile(ref[:, 2], q)) < 0.002
    # horizontal distance from the camera's foot, the levelled frame's origin: the camera
    # sits 0.6 m in front (-x) of the can's bounding-box centre
    lo, hi = ref.min(axis=0), ref.max(axis=0)
    foot = np.array([(lo[0] + hi[0]) / 2 - 0.6, (lo[1] + hi[1]) / 2])
    r_ref = np.linalg.norm(ref[:, :2] - foot, axis=1)
    r_got = np.linalg.norm(got[:, :2], axis=1)
    for q in (0.05, 0.5, 0.95):
        assert abs(np.quantile(r_got, q) - np.quantile(r_ref, q)) < 0.004
    assert main(["datasets", "cloud", "can", "--view", "full", "--frame", "camera", "-o",
                 str(tmp_path / "f.ply")]) == 2
    assert "--frame camera needs --view partial" in capsys.readouterr().err
    # the grasps back in the camera's frame: a query with the frame file writes them
    import json

    grasps = tmp_path / "grasps.json"
    assert main(["query", str(level), "--top", "3", "--json", str(grasps), "--frame",
                 str(frame)]) == 0
    data = json.loads(grasps.read_text())
    world_T_input = np.array(json.loads(frame.read_text())["world_T_input"])
    np.testing.assert_allclose(np.array(data["input_T_world"]) @ world_T_input, np.eye(4),
                               atol=1e-12)
    first = data["grasps"][0]
    expected = (np.linalg.inv(world_T_input) @ np.array(data["world_T_object"])
                @ np.array(first["object_T_grasp"]))
    np.testing.assert_allclose(first["input_T_grasp"], expected, atol=1e-12)
    # the wrist in the camera frame: in front of it (z along the view), 0.4-0.8 m away
    assert 0.3 < first["input_T_grasp"][2][3] < 0.8
    assert main(["query", str(level), "--frame", str(frame)]) == 2
    assert "--frame adds sensor-frame poses to the --json output" in capsys.readouterr().err
    assert main(["query", str(level), "--json", str(grasps), "--frame", str(grasps)]) == 2
    assert "is not a graspkb frame file" in capsys.readouterr().err


def test_demos_writes_the_set(tmp_path, capsys):
    out = tmp_path / "demos"
    assert main(["datasets", "demos", "--subjects", "1", "--objects", "cup", "-o",
                 str(out)]) == 0
    assert (out / "questionnaire.csv").is_file() and (out / "ground_truth.json").is_file()
    frame = pd.read_parquet(out / "logs" / "task_study.parquet")
    assert set(frame["object"]) == {"cup"}
    assert "trials" in capsys.readouterr().out


def test_bad_input_exits_2_with_one_line(tmp_path, capsys):
    assert main(["datasets", "mesh", "teapot", "-o", str(tmp_path / "t.obj")]) == 2
    err = capsys.readouterr().err
    assert "unknown object 'teapot'; valid objects: bottle" in err and err.count("\n") == 1
    assert main(["datasets", "mesh", "mug", "--scale", "50", "-o", str(tmp_path / "m.obj")]) == 2
    assert "objects must be between" in capsys.readouterr().err
    assert main(["datasets", "mesh", "mug", "-o", str(tmp_path / "m.stl")]) == 2
    assert "must end in .obj or .urdf" in capsys.readouterr().err
    (tmp_path / "exists").mkdir()
    assert main(["datasets", "demos", "--subjects", "1", "-o", str(tmp_path / "exists")]) == 2
    assert "exists; pass --overwrite (overwrite=True) to replace it" in capsys.readouterr().err
    assert main(["datasets", "demos", "--subjects", "0", "-o", str(tmp_path / "n")]) == 2
    assert "subjects must be an integer in 1..100" in capsys.readouterr().err
    cloud = tmp_path / "c.ply"
    cloud.write_text("x")
    assert main(["datasets", "cloud", "mug", "-o", str(cloud)]) == 2
    assert "exists; pass --overwrite" in capsys.readouterr().err


def test_console_script_runs():
    exe = Path(sys.executable).with_name("graspkb")
    result = subprocess.run([str(exe), "datasets", "mesh", "nope", "-o", "x.obj"],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 2
    assert result.stderr.startswith("graspkb: error: unknown object 'nope'")


def test_practice_fills_a_kbs_rank_pool_and_refuses_bad_input(tmp_path, capsys):
    from graspkb.kb import KnowledgeBase

    path = tmp_path / "kb.sqlite"
    KnowledgeBase.open(path, create=True).close()
    assert main(["datasets", "practice", "--kb", str(path), "--objects", "can",
                 "--instances", "1", "--top", "2", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "of   2 lifted" in out and "2 trials" in out
    with KnowledgeBase.open(path) as kb:
        assert list(kb.table("rank_pool_trials")["hand"]) == ["right"] * 2
    # the other hand adds its own trials, named in the provenance
    assert main(["datasets", "practice", "--kb", str(path), "--objects", "can", "--hand",
                 "left", "--keep", "--instances", "1", "--top", "1", "--workers", "1"]) == 0
    capsys.readouterr()
    with KnowledgeBase.open(path) as kb:
        assert sorted(kb.table("rank_pool_trials")["hand"]) == ["left", "right", "right"]
        assert kb.table("provenance")["file"].str.endswith("left hand").any()
        assert kb.meta("practice")["hand"] == "left"
    assert main(["datasets", "practice", "--kb", "default", "--objects", "can"]) == 2
    assert "read-only" in capsys.readouterr().err
    assert main(["datasets", "practice", "--kb", str(path), "--objects", "teapot"]) == 2
    assert "unknown objects ['teapot']" in capsys.readouterr().err
    assert main(["datasets", "practice", "--kb", str(tmp_path / "none.sqlite")]) == 2
    assert "not found" in capsys.readouterr().err


def test_demos_overwrite_replaces_only_a_demo_set(tmp_path, capsys):
    # --overwrite used to rmtree any folder: -o ~ would have wiped the home folder
    notes = tmp_path / "mine" / "notes.txt"
    notes.parent.mkdir()
    notes.write_text("keep me")
    argv = ["datasets", "demos", "--subjects", "1", "--objects", "can", "-o"]
    for extra in ([], ["--overwrite"]):
        assert main([*argv, str(notes.parent), *extra]) == 2
        err = capsys.readouterr().err
        assert "is not a demonstration set written by graspkb datasets demos (it holds " \
               "notes.txt, and no graspkb_demo_set.json); nothing was deleted" in err and \
            err.count("\n") == 1
    assert notes.read_text() == "keep me"
    # a set it wrote is replaced, and one with a file added to it is not
    out = tmp_path / "set"
    assert main([*argv, str(out)]) == 0
    assert main([*argv, str(out), "--overwrite", "--seed", "2"]) == 0
    assert capsys.readouterr().out.splitlines()[-7].startswith(
        "wrote 56 trials (")  # 53 shape demonstrations + one per task for the can
    (out / "logs" / "mine.txt").write_text("x")
    assert main([*argv, str(out), "--overwrite"]) == 2
    assert "(it holds logs/mine.txt, which its graspkb_demo_set.json does not list)" in \
        capsys.readouterr().err
    assert (out / "logs" / "mine.txt").exists() and (out / "trials.csv").exists()


def test_demos_overwrite_keeps_ones_own_files_under_a_sets_names(tmp_path, capsys):
    # the review's repro: this folder was deleted by --overwrite
    mine = tmp_path / "DIR"
    (mine / "models").mkdir(parents=True)
    (mine / "models" / "my_scanned_cup.obj").write_text("v 0 0 0\n")
    (mine / "questionnaire.csv").write_text("subject\n")
    assert main(["datasets", "demos", "-o", str(mine), "--overwrite", "--subjects", "1",
                 "--objects", "mug"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "(it holds models/my_scanned_cup.obj, questionnaire.csv, " \
        "and no graspkb_demo_set.json); nothing was deleted" in err
    assert (mine / "models" / "my_scanned_cup.obj").exists()
    assert (mine / "questionnaire.csv").read_text() == "subject\n"


def test_numeric_options_out_of_range_are_usage_errors(capsys):
    # argparse refuses them (exit 2) before anything runs: no build, no practice
    import pytest

    for argv in (["datasets", "build-default-kb", "--practice-instances", "-1"],
                 ["datasets", "practice", "--kb", "x.sqlite", "--workers", "0"],
                 ["datasets", "practice", "--kb", "x.sqlite", "--workers", "-2"],
                 ["datasets", "practice", "--kb", "x.sqlite", "--instances", "0"],
                 ["datasets", "practice", "--kb", "x.sqlite", "--top", "0"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "argument --practice-instances: expected an integer >= 0, got '-1'" in err
    assert "argument --workers: expected an integer >= 1, got '-2'" in err
    # ... and the Python functions behind them, before any work
    from graspkb.datasets.default_kb import build_default_kb
    from graspkb.datasets.practice import practice

    with pytest.raises(ValueError, match="workers must be >= 1 .processes., got 0"):
        practice("x.sqlite", ["can"], 1, workers=0)
    with pytest.raises(ValueError, match="practice_instances must be >= 0"):
        build_default_kb("x.sqlite", practice_instances=-1)
