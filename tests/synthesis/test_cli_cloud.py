"""``graspkb info`` and ``graspkb clean``: output, written files and exit codes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from graspkb.decomposition.io import load_cloud, save_cloud
from graspkb.synthesis.cli import main


@pytest.fixture
def scene(tmp_path, rng):
    """A 0.6 m square table z = 0 (2000 points, 1 mm noise) and a 10 x 6 x 8 cm block of
    500 points above z = 1 cm, with colour."""
    table = np.column_stack([rng.uniform(-0.3, 0.3, (2000, 2)), rng.normal(0, 0.001, 2000)])
    block = rng.uniform([-0.05, -0.03, 0.01], [0.05, 0.03, 0.08], (500, 3))
    colors = rng.integers(0, 256, (2500, 3)).astype(np.uint8)
    return save_cloud(tmp_path / "scene.ply", np.vstack([table, block]), colors)


def test_info_prints_count_bounds_colour_and_units(scene, capsys):
    assert main(["info", str(scene)]) == 0
    out = capsys.readouterr().out
    assert "points:   2500" in out
    assert "colour:   yes" in out
    assert "units:    metres" in out
    assert "frame:    table frame, z up" in out
    extents = [float(v) for v in out.split("extents:")[1].split("[")[1].split("]")[0].split(",")]
    assert extents[0] == pytest.approx(0.6, abs=0.01)


def test_info_guesses_millimetres(tmp_path, capsys, rng):
    path = save_cloud(tmp_path / "mm.pcd", rng.uniform(0, 500, (100, 3)))
    assert main(["info", str(path)]) == 0
    captured = capsys.readouterr()
    assert "probably millimetres" in captured.out and "--scale 0.001" in captured.out
    assert main(["info", str(path), "--scale", "0.001"]) == 0
    assert "units:    metres" in capsys.readouterr().out


def test_clean_removes_the_table_and_writes_the_block(scene, tmp_path, capsys):
    out = tmp_path / "clean.pcd"
    assert main(["clean", str(scene), "-o", str(out), "--voxel", "0.003", "--remove-table",
                 "--crop=-1,1,-1,1,-1,1"]) == 0
    text = capsys.readouterr().out
    assert "table:" in text and "voxel:" in text and "crop:" in text
    points, colors = load_cloud(out)
    assert colors is not None and len(points) == len(colors)
    assert 450 <= len(points) <= 500  # the block, a few points merged by the voxels
    assert points[:, 2].min() > 0.005
    assert f"wrote {len(points)} points" in text


def test_clean_with_outliers_and_ascii_ply(scene, tmp_path, capsys):
    out = tmp_path / "clean.ply"
    assert main(["clean", str(scene), "-o", str(out), "--outliers", "--ascii"]) == 0
    assert "outliers:" in capsys.readouterr().out
    assert b"format ascii 1.0" in out.read_bytes()[:60]


def test_clean_level_turns_a_camera_frame_scene_into_the_table_frame(scene, tmp_path, capsys):
    import json

    points, colors = load_cloud(scene)
    # a camera 0.5 m in front of the block (on -x) and 0.4 m up, looking at it: x right,
    # y down, z along the view
    from graspkb.datasets.sensor import look_at

    world_T_camera = look_at([-0.5, 0.0, 0.4], [0.0, 0.0, 0.0])
    cam_file = save_cloud(tmp_path / "cam.ply",
                          (points - world_T_camera[:3, 3]) @ world_T_camera[:3, :3], colors)
    assert main(["info", str(cam_file)]) == 0
    assert "frame:    not the table frame: the lowest point is at z = " in \
        capsys.readouterr().out
    out, frame = tmp_path / "level.ply", tmp_path / "frame.json"
    assert main(["clean", str(cam_file), "-o", str(out), "--level", "--transform",
                 str(frame)]) == 0
    text = capsys.readouterr().out
    assert "level:" in text and "sensor 0.400 m above the table" in text
    block, _ = load_cloud(out)
    assert len(block) == 500  # the table band dropped, the block (1-8 cm up) kept
    # the block 0.5 m in front of the origin (the camera's foot), on the table
    np.testing.assert_allclose(block.min(axis=0), [0.45, -0.03, 0.01], atol=0.003)
    np.testing.assert_allclose(block.max(axis=0), [0.55, 0.03, 0.08], atol=0.003)
    data = json.loads(frame.read_text())
    assert data["graspkb"] == "frame"
    T = np.array(data["world_T_input"])
    np.testing.assert_allclose(T[:3, 3], [0.0, 0.0, 0.4], atol=0.002)  # the camera
    assert main(["clean", str(scene), "-o", str(out), "--transform", str(frame)]) == 2
    assert "--transform writes the --level transform; add --level" in capsys.readouterr().err


@pytest.mark.parametrize("argv, match", [
    (["info", "missing.ply"], "point cloud file not found: missing.ply"),
    (["clean", "{scene}", "-o", "out.xyz"], "output must be a .ply or .pcd file"),
    (["clean", "{scene}", "-o", "o.ply", "--crop=5,6,5,6,5,6"], "crop step removed every"),
])
def test_user_errors_exit_2_with_one_line(scene, tmp_path, monkeypatch, capsys, argv, match):
    monkeypatch.chdir(tmp_path)
    argv = [a.format(scene=scene) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1 and "Traceback" not in err


def test_bad_option_values_are_usage_errors(scene, capsys):
    for argv in (["clean", str(scene), "-o", "x.ply", "--voxel", "-1"],
                 ["clean", str(scene), "-o", "x.ply", "--crop", "1,2,3"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
    assert "expected six comma-separated numbers" in capsys.readouterr().err


def test_console_script_info(scene):
    script = Path(sys.executable).with_name("graspkb")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "graspkb.synthesis.cli"]
    run = subprocess.run(command + ["info", str(scene)], capture_output=True, text=True)
    assert run.returncode == 0 and "points:   2500" in run.stdout
    run = subprocess.run(command + ["info", str(scene) + ".nope"], capture_output=True,
                         text=True)
    assert run.returncode == 2 and run.stderr.startswith("graspkb: error:")


@pytest.fixture
def block(tmp_path, rng):
    """The scene's 10 x 6 x 8 cm block alone, its table removed (500 surface points, 1-8 cm
    up), in the world frame."""
    lo, hi = np.array([-0.05, -0.03, 0.01]), np.array([0.05, 0.03, 0.08])
    pts = rng.uniform(lo, hi, (500, 3))
    axis = rng.integers(0, 3, 500)
    pts[np.arange(500), axis] = np.where(rng.integers(0, 2, 500) == 1, hi[axis], lo[axis])
    return save_cloud(tmp_path / "block.ply", pts)


def test_clean_keeps_a_cloud_without_a_table(block, tmp_path, capsys, caplog):
    out = tmp_path / "out.ply"
    with caplog.at_level("WARNING"):
        assert main(["clean", str(block), "-o", str(out), "--remove-table"]) == 0
    assert "no table plane found" in caplog.text and "the points are kept" in caplog.text
    text = capsys.readouterr().out
    assert "table:      removed        0 -> 500 points (no table plane found)" in text
    assert len(load_cloud(out)[0]) == 500
    assert main(["clean", str(block), "-o", str(out), "--level"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("graspkb: error: clean --level: no table plane found") and \
        err.count("\n") == 1


def test_info_and_clean_report_nonfinite_points(tmp_path, capsys, rng):
    # 1000 points, every 4th row NaN (an organised sensor cloud's holes), written by hand:
    # save_cloud refuses non-finite points
    pts = rng.uniform(0.0, 0.1, (1000, 3))
    pts[::4] = np.nan
    path = tmp_path / "nan.ply"
    path.write_text("ply\nformat ascii 1.0\nelement vertex 1000\nproperty float x\nproperty "
                    "float y\nproperty float z\nend_header\n"
                    + "".join(f"{x:g} {y:g} {z:g}\n" for x, y, z in pts))
    assert main(["info", str(path)]) == 0
    assert "points:   750 (1000 in the file, 250 non-finite dropped)" in capsys.readouterr().out
    assert main(["clean", str(path), "-o", str(tmp_path / "n.ply")]) == 0
    text = capsys.readouterr().out
    assert f"loaded 1000 points from {path}" in text
    assert "non-finite: removed      250 -> 750 points" in text


def test_clean_refuses_a_voxel_the_size_of_the_cloud(scene, tmp_path, capsys):
    # the 0.6 m scene in 10 m voxels would be one point
    assert main(["clean", str(scene), "-o", str(tmp_path / "v.ply"), "--voxel", "10"]) == 2
    err = capsys.readouterr().err
    assert "the voxel step (10 m) left 1 of 2500 points, fewer than 30" in err
    assert not (tmp_path / "v.ply").exists()


def test_decompose_refuses_millimetres_a_lone_k_and_a_non_glb_export(block, tmp_path, capsys):
    points, _ = load_cloud(block)
    mm = save_cloud(tmp_path / "mm.ply", points * 1000.0)  # 100 "m" wide
    assert main(["decompose", str(mm)]) == 2
    err = capsys.readouterr().err
    assert "the cloud spans 100 m, more than 3 m: in millimetres, scale it by 0.001 " \
           "(--scale 0.001)" in err and "below the table" not in err
    assert main(["decompose", str(mm), "--scale", "0.001"]) == 0
    capsys.readouterr()
    assert main(["decompose", str(block), "--k", "2"]) == 2
    assert "--k sets the clusters of the Gaussian mixture: it needs --method gmm" in \
        capsys.readouterr().err
    assert main(["decompose", str(block), "--export", str(tmp_path / "x.ply")]) == 2
    assert "--export writes a GLB scene" in capsys.readouterr().err
    assert not (tmp_path / "x.ply").exists()
