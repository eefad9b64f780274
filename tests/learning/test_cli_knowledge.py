"""graspkb learn / kb show|plot|export / infer: output and exit codes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from synthesis.cli import main

from .conftest import make_log


@pytest.fixture
def learned(tmp_path, models_dir, capsys):
    log = tmp_path / "demo.parquet"
    make_log([((f"{s}-{i}", s), {"grasp": g, "z": z, "spread": sp})
              for s in ("s1", "s2", "s3")
              for i, (g, z, sp) in enumerate([("g1", 0.07, 0.02), ("g9", 0.0, 0.05)])]
             ).to_parquet(log)
    kb = tmp_path / "kb.sqlite"
    assert main(["learn", str(log), "--models", str(models_dir), "--kb", str(kb)]) == 0
    return log, kb, capsys.readouterr().out


def test_learn_prints_a_summary_and_refuses_a_duplicate(learned, models_dir, capsys):
    log, kb, out = learned
    assert "trials 6, used 6, skipped 0" in out
    assert "psi (Eq. 26) accuracy" in out and "Gaussian classifier accuracy" in out
    assert main(["learn", str(log), "--models", str(models_dir), "--kb", str(kb)]) == 2
    assert "already learned" in capsys.readouterr().err


def test_learn_user_errors_exit_2(tmp_path, models_dir, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("trial,subject\n1,s1\n")
    assert main(["learn", str(bad), "--models", str(models_dir),
                 "--kb", str(tmp_path / "kb.sqlite")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("graspkb: error: log") and "lacks columns object, task, t" in err
    assert not (tmp_path / "kb.sqlite").exists()
    notkb = tmp_path / "notkb.sqlite"
    notkb.write_text("hello")
    assert main(["kb", "show", str(notkb)]) == 2
    assert "not an SQLite file" in capsys.readouterr().err


def test_all_trials_skipped_is_exit_1(tmp_path, models_dir, capsys):
    log = tmp_path / "weak.csv"
    make_log([(("w", "s1"), {"grasp": "g1", "force": 0.1})]).to_csv(log, index=False)
    assert main(["learn", str(log), "--models", str(models_dir),
                 "--kb", str(tmp_path / "kb.sqlite")]) == 1
    assert "nothing learned" in capsys.readouterr().out


def test_kb_show_plot_export(learned, tmp_path, capsys):
    _, kb, _ = learned
    capsys.readouterr()
    assert main(["kb", "show", str(kb)]) == 0
    out = capsys.readouterr().out
    assert "grasp_primitive_counts" in out and "demo.parquet" in out
    assert main(["kb", "show", str(kb), "psi_thresholds"]) == 0
    assert "g9" in capsys.readouterr().out
    assert main(["kb", "show", str(kb), "nope"]) == 2
    png = tmp_path / "kb.png"
    assert main(["kb", "plot", str(kb), "-o", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["kb", "plot", str(kb), "-o", str(png), "--object", "teapot"]) == 2
    assert "object 'teapot' is not in the knowledge base; known: bottle" in \
        capsys.readouterr().err
    assert main(["kb", "export", str(kb), "-o", str(tmp_path / "csv")]) == 0
    assert (tmp_path / "csv" / "region_counts.csv").read_text().startswith("task,object")
    assert main(["kb", "export", str(kb), "-o", str(tmp_path / "js"), "--format", "json"]) == 0
    rows = json.loads((tmp_path / "js" / "psi_thresholds.json").read_text())
    assert {r["grasp"] for r in rows} == {"g1", "g9"}


def test_infer(learned, capsys):
    _, kb, _ = learned
    capsys.readouterr()
    assert main(["infer", str(kb), "--parts", "cylinder,cylinder,box", "--task", "pick_lift",
                 "--vertical", "--object", "bottle", "--top", "3", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data["part"]) == {"top", "middle", "bottom"} and len(data["grasp"]) == 3
    # The bottle's lifts were all on its top part (Eq. 28 on its own table).
    assert max(data["part"], key=data["part"].get) == "top"
    assert data["object"] == {"bottle": 1.0}
    assert main(["infer", str(kb), "--parts", "cylinder"]) == 0
    assert "g1   large diameter" in capsys.readouterr().out
    assert main(["infer", str(kb), "--parts", "teapot"]) == 2
    assert "unknown primitive 'teapot'" in capsys.readouterr().err


def test_console_script_runs(learned):
    _, kb, _ = learned
    out = subprocess.run([sys.executable, "-m", "synthesis.cli", "infer", str(kb), "--parts",
                          "cylinder,box"], capture_output=True, text=True)
    assert out.returncode == 0 and "graspable part" in out.stdout
