"""graspkb learn / kb show|plot|export / infer: output and exit codes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from graspkb.synthesis.cli import main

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
    out = subprocess.run([sys.executable, "-m", "graspkb.synthesis.cli", "infer", str(kb),
                          "--parts", "cylinder,box"], capture_output=True, text=True)
    assert out.returncode == 0 and "graspable part" in out.stdout


def test_learn_into_a_kb_that_cannot_be_made_or_written(learned, models_dir, tmp_path,
                                                         capsys, monkeypatch):
    import graspkb.kb.store as store

    log, kb, _ = learned
    if Path("/proc/self").is_dir():
        assert main(["learn", str(log), "--models", str(models_dir), "--kb",
                     "/proc/new.sqlite"]) == 2
        assert capsys.readouterr().err == (
            "graspkb: error: cannot create knowledge base /proc/new.sqlite (No such file or "
            "directory); pick a file in a writable folder\n")
    other = tmp_path / "other.csv"  # a new log: the KB refuses it for being unwritable
    make_log([(("x", "s1"), {"grasp": "g1"})]).to_csv(other, index=False)
    before = kb.read_bytes()
    monkeypatch.setattr(store, "_may_write", lambda path: False)  # a read-only mount

    def no_work(*args, **kwargs):
        raise AssertionError("learn read the logs before finding the KB unwritable")

    monkeypatch.setattr("graspkb.learning.pipeline._learn_tables", no_work)
    assert main(["learn", str(other), "--models", str(models_dir), "--kb", str(kb)]) == 2
    assert capsys.readouterr().err == (f"graspkb: error: knowledge base {kb} cannot be "
                                       "written (read-only file or folder); copy it "
                                       "somewhere writable\n")
    assert kb.read_bytes() == before


def test_a_damaged_kb_is_one_line_for_every_command(learned, models_dir, tmp_path, capsys,
                                                   damage_kb):

    log, kb, _ = learned
    damage_kb(kb, "grasp_primitive_counts")
    before = kb.read_bytes()
    other = tmp_path / "other.csv"
    make_log([(("x", "s1"), {"grasp": "g1"})]).to_csv(other, index=False)
    damaged = (f"graspkb: error: knowledge base {kb} is damaged (database disk image is "
               "malformed); rebuild it with `graspkb learn` or restore a copy\n")
    for argv in (["infer", str(kb), "--parts", "cylinder"], ["kb", "show", str(kb)],
                 ["kb", "show", str(kb), "grasp_primitive_counts"],
                 ["learn", str(other), "--models", str(models_dir), "--kb", str(kb)]):
        assert main(argv) == 2, argv
        out, err = capsys.readouterr()
        assert (out, err) == ("", damaged), argv  # no half listing before the error
    assert kb.read_bytes() == before


def test_learn_models_and_log_paths_are_checked(learned, models_dir, tmp_path, capsys):
    log, _, _ = learned
    kb = tmp_path / "new.sqlite"
    model = next(models_dir.iterdir())
    for argv, error in (
            (["--models", str(tmp_path / "nosuchdir")],
             f"models folder {tmp_path / 'nosuchdir'} not found; pass --models DIR"),
            (["--models", str(model)], f"models folder {model} is a file; pass the folder"),
    ):
        assert main(["learn", str(log), *argv, "--kb", str(kb)]) == 2
        out, err = capsys.readouterr()
        # once, as the error (not a warning per object and "nothing learned")
        assert err.startswith("graspkb: error: ") and error in err and err.count("\n") == 1
        assert out == ""
    assert main(["learn", str(tmp_path), "--models", str(models_dir), "--kb", str(kb)]) == 2
    assert f"{tmp_path} is a folder, not a demonstration log" in capsys.readouterr().err
    assert not kb.exists()


def test_learn_a_questionnaire_alone_says_what_it_added(tmp_path, capsys):
    q = tmp_path / "q.csv"
    q.write_text("subject,primitive_a,primitive_b,choice\ns1,cylinder,box,cylinder\n"
                 "s1,box,box,box\n")
    kb = tmp_path / "kb.sqlite"
    assert main(["learn", "--questionnaire", str(q), "--kb", str(kb)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"learned the questionnaire (1 answers) into {kb} in ")
    assert "questionnaire q.csv: 1 answers, 1 skipped" in out
    assert "frames" not in out and "trials" not in out  # no logs were given
    q.write_text("subject,primitive_a,primitive_b,choice\ns1,box,box,box\n")
    assert main(["learn", "--questionnaire", str(q), "--kb", str(tmp_path / "k2.sqlite")]) == 1
    assert "nothing learned (every questionnaire row skipped)" in capsys.readouterr().out
    assert main(["kb", "show", str(kb)]) == 0
    assert "questionnaire q.csv" in capsys.readouterr().out


def test_infer_parts_object_and_top(learned, capsys):
    _, kb, _ = learned
    capsys.readouterr()
    assert main(["infer", str(kb), "--parts", "cylinder,,box"]) == 2
    assert "--parts 'cylinder,,box' has an empty entry; give one primitive per part" in \
        capsys.readouterr().err
    for extra in ([], ["--task", "pick_lift"]):  # with or without a task: never ignored
        assert main(["infer", str(kb), "--parts", "cylinder,cylinder,box", "--object",
                     "spaceship", *extra]) == 2
        assert "object 'spaceship' is not in the knowledge base; known: bottle" in \
            capsys.readouterr().err
    assert main(["infer", str(kb), "--parts", "cylinder,box", "--object", "bottle"]) == 2
    assert "--object bottle needs --task" in capsys.readouterr().err
    # --top 0 lists every grasp type, as `graspkb query --top 0` keeps every grasp
    assert main(["infer", str(kb), "--parts", "cylinder", "--top", "0", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["grasp"]) == 33
    assert main(["infer", str(kb), "--parts", "cylinder", "--top", "0"]) == 0
    assert "prior uniform), all:" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["infer", str(kb), "--parts", "cylinder", "--top", "-1"])
    assert exc.value.code == 2
    assert "--top: expected an integer >= 0, got '-1'" in capsys.readouterr().err


def test_kb_show_limit_and_empty_tables(learned, capsys):
    _, kb, _ = learned
    capsys.readouterr()
    assert main(["kb", "show", str(kb), "pair_counts", "--limit", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 4 and out[-1] == "... 167 more rows (--limit N, 0 = all)"  # 13 x 13
    assert main(["kb", "show", str(kb), "pair_counts", "--limit", "0"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 1 + 169  # header + every row
    assert main(["kb", "show", str(kb), "rank_pool"]) == 0
    assert capsys.readouterr().out == ("table rank_pool is empty (columns: primitive, grasp, "
                                       "approach, task, hand, successes, failures)\n")
    with pytest.raises(SystemExit) as exc:
        main(["kb", "show", str(kb), "pair_counts", "--limit", "-1"])
    assert exc.value.code == 2
    assert "--limit: expected an integer >= 0, got '-1'" in capsys.readouterr().err
