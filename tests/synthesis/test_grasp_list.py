"""Algorithm 4 on hand-built object models and a small hand-made knowledge base."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from graspkb.decomposition.model import Part
from graspkb.kb import constants as C
from graspkb.kb.constants import HAND_WRIST_TO_PALM as D
from graspkb.synthesis.formats.frame import load_frame, save_frame
from graspkb.synthesis.formats.grasp_list import read_grasp_list, write_grasp_list
from graspkb.synthesis.planning.query import synthesize, synthesize_query
from graspkb.synthesis.poses import paper_grasp_frame
from tests.synthesis.shapes import box, cylinder, make_model, two_part_object


def test_ranking_follows_the_posteriors(small_kb):
    q = synthesize_query(two_part_object(), small_kb)
    # Eq. 23 by hand: prior (1, 0.5) (vertical-bottom factor), W[cyl, box] = 10/12:
    # P(top) = (10/12) / (10/12 + 0.5 * 2/12) = 10/11.
    assert q.part_posterior["top"] == pytest.approx(10 / 11)
    best = q.candidates[0]
    assert (best.part, best.grasp, best.approach) == ("top", "g1", "top")
    # Eq. 29-30: (8 + 1) / (10 + 33) for g1 on a cylinder; approach 0.5; no outcomes.
    assert best.factors == pytest.approx({"part": 10 / 11, "grasp": 9 / 43, "approach": 0.5,
                                          "fit": 1.0, "lever": 1.0, "rank_pool": 1.0})
    assert best.score == pytest.approx(10 / 11 * 9 / 43 * 0.5)
    scores = [c.score for c in q.candidates]
    assert scores == sorted(scores, reverse=True)
    g2 = next(c for c in q.candidates if c.grasp == "g2" and c.part == "top")
    assert g2.factors["grasp"] == pytest.approx(3 / 43)
    box_best = next(c for c in q.candidates if c.part == "bottom")
    assert box_best.grasp == "g27" and box_best.factors["grasp"] == pytest.approx(6 / 38)
    assert [c.rank for c in q.candidates] == list(range(1, len(q.candidates) + 1))


def test_grasp_frames_of_a_standing_cylinder_are_eqs_33_35(small_kb, monkeypatch):
    # the synthesis poses, before the alignment on the part (synthesis.alignment)
    monkeypatch.setattr("graspkb.synthesis.planning.query.align_candidates", lambda c, m, h: c)
    q = synthesize_query(two_part_object(), small_kb)
    top = next(c for c in q.candidates if c.part == "top" and c.approach == "top")
    right = next(c for c in q.candidates if c.part == "top" and c.variant == "right")
    c = np.array([0, 0, 0.05])
    lit = paper_grasp_frame("side", np.eye(3), 0.03, 0.05, D)
    lit[:3, 3] += c
    assert np.allclose(right.object_T_grasp, lit)
    expected_top = np.array([[0, 0, 1, -D], [1, 0, 0, 0], [0, 1, 0, 0.05], [0, 0, 0, 1.0]])
    expected_top[:3, 3] += c
    assert np.allclose(top.object_T_grasp, expected_top)
    # The cylinder's lateral scales are alike: a frontal side approach too.
    assert any(c.part == "top" and c.variant == "front" for c in q.candidates)
    # The box's (6 x 4 cm) are not: one side approach, palm on the 4 cm face (from the robot,
    # along the longer x), the hand spanning the 4 cm.
    box_side = [c for c in q.candidates if c.part == "bottom" and c.approach == "side"]
    assert {c.variant for c in box_side} == {"front"}
    assert all(np.isclose(c.aperture, 0.04) for c in box_side)


def test_standing_bottle_middle_gets_no_top_grasp(small_kb):
    model = make_model([("top", cylinder(0.012, 0.03, [0, 0, 0.095])),
                        ("middle", cylinder(0.035, 0.065, [0, 0, 0.0])),
                        ("bottom", cylinder(0.035, 0.03, [0, 0, -0.095]))], [0, 0, 0.125])
    cands = synthesize(model, small_kb, explain=True)
    middle_top = [c for c in cands if c.part == "middle" and c.approach == "top"]
    assert middle_top and not any(c.feasible for c in middle_top)
    assert all("top approach to the middle part of a standing object" in c.reason
               for c in middle_top)
    assert not any(c.feasible for c in cands if c.part == "bottom" and c.approach == "top")
    assert any(c.feasible and c.part == "top" and c.approach == "top" for c in cands)


def test_other_parts_are_obstacles(small_kb):
    # A wide lid (box 12 x 12 cm) on a thin stem: a side grasp of the stem right under the
    # lid puts the hand (8.8 cm wide, thumb up) into the lid.
    model = make_model([("top", box([0.06, 0.06, 0.01], [0, 0, 0.03])),
                        ("bottom", cylinder(0.01, 0.02, [0, 0, 0.0]))], [0, 0, 0.2],
                       vertical=True)
    cands = synthesize(model, small_kb, explain=True)
    stem_side = [c for c in cands if c.part == "bottom" and c.approach == "side"]
    assert stem_side and all("hand collides with the top part" in c.reason for c in stem_side)
    # The lid itself is graspable.
    assert any(c.feasible and c.part == "top" for c in cands)


def test_table_discards_low_side_grasps(small_kb):
    # A flat box lying on the table, 2 cm tall: every side grasp puts the hand below z = 0.
    model = make_model([("whole", box([0.03, 0.05, 0.01], [0, 0, 0]))], [0, 0, 0.01],
                       vertical=False)
    cands = synthesize(model, small_kb, explain=True)
    side = [c for c in cands if c.approach == "side"]
    assert side and all("below the table" in c.reason for c in side)


def test_feedback_changes_the_ranking(small_kb):
    before = synthesize(two_part_object(), small_kb)
    assert (before[0].grasp, before[0].approach) == ("g1", "top")
    small_kb.record_outcome("cylinder", "g1", "top", None, False, count=3)
    after = synthesize(two_part_object(), small_kb)
    top_g1 = next(c for c in after if c.grasp == "g1" and c.approach == "top")
    assert top_g1.factors["rank_pool"] == pytest.approx((0 + 1) / (3 + 2) / 0.5)
    assert (after[0].grasp, after[0].approach) == ("g1", "side")
    assert top_g1.rank > before[0].rank
    small_kb.record_outcome("cylinder", "g2", "side", None, True, count=10)
    g2 = next(c for c in synthesize(two_part_object(), small_kb) if c.grasp == "g2")
    assert g2.factors["rank_pool"] == pytest.approx(11 / 12 / 0.5)


def test_the_other_hands_outcomes_count_half(small_kb):
    # Three failures of the right hand's top g1: for the left hand they count 0.5 each
    # (RANK_POOL_OTHER_HAND), (0 + 1) / (1.5 + 2) / 0.5 = 0.5714; one left failure of its
    # own on top: (0 + 1) / (2.5 + 2) / 0.5 = 0.4444.
    small_kb.record_outcome("cylinder", "g1", "top", None, False, count=3)

    def top_g1(hand):
        cands = synthesize(two_part_object(), small_kb, hand=hand)
        return next(c for c in cands if c.grasp == "g1" and c.approach == "top")

    assert top_g1("right").factors["rank_pool"] == pytest.approx(1 / 5 / 0.5)
    assert top_g1("left").factors["rank_pool"] == pytest.approx(1 / 3.5 / 0.5)
    small_kb.record_outcome("cylinder", "g1", "top", None, False, hand="left")
    assert top_g1("left").factors["rank_pool"] == pytest.approx(1 / 4.5 / 0.5)
    assert top_g1("right").factors["rank_pool"] == pytest.approx(1 / 5.5 / 0.5)


def test_json_round_trip_validates(small_kb, tmp_path):
    q = synthesize_query(two_part_object(), small_kb, top_k=5)
    path = write_grasp_list(tmp_path / "g.json", q, cloud="hand-built")
    raw = json.loads(path.read_text())
    assert raw["graspkb"] == "grasp-list" and raw["version"] == 1
    assert len(raw["grasps"]) == 5
    for g in raw["grasps"]:
        for key, pose_key in (("object_T_grasp", "grasp_pose"), ("object_T_pregrasp",
                                                                  "pregrasp")):
            T = np.array(g[key])
            R = T[:3, :3]
            assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
            assert np.allclose(Rotation.from_quat(g[pose_key]["quat_xyzw"]).as_matrix(), R)
            assert np.allclose(g[pose_key]["position"], T[:3, 3])
        assert g["score"] == pytest.approx(np.prod(list(g["factors"].values())))
    back = read_grasp_list(path)
    assert back["grasps"][0].grasp == q.candidates[0].grasp
    assert np.allclose(back["world_T_object"], q.model.input_T_object)


def test_the_list_records_its_cloud_files_hash_points_and_scale(small_kb, tmp_path):
    import hashlib

    q = synthesize_query(two_part_object(), small_kb, top_k=2)
    cloud = tmp_path / "c.ply"
    cloud.write_bytes(b"any bytes: the hash is of the file")
    raw = json.loads(write_grasp_list(tmp_path / "g.json", q, cloud=str(cloud),
                                      scale=0.001).read_text())
    assert raw["cloud_sha256"] == hashlib.sha256(cloud.read_bytes()).hexdigest()
    assert raw["cloud_points"] == 400  # two parts of 200 points
    assert raw["scale"] == 0.001
    back = read_grasp_list(tmp_path / "g.json")
    assert back["cloud_points"] == 400 and back["scale"] == 0.001
    # a cloud that is no file (an array queried in Python): nothing to hash, no scale
    raw = json.loads(write_grasp_list(tmp_path / "h.json", q, cloud="hand-built").read_text())
    assert not {"cloud_sha256", "cloud_points", "scale"} & set(raw)
    for bad in (0, -1.0, True, "0.001"):
        with pytest.raises(ValueError, match="scale must be a positive number"):
            write_grasp_list(tmp_path / "h.json", q, scale=bad)


@pytest.mark.parametrize(("edit", "message"), [
    ({"object": [1]}, "object: must be an object or null, got a list of 1"),
    ({"object": {"parts": "abc"}}, "object/parts: must be a list or null, got 'abc'"),
    ({"object": {"parts": [1]}}, "object/parts/0: must be an object, got 1"),
    ({"object": {"parts": [{"region": "lid"}]}},
     "object/parts/0/region: must be one of top, middle, bottom, whole, got 'lid'"),
    ({"object": {"parts": [{"region": "top", "points": "12"}]}},
     "object/parts/0/points: must be an integer or null, got '12'"),
    ({"object": {"parts": [{"region": "top", "points": -3}]}},
     "object/parts/0/points: must be >= 0, got -3"),
    ({"object": {"parts": [{"region": "top", "superquadric": [1, 2]}]}},
     "object/parts/0/superquadric: must be an object or null, got a list of 2"),
    ({"cloud_sha256": "abc"}, "cloud_sha256: must match ^[0-9a-f]{64}$, got 'abc'"),
    ({"cloud_points": True}, "cloud_points: must be an integer or null, got true"),
    ({"cloud_points": 3.0}, "cloud_points: must be an integer or null, got 3.0"),
    ({"scale": "0.001"}, "scale: must be a number or null, got '0.001'"),
    ({"scale": 0}, "scale: must be > 0, got 0"),
    ({"scale": float("nan")}, "scale: must be a finite number > 0 (0.001 for millimetres), "
                              "got nan"),
    ({"cloud": 3}, "cloud: must be text or null, got 3"),
    ({"grasps": [1]}, "grasps/0: must be an object, got 1"),
    ({"task": "juggle"}, "task: must be one of null, pick_place, pick_lift, pick_pour, got "
                         "'juggle'"),
])
def test_a_malformed_object_or_cloud_field_is_one_line(small_kb, tmp_path, edit, message):
    q = synthesize_query(two_part_object(), small_kb, top_k=2)
    path = write_grasp_list(tmp_path / "g.json", q)
    doc = json.loads(path.read_text())
    doc.update(edit)
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError) as exc:
        read_grasp_list(path)
    assert str(exc.value).startswith(f"{path}: ") and message in str(exc.value)
    assert "\n" not in str(exc.value)


def test_validators(small_kb, tmp_path):
    with pytest.raises(ValueError, match=r"points must have shape \(n, 3\)"):
        synthesize(np.zeros((10, 2)), small_kb)
    with pytest.raises(ValueError, match="cloud has 5 finite points; a query needs at least"):
        synthesize(np.zeros((5, 3)), small_kb)
    with pytest.raises(ValueError, match="unknown task 'juggle'"):
        synthesize(two_part_object(), small_kb, task="juggle")
    with pytest.raises(ValueError, match="hand must be 'right' or 'left'"):
        synthesize(two_part_object(), small_kb, hand="both")
    with pytest.raises(ValueError, match="top_k must be a positive number"):
        synthesize(two_part_object(), small_kb, top_k=0)
    sq = cylinder(0.03, 0.05, [0, 0, 0])
    model = make_model([("whole", sq)], [0, 0, 0.05])
    unfitted = Part("whole", model.parts[0].indices, None, None, False, "too few points")
    from dataclasses import replace

    with pytest.raises(ValueError, match=r"nothing fittable \(whole: too few points\)"):
        synthesize(replace(model, parts=(unfitted,)), small_kb)
    bad = tmp_path / "bad.json"
    bad.write_text('{"graspkb": "execution-result"}')
    with pytest.raises(ValueError, match="is not a graspkb grasp list"):
        read_grasp_list(bad)


def test_a_cloud_metres_wide_is_an_error_not_an_empty_list(small_kb, tmp_path):
    # A 12 cm can saved in millimetres spans 120 "m": every candidate would be discarded.
    can = cylinder(0.035, 0.06, [0, 0, 0]).sample_surface(600, seed=0) + [0.5, 0.0, 0.06]
    assert synthesize(can, small_kb)  # in metres: grasps
    with pytest.raises(ValueError, match=r"the cloud spans 120 m, more than 3 m: in "
                                         r"millimetres, scale it by 0\.001"):
        synthesize(can * 1000.0, small_kb)
    # The KB may be given by its path (opened for the query) or be missing: one line each.
    small_kb.close()
    path = tmp_path / "kb.sqlite"
    assert [c.grasp for c in synthesize(can, path)] == [c.grasp for c in synthesize(can, str(path))]
    with pytest.raises(FileNotFoundError, match="knowledge base .*nope.sqlite not found"):
        synthesize(can, tmp_path / "nope.sqlite")


def test_a_coin_lying_on_the_table_has_no_top_grasp(small_kb):
    # A 2.5 cm coin, 2 mm thick: its top is 2 mm up, below the 9 mm fingertips, which would
    # press its edge from above and squeeze it away (feasibility rule 6).
    coin = cylinder(0.0125, 0.001, [0, 0, 0]).sample_surface(800, seed=0) + [0.4, 0.0, 0.001]
    query = synthesize_query(coin, small_kb)
    assert not query.candidates
    reasons = {c.reason for c in query.discarded if c.approach == "top"}
    assert reasons and all(r.startswith("part top 2.0 mm above the table, below the "
                                        "fingertips' 9 mm radius") for r in reasons), reasons


def test_a_cloud_off_the_table_plane_is_warned(small_kb, caplog):
    # DESIGN.md's frame has the table at z = 0; a camera-frame cloud floats (or sinks)
    can = cylinder(0.035, 0.06, [0, 0, 0]).sample_surface(600, seed=0) + [0.5, 0.0, 0.06]
    with caplog.at_level("WARNING", logger="graspkb.decomposition.io"):
        assert synthesize(can, small_kb)
    assert not caplog.records
    for shift, words in ((0.8, "0.800 m above"), (-0.5, "0.500 m below")):
        caplog.clear()
        with caplog.at_level("WARNING", logger="graspkb.decomposition.io"):
            synthesize(can + [0.0, 0.0, shift], small_kb)
        assert f"the cloud's lowest point is {words} the table top" in caplog.text
        assert "z = 0" in caplog.text
    # the can with the table it stands on (60 cm square, 1 mm noise): the table's 1800
    # points and the can's bottom face on z = 0, 78 % of 2400 (the bundled partial views
    # have at most 4 % there)
    rng = np.random.default_rng(0)
    table = np.column_stack([rng.uniform(0.2, 0.8, (1800, 1)), rng.uniform(-0.3, 0.3, (1800, 1)),
                             rng.normal(0.0, 0.001, (1800, 1))])
    caplog.clear()
    with caplog.at_level("WARNING", logger="graspkb.decomposition.io"):
        synthesize_query(np.vstack([can, table]), small_kb)
    assert "78 % of the cloud lies on the table plane z = 0, 0.60 m wide: it still holds " \
        "the table; remove it first (graspkb clean --remove-table)" in caplog.text


def test_frame_files_round_trip_and_refuse_what_is_not_rigid(tmp_path):
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("ZYX", [0.3, -0.2, 1.1]).as_matrix()
    T[:3, 3] = [0.1, -0.2, 0.45]
    path = save_frame(tmp_path / "frame.json", T, plane=[0, 0, 1, 0], cloud="scan.ply")
    np.testing.assert_array_equal(load_frame(path), T)
    with pytest.raises(ValueError, match=r"world_T_input\[:3, :3\] must be a proper rotation"):
        save_frame(tmp_path / "bad.json", np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(FileNotFoundError, match="missing.json not found"):
        load_frame(tmp_path / "missing.json")
    (tmp_path / "text.json").write_text("not json")
    with pytest.raises(ValueError, match="is not valid JSON"):
        load_frame(tmp_path / "text.json")


def test_object_identity_and_task_table(small_kb):
    # Two known objects: a "can" of three cylinders, grasped by its middle to pour, and a
    # "crate" of three boxes.
    rows = [("can", r, "cylinder", 10) for r in ("top", "middle", "bottom")]
    rows += [("crate", r, "box", 10) for r in ("top", "middle", "bottom")]
    small_kb.add_counts("component_counts", pd.DataFrame(
        rows, columns=["object", "region", "primitive", "count"]))
    small_kb.add_counts("region_counts", pd.DataFrame(
        [("pick_pour", "can", "middle", 12), ("pick_pour", "can", "top", 1),
         ("pick_lift", "can", "top", 6)], columns=["task", "object", "region", "count"]))
    model = make_model([("top", cylinder(0.035, 0.03, [0, 0, 0.09])),
                        ("middle", cylinder(0.035, 0.06, [0, 0, 0.0])),
                        ("bottom", cylinder(0.035, 0.03, [0, 0, -0.09]))], [0, 0, 0.12])
    q = synthesize_query(model, small_kb, task="pick_pour")
    assert q.identity == "can" and q.object_posterior["can"] > 0.99
    expected = small_kb.part_posterior_task(
        ["cylinder"] * 3, ["top", "middle", "bottom"], "pick_pour", "can",
        prior=list(small_kb.part_posterior(["cylinder"] * 3, ["top", "middle", "bottom"],
                                           True).values()))
    assert q.part_posterior == pytest.approx(expected)
    assert max(q.part_posterior, key=q.part_posterior.get) == "middle"
    assert q.candidates[0].part == "middle" and q.candidates[0].approach == "side"
    # Without a task: the pair table only (all cylinders: the prior with the bottom bias).
    q0 = synthesize_query(model, small_kb)
    assert q0.part_posterior == pytest.approx({"top": 0.4, "middle": 0.4, "bottom": 0.2})


def test_side_grasp_is_raised_off_the_table(small_kb, monkeypatch):
    # A 6 cm tall block: centred at 3 cm, the thumb-up hand (8.8 cm across) would reach
    # 1.4 cm below the table; raised by 1.4 cm (<= 0.8 x its 3 cm half-height) it clears it.
    # (The synthesis poses, before the alignment on the part: synthesis.alignment.)
    monkeypatch.setattr("graspkb.synthesis.planning.query.align_candidates", lambda c, m, h: c)
    model = make_model([("whole", box([0.02, 0.03, 0.03], [0, 0, 0]))], [0, 0, 0.03],
                       vertical=False)
    q = synthesize_query(model, small_kb)
    side = [c for c in q.candidates if c.approach == "side"]
    lift = C.HAND_PALM_WIDTH / 2 - 0.03
    assert side and all(np.isclose(c.lift, lift) for c in side)
    assert all(np.isclose(c.object_T_grasp[2, 3], lift) for c in side)
    assert all(c.lift == 0.0 for c in q.candidates if c.approach == "top")


def test_rendered_bottle_middle_gets_no_top_grasp(small_kb):
    # The bundled bottle, seen by the simulated depth sensor, decomposed for real.
    from graspkb.datasets import make_object, render_cloud

    points, _ = render_cloud(make_object("bottle", seed=0), view="partial", seed=0)
    cands = synthesize(points, small_kb, explain=True)
    assert any(c.feasible for c in cands)
    middle_top = [c for c in cands if c.part == "middle" and c.approach == "top"]
    assert middle_top and all(not c.feasible and "standing object" in c.reason
                              for c in middle_top)
    # Every feasible top grasp is palm down on the top part.
    for c in cands:
        if c.feasible and c.approach == "top":
            assert c.part == "top" and np.allclose(c.object_T_grasp[:3, 1], [0, 0, 1])


def test_a_document_names_files_from_its_folder_and_is_followed_only_inside_it(tmp_path):
    import os

    from graspkb.synthesis.formats.documents import document_name, document_path

    doc = tmp_path / "out" / "grasps.json"
    doc.parent.mkdir()
    (tmp_path / "out" / "c.ply").write_text("")
    (tmp_path / "top.ply").write_text("")
    (tmp_path / "out" / "away.ply").symlink_to(tmp_path / "top.ply")
    assert document_name(tmp_path / "out" / "c.ply", doc) == "c.ply"
    assert document_name(tmp_path / "top.ply", doc) == os.path.join("..", "top.ply")
    assert document_name("mug", doc) == "mug"  # a bundled name, no file
    assert document_path("c.ply", doc) == tmp_path / "out" / "c.ply"
    assert document_path(str(tmp_path / "out" / "c.ply"), doc) == tmp_path / "out" / "c.ply"
    for outside in ("../top.ply", str(tmp_path / "top.ply"), "away.ply", "/etc/passwd"):
        with pytest.raises(ValueError, match=r"grasps.json names its cloud outside its own "
                                             r"folder; graspkb follows such paths only with "
                                             r"--allow-outside"):
            document_path(outside, doc, what="cloud")
    assert document_path("../top.ply", doc, allow_outside=True) == \
        tmp_path / "out" / ".." / "top.ply"
    with pytest.raises(ValueError, match="the cloud it names is no file name"):
        document_path("", doc, what="cloud")


def test_a_grasp_list_names_its_cloud_from_its_own_folder(tmp_path, monkeypatch):
    import json
    import shutil

    from graspkb.synthesis.cli import main
    from graspkb.synthesis.experiments.default_kb import bundled_data_dir

    shutil.copy(bundled_data_dir() / "samples" / "bottle_partial.ply", tmp_path / "b.ply")
    monkeypatch.chdir(tmp_path)
    assert main(["query", "b.ply", "--top", "1", "--json", "out/g.json"]) == 0
    assert json.loads((tmp_path / "out" / "g.json").read_text())["cloud"] == "../b.ply"
    assert main(["query", "b.ply", "--top", "1", "--json", "g.json"]) == 0
    assert json.loads((tmp_path / "g.json").read_text())["cloud"] == "b.ply"


def test_the_schemas_ship_with_the_package_and_their_vocabularies_are_the_kbs():
    import importlib.resources

    from jsonschema import Draft202012Validator

    from graspkb.kb.vocabulary import APPROACHES, HANDS, REGIONS, TASKS
    from graspkb.synthesis.formats.documents import schema

    folder = importlib.resources.files("graspkb.synthesis.formats") / "schemas"
    names = sorted(p.name for p in folder.iterdir())
    assert names == ["execution_result.schema.json", "frame.schema.json",
                     "grasp_list.schema.json"]
    for name in ("grasp_list", "execution_result", "frame"):
        Draft202012Validator.check_schema(schema(name))  # a valid draft 2020-12 schema
    grasp_list, result = schema("grasp_list"), schema("execution_result")
    for doc in (grasp_list, result):
        assert doc["properties"]["task"]["enum"] == [None, *TASKS]
        assert doc["properties"]["hand"]["enum"] == [None, *HANDS]
        assert doc["$defs"]["region"]["enum"] == list(REGIONS)
    entry = grasp_list["$defs"]["grasp"]["properties"]
    assert entry["approach"]["enum"] == list(APPROACHES)


def test_the_planner_and_check_candidate_give_every_candidate_the_same_reason(small_kb):
    # One rule order (feasibility.GraspVerdicts): each candidate of a query, feasible or
    # discarded, gets from check_candidate the reason (or None) the planner gave it.
    from graspkb.synthesis import feasibility as feas

    model = two_part_object()
    q = synthesize_query(model, small_kb)
    fitted = {p.region: p for p in model.parts}
    T = np.asarray(model.input_T_object, dtype=float)
    up = T[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    kinds = set()
    for c in [*q.candidates, *q.discarded]:
        sq = fitted[c.part].superquadric
        half = float(sq.scale[int(np.argmax(np.abs(sq.rotation.T @ up)))])
        top = float(T[2, :3] @ np.asarray(sq.translation) + T[2, 3]) + half
        reason = feas.check_candidate(
            approach=c.approach, region=c.part, vertical=bool(model.vertical),
            grasp_id=c.grasp, width=c.aperture, object_T_grasp=c.object_T_grasp,
            object_T_pregrasp=c.object_T_pregrasp, input_T_object=T,
            obstacles=[(r, p.superquadric) for r, p in fitted.items() if r != c.part],
            part_top=top)
        assert reason == c.reason, (c.grasp, c.part, c.approach)
        kinds.add((c.reason or "feasible").split(" ")[0])
    assert len(q.candidates) > 0 and len(kinds) >= 3  # feasible ones and two rules at least
