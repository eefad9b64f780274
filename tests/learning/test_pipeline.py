"""learning.learn end to end on hand-built logs (see conftest.py)."""

from __future__ import annotations

import numpy as np
import pytest

from graspkb.kb import KnowledgeBase
from graspkb.learning import learn
from graspkb.learning.grasp_detection import mean_squared_distance
from graspkb.learning.wrist import points_in_frame

from .conftest import TRACKER_T_OBJECT, fingertips_object, make_log, pose


def _trials():
    trials = []
    for s, subject in enumerate(("s1", "s2", "s3")):
        trials.append(((f"{subject}-a", subject), {"grasp": "g1", "z": 0.07, "spread": 0.02}))
        trials.append(((f"{subject}-b", subject), {"grasp": "g9", "z": 0.0, "spread": 0.05,
                                                   "task": "pick_pour"}))
        trials.append(((f"{subject}-c", subject), {"z": 0.07, "spread": 0.02 + 0.001 * s}))
    trials.append((("never", "s1"), {"grasp": "g1", "touch": (10, 12)}))  # 0.01 s: unstable
    return trials


@pytest.fixture
def log_path(tmp_path):
    path = tmp_path / "demo.csv"
    make_log(_trials()).to_csv(path, index=False)
    return path


def test_learn_counts_every_table(log_path, models_dir, tmp_path):
    kb_path = tmp_path / "kb.sqlite"
    summary = learn([log_path], models_dir, kb_path)
    assert summary.trials == 10 and summary.trials_used == 9
    assert summary.skipped == {
        "no stable grasp (two fingers with the thumb above the force threshold)": 1}
    assert summary.labelled == 6 and summary.detected == 3
    assert summary.objects == {"bottle": ("cylinder", "cylinder", "cylinder")}
    with KnowledgeBase.open(kb_path) as kb:
        regions = kb.table("region_counts").set_index(["task", "object", "region"])["count"]
        # Contacts at z = 7 cm fall on the top part, at z = 0 on the middle.
        assert regions[("pick_lift", "bottle", "top")] == 6
        assert regions[("pick_pour", "bottle", "middle")] == 3
        gq = kb.table("grasp_primitive_counts").set_index(["primitive", "grasp"])["count"]
        # The unlabelled trials look like g1 (same spread), so the classifier says g1.
        assert gq[("cylinder", "g1")] == 6 and gq[("cylinder", "g9")] == 3
        assert gq.sum() == 9
        # psi of g1 = D_v of its configuration (Eq. 25); the wrist frame keeps distances.
        expected = mean_squared_distance(fingertips_object(0.07, 0.02)[None])[0]
        assert kb.psi_thresholds()["g1"] == pytest.approx(expected)
        comp = kb.table("component_counts").set_index(["object", "region", "primitive"])
        assert comp.loc[("bottle", "top", "cylinder"), "count"] == 9
        prov = kb.table("provenance")
        assert prov["file"].tolist() == ["demo.csv"] and prov["trials_used"].item() == 9
        assert kb.precomputed("region|task,object", "pick_pour;bottle")["middle"] > 0.5


def test_counts_add_up_and_duplicates_are_refused(log_path, models_dir, tmp_path):
    kb_path = tmp_path / "kb.sqlite"
    learn([log_path], models_dir, kb_path)
    with pytest.raises(ValueError, match="already learned.*--force"):
        learn([log_path], models_dir, kb_path)
    learn([log_path], models_dir, kb_path, force=True)
    with KnowledgeBase.open(kb_path) as kb:
        gq = kb.table("grasp_primitive_counts").set_index(["primitive", "grasp"])["count"]
        assert gq[("cylinder", "g9")] == 6
        assert len(kb.table("provenance")) == 2


def test_exception_mid_learn_leaves_kb_byte_identical(log_path, models_dir, tmp_path,
                                                      monkeypatch):
    kb_path = tmp_path / "kb.sqlite"
    other = tmp_path / "other.csv"
    make_log(_trials()[:3]).to_csv(other, index=False)
    learn([other], models_dir, kb_path)
    before = kb_path.read_bytes()

    def fail(self):
        raise RuntimeError("injected failure after the counts were written")

    # Fault injection: the last step of the transaction raises.
    monkeypatch.setattr(KnowledgeBase, "rebuild_inference", fail)
    with pytest.raises(RuntimeError, match="injected"):
        learn([log_path], models_dir, kb_path)
    assert kb_path.read_bytes() == before
    # A KB created by the failing learn is removed, not left half-made.
    with pytest.raises(RuntimeError, match="injected"):
        learn([log_path], models_dir, tmp_path / "fresh.sqlite")
    assert not (tmp_path / "fresh.sqlite").exists()


def test_strict_fails_on_the_first_bad_trial(log_path, models_dir, tmp_path):
    with pytest.raises(ValueError, match="trial demo.csv:never: no stable grasp"):
        learn([log_path], models_dir, tmp_path / "kb.sqlite", strict=True)
    assert not (tmp_path / "kb.sqlite").exists()


def test_object_without_a_model_is_skipped(models_dir, tmp_path):
    path = tmp_path / "mug.csv"
    make_log([(("m1", "s1"), {"grasp": "g1", "obj": "mug"}),
              (("b1", "s1"), {"grasp": "g1"})]).to_csv(path, index=False)
    summary = learn([path], models_dir, tmp_path / "kb.sqlite")
    assert summary.skipped == {"no model for the object": 1} and summary.trials_used == 1
    with pytest.raises(ValueError, match="no model for object 'mug'"):
        learn([path], models_dir, tmp_path / "kb2.sqlite", strict=True)


def test_primitive_named_object_uses_that_primitive(models_dir, tmp_path):
    # The shape study of core Section 4.5: object "sphere" is a single primitive.
    (models_dir / "sphere.obj").write_bytes((models_dir / "bottle.obj").read_bytes())
    path = tmp_path / "shape.csv"
    make_log([(("q1", "s1"), {"grasp": "g13", "obj": "sphere"})]).to_csv(path, index=False)
    learn([path], models_dir, tmp_path / "kb.sqlite")
    with KnowledgeBase.open(tmp_path / "kb.sqlite") as kb:
        gq = kb.table("grasp_primitive_counts").set_index(["primitive", "grasp"])["count"]
        assert gq[("sphere", "g13")] == 1 and gq.sum() == 1
        # A shape is not an everyday object: no region choice, no identity.
        assert kb.table("region_counts").empty and kb.table("component_counts").empty
        assert kb.table("task_primitive_counts")["count"].sum() == 0


def test_questionnaire_fills_the_pair_table(tmp_path):
    q = tmp_path / "q.csv"
    q.write_text("subject,primitive_a,primitive_b,choice\n"
                 "s1,cylinder,box,cylinder\ns2,cylinder,box,cylinder\n"
                 "s3,box,cylinder,box\ns4,box,cylinder,teapot\n")
    summary = learn([], None, tmp_path / "kb.sqlite", questionnaire=q)
    assert summary.questionnaire_answers == 3 and summary.questionnaire_skipped == 1
    with KnowledgeBase.open(tmp_path / "kb.sqlite") as kb:
        # W[cyl, box] = (2 + 1) / (3 + 2) = 0.6 (Eq. 22 with the rule of succession).
        assert kb.part_posterior(["cylinder", "box"])["top"] == pytest.approx(0.6)


def test_object_frame_contacts_follow_the_logged_pose():
    # A point 3 cm along the object's x, with the object turned 0.3 rad, comes back there.
    p_obj = np.array([[[0.03, 0.0, 0.07]]])
    p_tracker = p_obj @ TRACKER_T_OBJECT[:3, :3].T + TRACKER_T_OBJECT[:3, 3]
    back = points_in_frame(TRACKER_T_OBJECT[None], p_tracker)
    np.testing.assert_allclose(back, p_obj, atol=1e-12)
    assert pose([0, 0, 0]).shape == (4, 4)


def test_models_folder_beside_the_log(tmp_path, models_dir):
    import shutil

    logs = tmp_path / "set" / "logs"
    logs.mkdir(parents=True)
    make_log(_trials()[:2]).to_csv(logs / "demo.csv", index=False)
    with pytest.raises(ValueError, match="no models folder beside.*--models DIR") as err:
        learn([logs / "demo.csv"], None, tmp_path / "kb.sqlite")
    # both places it looked, by full path: <log dir>/models and the folder above's
    assert f"{logs / 'models'} and {tmp_path / 'set' / 'models'}" in str(err.value)
    with pytest.raises(FileNotFoundError, match="missing.csv not found"):  # before the folder
        learn([logs / "missing.csv"], None, tmp_path / "kb.sqlite")
    shutil.copytree(models_dir, tmp_path / "set" / "models")  # DESIGN.md layout: ../models
    assert learn([logs / "demo.csv"], None, tmp_path / "kb.sqlite").trials_used == 2


def test_a_questionnaire_self_pair_is_skipped_and_counted(tmp_path):
    # box against box is no preference: it would land on the pair table's diagonal
    q = tmp_path / "q.csv"
    q.write_text("subject,primitive_a,primitive_b,choice\n"
                 "s1,cylinder,box,cylinder\ns1,box,Box,box\n")
    summary = learn([], None, tmp_path / "kb.sqlite", questionnaire=q)
    assert (summary.questionnaire_answers, summary.questionnaire_skipped) == (1, 1)
    assert summary.format().splitlines()[0].startswith(
        f"learned the questionnaire (1 answers) into {tmp_path / 'kb.sqlite'}")
    with KnowledgeBase.open(tmp_path / "kb.sqlite") as kb:
        pairs = kb.table("pair_counts").set_index(["primitive", "other"])["count"]
        assert pairs[("box", "box")] == 0 and pairs[("cylinder", "box")] == 1
    with pytest.raises(ValueError, match="row 3: primitive_a and primitive_b are the same "
                                         "primitive"):
        learn([], None, tmp_path / "other.sqlite", questionnaire=q, strict=True)
    assert not (tmp_path / "other.sqlite").exists()


def test_learn_names_a_missing_or_wrong_models_folder_and_log(log_path, models_dir, tmp_path):
    kb_path = tmp_path / "kb.sqlite"
    with pytest.raises(FileNotFoundError, match="models folder .*nosuchdir not found; pass "
                                                "--models DIR"):
        learn([log_path], tmp_path / "nosuchdir", kb_path)
    model = next(models_dir.iterdir())
    with pytest.raises(ValueError, match=f"models folder {model} is a file; pass the folder "
                                         f"holding <object>.obj .*--models {models_dir}"):
        learn([log_path], model, kb_path)
    with pytest.raises(ValueError, match=f"{tmp_path} is a folder, not a demonstration log; "
                                         "give the log files in it"):
        learn([tmp_path], models_dir, kb_path)
    with pytest.raises(ValueError, match="questionnaire .* is a folder; give its CSV file"):
        learn([], None, kb_path, questionnaire=tmp_path)
    assert not kb_path.exists()
