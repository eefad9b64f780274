import subprocess
import sys

from graspkb.synthesis.cli import main


def test_version(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert capsys.readouterr().out.startswith("graspkb ")


def test_no_command_is_a_usage_error(capsys):
    assert main([]) == 2


def test_console_script_runs():
    out = subprocess.run([sys.executable, "-m", "graspkb.synthesis.cli", "--version"],
                         capture_output=True, text=True)
    assert out.returncode == 0 and "graspkb" in out.stdout


def test_closed_pipe_is_not_a_traceback():
    # `graspkb datasets objects | head -1`: the reader has gone. Unbuffered (-u) so the
    # first print meets the closed pipe inside main(), deterministically.
    code = ("import os, sys; r, w = os.pipe(); os.close(r); os.dup2(w, 1); "
            "from synthesis.cli import main; sys.exit(main(['datasets', 'objects']))")
    proc = subprocess.run([sys.executable, "-u", "-c", code], capture_output=True, text=True)
    assert "Traceback" not in proc.stderr and "BrokenPipeError" not in proc.stderr
    assert proc.returncode == 0


def test_output_folders_are_created(tmp_path, capsys):
    from graspkb.datasets.default_kb import bundled_data_dir

    cloud = bundled_data_dir() / "samples" / "bottle_partial.ply"
    out = tmp_path / "new" / "deeper" / "model.json"
    assert main(["decompose", str(cloud), "--json", str(out)]) == 0
    assert out.is_file() and out.stat().st_size > 0
    # A folder that cannot be made (a file is in the way): one line naming both, exit 2.
    (tmp_path / "afile").write_text("")
    blocked = tmp_path / "afile" / "sub" / "model.json"
    assert main(["decompose", str(cloud), "--json", str(blocked)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"graspkb: error: cannot write {blocked}: cannot make its folder "
                          f"{blocked.parent} (") and err.count("\n") == 1


def test_system_errors_read_as_the_file_and_the_reason(tmp_path, capsys, monkeypatch):
    # An OSError from deep inside (here: writing the JSON) is one line, "FILE: reason",
    # not Python's "[Errno 28] No space left on device: 'FILE'".
    import errno
    import os

    from graspkb.datasets.default_kb import bundled_data_dir

    out = tmp_path / "model.json"

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(out))

    monkeypatch.setattr("json.dump", full)
    cloud = bundled_data_dir() / "samples" / "bottle_partial.ply"
    assert main(["decompose", str(cloud), "--json", str(out)]) == 2
    assert capsys.readouterr().err == f"graspkb: error: {out}: No space left on device\n"


def test_a_negative_seed_is_refused_by_every_command(capsys):
    import pytest

    for argv in (["decompose", "x.ply"], ["query", "x.ply"], ["learn", "x.csv", "--kb", "k"],
                 ["execute", "mug"], ["evaluate"], ["datasets", "demos", "-o", "d"],
                 ["datasets", "practice", "--kb", "k"]):
        with pytest.raises(SystemExit) as exc:
            main([*argv, "--seed", "-1"])
        assert exc.value.code == 2
        assert "argument --seed: expected an integer >= 0, got '-1'" in capsys.readouterr().err


def test_an_output_device_is_written_not_probed(tmp_path, capsys, monkeypatch):
    # /dev/null (or /dev/stdout) is no regular file: no probe file in /dev, which a user
    # cannot write; the device itself must be writable.
    import os

    import pytest

    from graspkb.datasets.default_kb import bundled_data_dir

    if not os.path.exists(os.devnull) or os.devnull != "/dev/null":
        pytest.skip("needs /dev/null")
    cloud = bundled_data_dir() / "samples" / "bottle_partial.ply"
    assert main(["decompose", str(cloud), "--json", "/dev/null"]) == 0
    capsys.readouterr()
    monkeypatch.setattr(os, "access", lambda path, mode: False)  # as a user without rights
    assert main(["decompose", str(cloud), "--json", "/dev/null"]) == 2
    assert capsys.readouterr().err == ("graspkb: error: cannot write /dev/null: it is not "
                                       "writable by this user\n")
