"""The demonstration-set folder: manifest, what replacing a set deletes (no simulation)."""

from __future__ import annotations

import json

import pytest

from graspkb.datasets.demo_set import (
    DEMO_MANIFEST,
    demo_set_contents,
    planned_files,
    prepare_demo_folder,
)


def test_planned_files_list_models_then_logs_then_tables():
    assert planned_files(["can"], ["cube"], "csv") == [
        "models/can.obj", "models/cube.obj", "logs/shape_study.csv", "logs/task_study.csv",
        "questionnaire.csv", "trials.csv", "ground_truth.json"]
    # a study without objects writes no log
    assert planned_files([], ["cube"], "parquet")[:2] == ["models/cube.obj",
                                                          "logs/shape_study.parquet"]


def test_prepare_writes_the_manifest_and_refuses_an_existing_folder(tmp_path):
    planned = planned_files(["can"], [], "parquet")
    out = prepare_demo_folder(tmp_path / "set", False, planned)
    assert json.loads((out / DEMO_MANIFEST).read_text()) == {
        "graspkb": "demo-set", "version": 1, "files": planned}
    assert sorted(p.name for p in out.iterdir()) == [DEMO_MANIFEST, "logs", "models"]
    with pytest.raises(FileExistsError, match=r"set exists; pass --overwrite"):
        prepare_demo_folder(out, False, planned)
    (out / "trials.csv").write_text("trial\n")
    prepare_demo_folder(out, True, planned)  # replaces the set: its file is gone
    assert not (out / "trials.csv").exists()


def test_a_killed_writers_temporary_file_belongs_to_the_set(tmp_path):
    out = prepare_demo_folder(tmp_path / "set", False, planned_files(["can"], [], "csv"))
    # kb.files.atomic_write's temporary for logs/task_study.csv, left by a killed run
    (out / "logs" / ".task_study.csv.k3j_x9a2.part").write_text("half")
    assert [p.relative_to(out).as_posix() for p in demo_set_contents(out)] == [
        "logs/.task_study.csv.k3j_x9a2.part", DEMO_MANIFEST, "logs", "models"]
    # ... but not a temporary of a file the manifest does not list
    (out / "logs" / ".notes.txt.k3j_x9a2.part").write_text("mine")
    with pytest.raises(FileExistsError, match=r"holds logs/.notes.txt.k3j_x9a2.part, which"):
        demo_set_contents(out)


def test_a_foreign_or_broken_manifest_is_refused(tmp_path):
    (tmp_path / DEMO_MANIFEST).write_text(json.dumps({"graspkb": "demo-set",
                                                      "files": ["../etc/passwd"]}))
    with pytest.raises(FileExistsError, match="is not a graspkb demonstration-set manifest; "
                                              "nothing was deleted"):
        demo_set_contents(tmp_path)
    (tmp_path / DEMO_MANIFEST).write_text("{not json")
    with pytest.raises(FileExistsError, match=r"cannot be read \(.*\); nothing was deleted"):
        demo_set_contents(tmp_path)


def test_a_folder_without_manifest_is_refused_naming_what_it_holds(tmp_path):
    (tmp_path / "logs").mkdir()
    with pytest.raises(FileExistsError, match=r"it holds an empty logs/ folder, and no "
                                              r"graspkb_demo_set.json"):
        demo_set_contents(tmp_path)
    for name in ("a.txt", "b.txt", "c.txt", "d.txt"):
        (tmp_path / name).write_text("x")
    with pytest.raises(FileExistsError, match=r"it holds a.txt, b.txt, c.txt and 1 more, and no"):
        demo_set_contents(tmp_path)
