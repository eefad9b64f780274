import subprocess
import sys

from synthesis.cli import main


def test_version(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert capsys.readouterr().out.startswith("graspkb ")


def test_no_command_is_a_usage_error(capsys):
    assert main([]) == 2


def test_console_script_runs():
    out = subprocess.run([sys.executable, "-m", "synthesis.cli", "--version"],
                         capture_output=True, text=True)
    assert out.returncode == 0 and "graspkb" in out.stdout
