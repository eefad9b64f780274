"""learning.logs: schema validation of demonstration logs and questionnaires."""

from __future__ import annotations

import numpy as np
import pytest

from graspkb.learning.logs import REQUIRED_COLUMNS, read_log, read_questionnaire

from .conftest import make_log


def _log(tmp_path, frame, name="log.csv"):
    path = tmp_path / name
    if name.endswith(".parquet"):
        frame.to_parquet(path)
    else:
        frame.to_csv(path, index=False)
    return path


def _three():
    return make_log([(("t1", "s1"), {"grasp": "g1"}), (("t2", "s1"), {"grasp": "g2"}),
                     (("t3", "s2"), {})])


def test_reads_csv_and_parquet_alike(tmp_path):
    frame = _three()
    a = read_log(_log(tmp_path, frame))
    b = read_log(_log(tmp_path, frame, "log.parquet"))
    assert a.rows == b.rows == 150 and a.trials == b.trials == 3 and not a.skipped
    assert len(a.sha256) == 64 and set(REQUIRED_COLUMNS) <= set(b.frames.columns)
    assert a.frames["grasp"].iloc[0] == "g1" and a.frames["task"].iloc[0] == "pick_lift"


def test_a_log_in_millimetres_or_degrees_is_warned(tmp_path, caplog):
    frame = _three()
    with caplog.at_level("WARNING", logger="graspkb.learning.logs"):
        read_log(_log(tmp_path, frame))
    assert not caplog.records  # metres: the wrist moves centimetres
    xyz = [c for c in frame.columns if c.endswith(("_x", "_y", "_z"))]
    frame[xyz] = frame[xyz] * 1000.0
    frame["wrist_x"] += np.linspace(0.0, 500.0, len(frame))  # half a metre of reach, in mm
    with caplog.at_level("WARNING", logger="graspkb.learning.logs"):
        read_log(_log(tmp_path, frame, "mm.csv"))
    assert "probably in millimetres; graspkb logs are in metres (scale every _x" in caplog.text
    caplog.clear()
    frame = _three()
    frame["wrist_yaw"] = 90.0  # degrees
    with caplog.at_level("WARNING", logger="graspkb.learning.logs"):
        read_log(_log(tmp_path, frame, "deg.csv"))
    assert "an angle of 90, beyond 2 pi, so the log's roll, pitch and yaw are probably in " \
        "degrees" in caplog.text


def test_missing_columns_are_all_listed(tmp_path):
    frame = _three().drop(columns=["wrist_x", "thumb_force"])
    with pytest.raises(ValueError, match="lacks columns wrist_x, thumb_force"):
        read_log(_log(tmp_path, frame))


def test_non_numeric_value_is_a_file_error(tmp_path):
    frame = _three().astype({"wrist_x": object})
    frame.loc[3, "wrist_x"] = "abc"
    with pytest.raises(ValueError, match="column wrist_x must be numeric, got 'abc' in row 3"):
        read_log(_log(tmp_path, frame))


def test_bad_trials_are_skipped_and_counted_or_fail_in_strict_mode(tmp_path):
    frame = _three()
    frame.loc[frame["trial"] == "t2", "grasp"] = "g99"
    frame.loc[(frame["trial"] == "t3") & (frame["t"] == 0.2), "index_y"] = np.nan
    path = _log(tmp_path, frame)
    log = read_log(path)
    assert log.trials == 3 and set(log.frames["trial"]) == {"t1"}
    assert log.skipped == {"unknown grasp type": 1, "NaN or infinite value in a pose": 1}
    with pytest.raises(ValueError, match="trial t3: NaN or infinite value in a pose.*--strict"):
        read_log(path, strict=True)


def test_unknown_task_and_changing_metadata(tmp_path):
    frame = _three()
    frame.loc[frame["trial"] == "t1", "task"] = "juggle"
    frame.loc[(frame["trial"] == "t2") & (frame["t"] > 0.3), "object"] = "mug"
    log = read_log(_log(tmp_path, frame))
    assert log.skipped == {"unknown task": 1,
                           "subject, object, task or label changes within the trial": 1}


def test_unsupported_file_type(tmp_path):
    path = tmp_path / "log.json"
    path.write_text("{}")
    with pytest.raises(ValueError, match="must be .csv or .parquet"):
        read_log(path)
    with pytest.raises(FileNotFoundError, match="not found"):
        read_log(tmp_path / "missing.csv")


def test_questionnaire(tmp_path, caplog):
    q = tmp_path / "q.csv"
    q.write_text("subject,primitive_a,primitive_b,choice\ns1,Cylinder,box,cylinder\n"
                 "s1,box,sphere,cube\n")
    answers, skipped = read_questionnaire(q)
    assert skipped == 1 and answers[["choice", "other"]].values.tolist() == [["cylinder", "box"]]
    assert "skipped 1 row(s) (line 3)" in caplog.text  # the user can find it
    with pytest.raises(ValueError, match="row 3: choice must be primitive_a or primitive_b"):
        read_questionnaire(q, strict=True)
    q.write_text("subject,primitive_a,choice\n")
    with pytest.raises(ValueError, match="lacks columns primitive_b"):
        read_questionnaire(q)
