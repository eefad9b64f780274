"""``graspkb datasets …`` commands: outputs, and exit status 2 on bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd

from synthesis.cli import main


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
    from decomposition import load_cloud

    out = tmp_path / "bottle.ply"
    assert main(["datasets", "cloud", "bottle", "--resolution", "160x120", "-o", str(out)]) == 0
    points, colors = load_cloud(out)
    assert len(points) > 1000 and colors is not None
    assert points[:, 2].max() < 0.215 and points[:, 2].min() > -0.005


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
    assert "exists; pass overwrite=True (--overwrite)" in capsys.readouterr().err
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
    from kb import KnowledgeBase

    path = tmp_path / "kb.sqlite"
    KnowledgeBase.open(path, create=True).close()
    assert main(["datasets", "practice", "--kb", str(path), "--objects", "can",
                 "--instances", "1", "--top", "2", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "of   2 lifted" in out and "2 trials" in out
    with KnowledgeBase.open(path) as kb:
        assert len(kb.table("rank_pool_trials")) == 2
    assert main(["datasets", "practice", "--kb", "default", "--objects", "can"]) == 2
    assert "read-only" in capsys.readouterr().err
    assert main(["datasets", "practice", "--kb", str(path), "--objects", "teapot"]) == 2
    assert "unknown objects ['teapot']" in capsys.readouterr().err
    assert main(["datasets", "practice", "--kb", str(tmp_path / "none.sqlite")]) == 2
    assert "not found" in capsys.readouterr().err
