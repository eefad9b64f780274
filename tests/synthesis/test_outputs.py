"""What the command line writes: never over one of its inputs, always whole or not at
all, and a failure is one line naming the file (issue 23)."""

from __future__ import annotations

import errno
import os
import shutil

import pytest

from graspkb.kb.files import file_sha256
from graspkb.synthesis.cli import main


@pytest.fixture
def cloud(tmp_path):
    from graspkb.synthesis.experiments.default_kb import bundled_data_dir

    path = tmp_path / "X.ply"
    shutil.copy(bundled_data_dir() / "samples" / "bottle_partial.ply", path)
    return path


def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("graspkb: error: "), err
    return err


# ------------------------------------------------------------------ no output over an input


@pytest.mark.parametrize("argv, out, inp", [
    (["query", "{X}", "--json", "{X}"], "--json", "CLOUD"),
    (["decompose", "{X}", "--json", "{X}"], "--json", "CLOUD"),
    (["decompose", "{X}", "--plot", "{X}"], "--plot", "CLOUD"),
    (["clean", "{X}", "-o", "{X}"], "--output", "CLOUD"),
    (["clean", "{X}", "-o", "{X}", "--level", "--transform", "{X}"], "--output", "CLOUD"),
    (["execute", "{X}", "--grasps", "{G}", "--json", "{G}"], "--json", "--grasps"),
    (["query", "{X}", "--frame", "{G}", "--json", "{G}"], "--json", "--frame"),
    (["replay", "{G}", "--record", "{G}"], "--record", "RESULT.JSON|LOG"),
])
def test_an_output_that_is_an_input_is_refused_before_any_work(cloud, tmp_path, capsys,
                                                               argv, out, inp):
    grasps = tmp_path / "G.json"
    grasps.write_text('{"graspkb": "grasp-list"}')
    before = {p: file_sha256(p) for p in (cloud, grasps)}
    argv = [a.replace("{X}", str(cloud)).replace("{G}", str(grasps)) for a in argv]
    assert main(argv) == 2
    err = _one_line(capsys)
    assert f"{out} " in err and f"is the input {inp} " in err, err
    assert "name another output file" in err
    assert {p: file_sha256(p) for p in (cloud, grasps)} == before  # nothing was written
    assert sorted(os.listdir(tmp_path)) == ["G.json", "X.ply"]


def test_an_output_linked_to_an_input_is_refused(cloud, tmp_path, capsys):
    symlink = tmp_path / "link.json"
    symlink.symlink_to(cloud)
    hard = tmp_path / "hard.json"
    os.link(cloud, hard)
    digest = file_sha256(cloud)
    for link in (symlink, hard):
        assert main(["query", str(cloud), "--json", str(link)]) == 2
        err = _one_line(capsys)
        assert err == (f"graspkb: error: --json {link} is the input CLOUD {cloud} (the same "
                       "file through a link): writing it would destroy what the command "
                       "reads; name another output file\n")
    assert file_sha256(cloud) == digest
    # ... and the other way round: the input named through the link
    assert main(["decompose", str(symlink), "--json", str(cloud)]) == 2
    assert f"is the input CLOUD {symlink} (the same file through a link)" in _one_line(capsys)


def test_two_outputs_that_are_one_file_are_refused(cloud, tmp_path, capsys):
    out = tmp_path / "same.png"
    assert main(["decompose", str(cloud), "--json", str(out), "--plot", str(out)]) == 2
    assert _one_line(capsys) == (f"graspkb: error: --json {out} and --plot {out} are the same "
                                 "file; give each output its own name\n")
    assert not out.exists()


def test_inputs_are_found_in_every_command_s_options(tmp_path, capsys):
    # learn reads a list of logs and a questionnaire; its KB is refused as a plot output
    # of kb plot (the KB is that command's input)
    kb = tmp_path / "k.sqlite"
    kb.write_bytes(b"not yet a kb")
    assert main(["kb", "plot", str(kb), "-o", str(kb)]) == 2
    assert f"--output {kb} is the input KB {kb}" in _one_line(capsys)
    assert kb.read_bytes() == b"not yet a kb"


# ----------------------------------------------------------------------------- atomic writes


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.mark.parametrize("option, name", [("--json", "model.json"), ("--plot", "parts.png"),
                                          ("--export", "scene.glb")])
def test_a_full_disk_leaves_the_old_output_and_names_it(cloud, tmp_path, capsys, monkeypatch,
                                                        option, name):
    out = tmp_path / name
    out.write_bytes(b"the old file")
    monkeypatch.setattr(os, "replace", _enospc)  # the rename fails as on a full disk
    assert main(["decompose", str(cloud), option, str(out)]) == 2
    assert _one_line(capsys).endswith(f"graspkb: error: {out}: No space left on device\n")
    assert out.read_bytes() == b"the old file"
    assert sorted(os.listdir(tmp_path)) == sorted(["X.ply", name])  # no temporary file


def test_a_write_failing_midway_leaves_the_old_file(cloud, tmp_path, capsys, monkeypatch):
    # The model's JSON holds an object json cannot encode after its first keys: json.dump
    # has written part of the file when it raises. The old file stays, the half one goes,
    # and the failure (a bug, not the user's) is one line with exit status 3.
    from graspkb.decomposition.model import ObjectModel

    out = tmp_path / "model.json"
    out.write_text("old")
    real = ObjectModel.to_dict
    monkeypatch.setattr(ObjectModel, "to_dict", lambda self: {**real(self), "z": object()})
    assert main(["decompose", str(cloud), "--json", str(out)]) == 3
    assert _one_line(capsys) == ("graspkb: error: internal error (TypeError: Object of type "
                                 "object is not JSON serializable); rerun with -v for the "
                                 "traceback\n")
    assert out.read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["X.ply", "model.json"]


def test_grasp_lists_and_frames_are_written_whole_or_not_at_all(tmp_path, monkeypatch):
    import numpy as np

    from graspkb.synthesis.formats.frame import load_frame, save_frame

    frame = tmp_path / "frame.json"
    save_frame(frame, np.eye(4))
    before = frame.read_bytes()
    monkeypatch.setattr(os, "replace", _enospc)
    T = np.eye(4)
    T[2, 3] = 0.5
    with pytest.raises(OSError, match="No space left on device") as exc:
        save_frame(frame, T)
    assert exc.value.filename == str(frame)
    assert frame.read_bytes() == before and load_frame(frame)[2, 3] == 0.0
    assert os.listdir(tmp_path) == ["frame.json"]


def test_recorded_gif_and_frames_are_atomic(tmp_path, monkeypatch):
    from PIL import Image

    from graspkb.synthesis.execution import Recorder

    gif = tmp_path / "run.gif"
    rec = Recorder(gif)
    rec.frames = [Image.new("RGB", (8, 6), (255, 0, 0)), Image.new("RGB", (8, 6), (0, 0, 255))]
    assert rec.write() == gif
    with Image.open(gif) as img:
        assert img.format == "GIF" and img.n_frames == 2 and img.size == (8, 6)
    folder = Recorder(tmp_path / "frames")
    folder.frames = rec.frames
    folder.write()
    assert sorted(os.listdir(tmp_path / "frames")) == ["frame_0000.png", "frame_0001.png"]
    old = gif.read_bytes()
    monkeypatch.setattr(os, "replace", _enospc)
    with pytest.raises(OSError, match="No space left on device") as exc:
        rec.write()
    assert exc.value.filename == str(gif) and gif.read_bytes() == old
    assert sorted(os.listdir(tmp_path)) == ["frames", "run.gif"]


# ----------------------------------------------------------------------------- internal errors


def test_an_internal_error_is_one_line_exit_3_and_v_shows_the_traceback(tmp_path, capsys,
                                                                        monkeypatch):
    def broken(args):
        raise KeyError("parts")

    monkeypatch.setattr("graspkb.synthesis.commands.cloud.run_info", broken)
    assert main(["info", "x.ply"]) == 3
    assert capsys.readouterr().err == ("graspkb: error: internal error (KeyError: 'parts'); "
                                       "rerun with -v for the traceback\n")
    assert main(["-v", "info", "x.ply"]) == 3
    err = capsys.readouterr().err
    assert err.startswith("Traceback (most recent call last):")
    assert err.endswith("graspkb: error: internal error (KeyError: 'parts')\n")
