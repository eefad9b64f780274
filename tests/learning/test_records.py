"""learning.records: recorded human grasps into the knowledge base, and every refusal.

``data/records_small.csv`` (graspkb layout, 7 rows):

====  ========  ==================  ======  ==========  ===========  ======================
line  object    dims (m)            grasp   task        primitive    part
====  ========  ==================  ======  ==========  ===========  ======================
2     pen       0.145 0.009 0.009   g20     –           cylinder     middle (b/c, 3 slabs)
3     pen       same                g20     pick_lift   cylinder     middle
4     mug       0.12 0.09 0.08      g3      pick_pour   cylinder     middle
5     mug       same                g3      pick_pour   cylinder     none (spans a)
6     die       0.016 ×3            g14     pick_place  cube (dims)  whole (< 5 cm)
7     eraser    0.06 0.02 0.01      g16     other       box (dims)   none (two halves)
8     cylinder  0.1 0.03 0.03       g2      pick_lift   cylinder     none (a primitive id)
====  ========  ==================  ======  ==========  ===========  ======================

``data/records_yale.csv`` (Yale layout, 6 rows, cm and g): pen (writing: other), bottle
(pour: pick_pour, medium wrap), card (place: pick_place, thumb-2 finger = g8, short prism
8.5 × 5.4 × 0.1 → box), ball (pick up: pick_lift, sphere-4 finger = g26, spans a/b/c),
tray (platform: skipped), toy (play: other, thumb-3 finger = g7, Type irregular → box from
its dimensions).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from graspkb.kb.store import KnowledgeBase
from graspkb.learning import learn_records, read_records
from graspkb.learning.records import grasp_from_name, task_from_text
from graspkb.synthesis.cli import main

DATA = Path(__file__).parent / "data"
SMALL = DATA / "records_small.csv"
YALE = DATA / "records_yale.csv"
HEADER = "object,dim_a,dim_b,dim_c,grasp,task,shape,mass,grasped_dimension\n"


def write(tmp_path: Path, rows: str, header: str = HEADER, name: str = "r.csv") -> Path:
    path = tmp_path / name
    path.write_text(header + rows)
    return path


def counts(kb: KnowledgeBase, table: str) -> dict[tuple, int]:
    """The nonzero rows of a count table, keys -> count."""
    frame = kb.table(table)
    keys = [c for c in frame.columns if c != "count"]
    return {tuple(r[:-1]): int(r[-1]) for r in frame[[*keys, "count"]].itertuples(index=False)
            if r[-1]}


# ----------------------------------------------------------------------------- reading

def test_small_file_rows_read_as_the_table_in_the_docstring():
    rec = read_records(SMALL)
    f = rec.frame
    assert rec.rows == 7 and len(rec) == 7 and rec.skipped == {} and rec.other_tasks == 1
    assert f["line"].tolist() == [2, 3, 4, 5, 6, 7, 8]
    assert f["grasp"].tolist() == ["g20", "g20", "g3", "g3", "g14", "g16", "g2"]
    assert [t if isinstance(t, str) else None for t in f["task"]] == [
        None, "pick_lift", "pick_pour", "pick_pour", "pick_place", None, "pick_lift"]
    assert f["primitive"].tolist() == ["cylinder"] * 4 + ["cube", "box", "cylinder"]
    assert f["shape_source"].tolist() == ["shape"] * 4 + ["dimensions"] * 2 + ["shape"]
    assert [r if isinstance(r, str) else None for r in f["region"]] == [
        "middle", "middle", "middle", None, "whole", None, None]
    assert f["parts"].tolist() == [3, 3, 3, 3, 1, 2, 3]
    assert f.loc[0, "mass"] == pytest.approx(0.0175) and np.isnan(f.loc[5, "mass"])


def test_yale_layout_converts_units_names_and_tasks():
    rec = read_records(YALE, format="yale")
    f = rec.frame
    assert rec.rows == 6 and len(rec) == 5
    assert rec.skipped == {"platform (not a Feix grasp type)": 1}
    assert f["object"].tolist() == ["pen", "bottle", "card", "ball", "toy"]
    assert f[["dim_a", "dim_b", "dim_c"]].to_numpy()[0] == pytest.approx([0.145, 0.009, 0.009])
    assert f["mass"].tolist() == pytest.approx([0.0175, 0.5, 0.005, 0.057, 0.03])
    assert f["grasp"].tolist() == ["g20", "g3", "g8", "g26", "g7"]
    assert [t if isinstance(t, str) else None for t in f["task"]] == [
        None, "pick_pour", "pick_place", "pick_lift", None]
    assert rec.other_tasks == 2
    assert f["primitive"].tolist() == ["cylinder", "cylinder", "box", "sphere", "box"]
    assert f["shape_source"].tolist() == ["shape"] * 4 + ["dimensions"]
    assert [r if isinstance(r, str) else None for r in f["region"]] == [
        "middle", "middle", "middle", None, "middle"]


def test_strict_refuses_a_platform_row():
    with pytest.raises(ValueError, match=r"line 6: platform .* without --strict"):
        read_records(YALE, format="yale", strict=True)


@pytest.mark.parametrize(("value", "yale", "expected"), [
    (27, False, "g27"), ("27", False, "g27"), ("g27", False, "g27"), ("Quadpod", False, "g27"),
    ("prismatic 2 finger", False, "g8"), ("thumb-2 finger", True, "g8"),
    ("Thumb-4 Finger", True, "g6"), ("thumb-index finger", True, "g9"),
    ("lateral pinch", True, "g16"), ("sphere-3 finger", True, "g28"),
    ("adduction", True, "g23"), ("writing tripod", True, "g20"),
])
def test_grasp_names(value, yale, expected):
    assert grasp_from_name(value, yale=yale) == expected


def test_yale_names_are_not_taxonomy_names():
    with pytest.raises(ValueError, match=r"unknown grasp type 'thumb-2 finger'.*TAXONOMY"):
        grasp_from_name("thumb-2 finger")
    with pytest.raises(ValueError, match=r"grasp number must be in 1\.\.33, got 34"):
        grasp_from_name("34")


@pytest.mark.parametrize(("task", "group", "expected"), [
    ("pour water into a glass", "", "pick_pour"), ("pick up and pour", "", "pick_pour"),
    ("", "pour", "pick_pour"), ("put card in wallet", "", "pick_place"),
    ("placing the cup", "", "pick_place"), ("pick up the ball", "", "pick_lift"),
    ("lift box", "", "pick_lift"), ("writing", "writing", None), ("open jar", "open", None),
    ("pour", "place", "pick_place"),  # the verb group is read first
    ("output", "", None),  # "put" only as a word, "pour" only at a word's start
])
def test_free_text_tasks(task, group, expected):
    assert task_from_text(task, group) == expected


@pytest.mark.parametrize(("row", "primitive", "source"), [
    ("x,0.1,0.1,0.095,g1,,,,\n", "cube", "dimensions"),       # bounding box, all alike
    ("x,0.2,0.1,0.05,g1,,,,\n", "box", "dimensions"),         # all differ
    ("x,0.2,0.1,0.09,g1,,,,\n", "cuboid", "dimensions"),      # 0.1 / 0.09 alike
    ("x,0.2,0.1,0.05,g1,,cube,,\n", "box", "renamed"),        # a stated cube, scales differ
    ("x,0.2,0.1,0.05,g1,,sphere,,\n", "ellipsoid", "renamed"),  # scales differ
    ("x,0.2,0.1,0.05,g1,,cubic,,\n", "box", "shape"),  # a class of shapes, not a primitive
    ("x,0.1,0.1,0.1,g1,,sphere,,\n", "sphere", "shape"),
    ("x,0.2,0.1,0.05,g1,,octahedron,,\n", "octahedron", "shape"),
    ("x,0.2,0.2,0.01,g1,,disk,,\n", "cylinder", "shape"),
    ("x,0.2,0.1,0.05,g1,,rounded box,,\n", "rounded_box", "shape"),
])
def test_primitive_from_shape_and_dimensions(tmp_path, row, primitive, source):
    f = read_records(write(tmp_path, row)).frame
    assert (f.loc[0, "primitive"], f.loc[0, "shape_source"]) == (primitive, source)


@pytest.mark.parametrize(("dims", "grasped", "parts", "region"), [
    ("0.04,0.02,0.01", "a", 1, "whole"),      # shorter than 5 cm: one part
    ("0.06,0.02,0.01", "b", 2, None),         # two halves: either one
    ("0.10,0.02,0.01", "b/c", 3, "middle"),   # around the major axis
    ("0.10,0.02,0.01", "C", 3, "middle"),
    ("0.10,0.02,0.01", "a/b", 3, None),       # spans the length
    ("0.10,0.02,0.01", "", 3, None),          # not given
])
def test_grasped_dimension_to_region(tmp_path, dims, grasped, parts, region):
    f = read_records(write(tmp_path, f"x,{dims},g1,,,,{grasped}\n")).frame
    assert f.loc[0, "parts"] == parts
    assert (f.loc[0, "region"] if isinstance(f.loc[0, "region"], str) else None) == region


# ----------------------------------------------------------------------------- refusals

@pytest.mark.parametrize(("rows", "match"), [
    ("pen,0.15,0.01,0.01,g20,,,,\nball,0.05,0.05,0.05,quadrupod,,,,\n",
     r"r\.csv: line 3: unknown grasp type 'quadrupod'; give a Feix number 1-33"),
    ("pen,0.15,0.01,0.01,,,,,\n", r"line 2: the grasp type is missing"),
    ("pen,0.15,,0.01,g20,,,,\n", r"line 2: dim_b \(m\) is missing"),
    ("pen,0.15,0.01,-0.01,g20,,,,\n", r"line 2: dim_c \(m\) must be positive, got -0.01"),
    ("pen,0.15,0.01,0,g20,,,,\n", r"line 2: dim_c \(m\) must be positive, got 0"),
    ("pen,0.15,wide,0.01,g20,,,,\n", r"line 2: dim_b \(m\) is not a number \('wide'\)"),
    ("mug,0.1,0.08,0.07,g3,,,,\npen,15,0.9,0.9,g20,,,,\n",
     r"line 3: object 'pen' is 15 m long; dimensions are metres: in centimetres\? divide by "
     r"100 .*--records-format yale"),
    ("a,1.2,0.5,0.5,g1,,,,\nb,1.5,0.5,0.5,g1,,,,\nc,1.1,0.5,0.5,g1,,,,\n",
     r"the median object is 1\.2 m long; dimensions are metres: in centimetres\?"),
    ("pen,0.01,0.15,0.01,g20,,,,\n", r"line 2: dimensions 0\.01, 0\.15, 0\.01 are not "
                                     r"longest first"),
    (",0.15,0.01,0.01,g20,,,,\n", r"line 2: the object name is missing"),
    ("pen,0.15,0.01,0.01,g20,pick_lfit,,,\n",
     r"line 2: unknown task 'pick_lfit'; tasks: pick_place, pick_lift, pick_pour, other"),
    ("pen,0.15,0.01,0.01,g20,,blob,,\n", r"line 2: unknown shape 'blob'; give a primitive"),
    ("mug,0.12,0.09,0.08,g3,,,300,\n",
     r"line 2: object 'mug' weighs 300 kg; records give kg: in grams\? divide by 1000"),
    ("pen,0.15,0.01,0.01,g20,,,-1,\n", r"line 2: mass must be a positive number \(kg\)"),
    ("pen,0.15,0.01,0.01,g20,,,,d\n", r"line 2: grasped dimension 'd' is not a, b, c"),
])
def test_malformed_records_are_refused(tmp_path, rows, match):
    with pytest.raises(ValueError, match=match):
        read_records(write(tmp_path, rows))


def test_a_refused_row_is_named_by_its_file_line_after_skipped_rows(tmp_path):
    header = "Object,A,B,C,Grasp\n"
    path = write(tmp_path, "tray,40,30,2,platform\npen,14.5,,0.9,writing tripod\n", header)
    with pytest.raises(ValueError, match=r"line 3: B \(cm\) is missing"):
        read_records(path, format="yale")


def test_yale_file_in_millimetres_is_refused(tmp_path):
    path = write(tmp_path, "pen,145,9,9,writing tripod\n", "Object,A,B,C,Grasp\n")
    with pytest.raises(ValueError, match=r"is 1\.45 m long; the Yale layout gives "
                                         r"centimetres: in millimetres\?"):
        read_records(path, format="yale")


def test_missing_columns_and_unreadable_files(tmp_path):
    with pytest.raises(ValueError, match=r"lacks columns dim_c, grasp; the columns are"):
        read_records(write(tmp_path, "pen,0.1,0.01\n", "object,dim_a,dim_b\n"))
    with pytest.raises(ValueError, match=r"lacks columns .*looks like the Yale layout: pass "
                                         r"--records-format yale"):
        read_records(write(tmp_path, "pen,14.5,0.9,0.9,quadpod\n", "Object,A,B,C,Grasp\n"))
    with pytest.raises(ValueError, match=r"lacks the Yale columns Grasp"):
        read_records(write(tmp_path, "pen,14.5,0.9,0.9\n", "Object,A,B,C\n"), format="yale")
    with pytest.raises(ValueError, match=r"holds no records \(only a header\)"):
        read_records(write(tmp_path, ""))
    with pytest.raises(ValueError, match=r"is empty; it needs a header"):
        read_records(write(tmp_path, "", header=""))
    with pytest.raises(ValueError, match=r"none of its 1 rows is a grasp"):
        read_records(write(tmp_path, "tray,40,30,2,platform\n", "Object,A,B,C,Grasp\n"),
                     format="yale")
    with pytest.raises(ValueError, match=r"two columns for dim_a"):
        read_records(write(tmp_path, "pen,0.1,0.1,0.01,0.01,g1\n",
                           "object,dim_a,Dim_A,dim_b,dim_c,grasp\n"))
    with pytest.raises(ValueError, match=r"unknown records format 'csv'; formats: graspkb, "
                                         r"yale"):
        read_records(SMALL, format="csv")
    with pytest.raises(ValueError, match=r"is a folder; give its CSV file"):
        read_records(tmp_path)
    with pytest.raises(FileNotFoundError, match=r"records file .*nope\.csv not found"):
        read_records(tmp_path / "nope.csv")


# ----------------------------------------------------------------------------- learning

def test_learned_counts_are_the_docstring_table(tmp_path):
    path = tmp_path / "kb.sqlite"
    summary = learn_records(SMALL, path)
    assert (summary.rows, summary.records, summary.with_task, summary.other_tasks) == (7, 7, 5, 1)
    assert summary.parts == {"middle": 3, "whole": 1}
    assert sum(summary.no_part.values()) == 3 and summary.objects == 5
    with KnowledgeBase.open(path) as kb:
        assert counts(kb, "grasp_primitive_counts") == {
            ("cylinder", "g20"): 2, ("cylinder", "g3"): 2, ("cube", "g14"): 1,
            ("box", "g16"): 1, ("cylinder", "g2"): 1}
        assert counts(kb, "grasp_task_counts") == {
            ("pick_lift", "g20"): 1, ("pick_pour", "g3"): 2, ("pick_place", "g14"): 1,
            ("pick_lift", "g2"): 1}
        # the pen's first record has a part but no task: components only
        assert counts(kb, "region_counts") == {
            ("pick_lift", "pen", "middle"): 1, ("pick_pour", "mug", "middle"): 1,
            ("pick_place", "die", "whole"): 1}
        assert counts(kb, "task_primitive_counts") == {
            ("pick_lift", "cylinder"): 1, ("pick_pour", "cylinder"): 1,
            ("pick_place", "cube"): 1}
        assert counts(kb, "component_counts") == {
            **{("pen", r, "cylinder"): 2 for r in ("top", "middle", "bottom")},
            **{("mug", r, "cylinder"): 1 for r in ("top", "middle", "bottom")},
            ("die", "whole", "cube"): 1}
        prov = kb.table("provenance")
        assert prov[["kind", "file", "rows", "trials", "trials_used"]].values.tolist() == [
            ["records", "records_small.csv", 7, 7, 7]]
        # the posterior the counts give: P(G | Q = cube) is the rule of succession, 2/34
        assert kb.precomputed("grasp|primitive", "cube")["g14"] == pytest.approx(
            kb.grasp_posterior("cube")["g14"])
        assert kb.derived.grasp_given_primitive[2, 13] == pytest.approx(2 / 34)


def test_yale_file_learns_with_its_provenance(tmp_path):
    path = tmp_path / "kb.sqlite"
    summary = learn_records(YALE, path, format="yale")
    assert summary.skipped == {"platform (not a Feix grasp type)": 1}
    assert (summary.rows, summary.records, summary.other_tasks) == (6, 5, 2)
    with KnowledgeBase.open(path) as kb:
        assert counts(kb, "grasp_task_counts") == {
            ("pick_pour", "g3"): 1, ("pick_place", "g8"): 1, ("pick_lift", "g26"): 1}
        assert kb.table("provenance")[["kind", "rows", "trials", "trials_used"]
                                      ].values.tolist() == [["records", 6, 5, 5]]
    assert "1  platform (not a Feix grasp type)" in summary.format()
    assert "given task: 3 (2 with task other, not counted)" in summary.format()


def test_a_file_learned_twice_is_refused_and_the_kb_kept(tmp_path):
    path = tmp_path / "kb.sqlite"
    learn_records(SMALL, path)
    before = path.read_bytes()
    with pytest.raises(ValueError, match=r"records_small\.csv was already learned into .*"
                                         r"pass --force to learn it again"):
        learn_records(SMALL, path)
    assert path.read_bytes() == before
    # one new file beside the learned one: nothing of either is written
    with pytest.raises(ValueError, match=r"already learned"):
        learn_records([write(tmp_path, "cup,0.1,0.08,0.07,g3,,,,\n"), SMALL], path)
    assert path.read_bytes() == before
    learn_records(SMALL, path, force=True)
    with KnowledgeBase.open(path) as kb:
        assert counts(kb, "grasp_primitive_counts")[("cylinder", "g20")] == 4
        assert len(kb.table("provenance")) == 2


def test_the_same_content_twice_and_a_bad_file_leave_no_kb(tmp_path):
    path = tmp_path / "kb.sqlite"
    copy = tmp_path / "copy.csv"
    copy.write_bytes(SMALL.read_bytes())
    with pytest.raises(ValueError, match=r"copy\.csv has the same content as .*records_small"):
        learn_records([SMALL, copy], path)
    with pytest.raises(ValueError, match=r"line 2: unknown grasp type"):
        learn_records(write(tmp_path, "pen,0.15,0.01,0.01,g99x,,,,\n"), path)
    with pytest.raises(ValueError, match=r"nothing to learn: give one or more records"):
        learn_records([], path)
    assert not path.exists()


def test_two_files_learn_in_one_transaction(tmp_path):
    path = tmp_path / "kb.sqlite"
    summary = learn_records([SMALL, write(tmp_path, "cup,0.1,0.08,0.07,g3,,cylinder,,\n")],
                            path)
    assert summary.records == 8 and len(summary.files) == 2
    with KnowledgeBase.open(path) as kb:
        assert counts(kb, "grasp_primitive_counts")[("cylinder", "g3")] == 3
        assert kb.table("provenance")["file"].tolist() == ["records_small.csv", "r.csv"]


# ----------------------------------------------------------------------------- CLI

def test_cli_learn_records(tmp_path, capsys):
    kb = tmp_path / "kb.sqlite"
    assert main(["learn", "--records", str(YALE), "--records-format", "yale",
                 "--kb", str(kb)]) == 0
    out = capsys.readouterr().out
    assert "rows 6, records 5 of 5 objects, skipped 1" in out
    assert main(["learn", "--records", str(YALE), "--records-format", "yale",
                 "--kb", str(kb)]) == 2
    assert "already learned" in capsys.readouterr().err
    assert main(["learn", "--records", str(SMALL), "--kb", str(kb)]) == 0
    capsys.readouterr()
    assert main(["kb", "show", str(kb)]) == 0
    out = capsys.readouterr().out
    assert "records_yale.csv" in out and "rows 6, records 5/5" in out
    assert "records_small.csv" in out and "rows 7, records 7/7" in out


def test_cli_records_user_errors_exit_2(tmp_path, capsys):
    kb = str(tmp_path / "kb.sqlite")
    assert main(["learn", "--records-format", "yale", "--kb", kb]) == 2
    assert "--records-format needs --records FILE.csv" in capsys.readouterr().err
    assert main(["learn", str(SMALL), "--records", str(SMALL), "--kb", kb]) == 2
    assert ("--records is learned on its own; learn demonstration logs in a separate"
            in capsys.readouterr().err)
    assert main(["learn", "--records", str(YALE), "--kb", kb]) == 2
    err = capsys.readouterr().err
    assert err.startswith("graspkb: error: records") and "--records-format yale" in err
    assert err.count("\n") == 1
    assert not Path(kb).exists()


def test_a_failed_write_rolls_everything_back(tmp_path, monkeypatch):
    path = tmp_path / "kb.sqlite"
    learn_records(YALE, path, format="yale")
    before = path.read_bytes()

    def broken(self):  # the last step of the transaction, after every count was added
        raise RuntimeError("disk gone")

    monkeypatch.setattr(KnowledgeBase, "rebuild_inference", broken)
    with pytest.raises(RuntimeError, match="disk gone"):
        learn_records(SMALL, path)
    assert path.read_bytes() == before
    fresh = tmp_path / "new.sqlite"
    with pytest.raises(RuntimeError, match="disk gone"):
        learn_records(SMALL, fresh)
    assert not fresh.exists()
