"""``synthesis.evaluation``: query-then-execute figures on a bundled object, and its inputs."""

from __future__ import annotations

import numpy as np
import pytest

from graspkb.synthesis.evaluation import evaluate, format_report, scene


def test_scene_is_seeded_and_the_practice_seed_differs():
    a, b, c = scene("can", 0, 0), scene("can", 0, 0), scene("can", 0, 1)
    assert a.seed == b.seed and np.array_equal(a.points, b.points)
    assert c.seed != a.seed
    # the can stands on the table: its cloud lies between the table and its height
    assert a.points[:, 2].min() > -0.005 and a.points[:, 2].max() < 0.14


def test_evaluate_one_object_reports_consistent_figures():
    report = evaluate(["can"], instances=1, methods=("graspkb", "power_side"),
                      rank_pool="none")
    assert report["rank_pool"] == "none" and len(report["trials"]) == 1
    row = report["trials"][0]
    for method in ("graspkb", "power_side"):
        r = row[method]
        assert 1 <= r["tried"] <= 5 and len(r["reasons"]) == r["tried"]
        # success@1 means one attempt; a success under B within the top 5 stops the
        # attempts (a success under A need not)
        if r["success_at_1"]:
            assert r["attempts"] == 1 and r["success_top5"]
        if r["success_top5"]:
            assert r["attempts"] <= r["tried"] and "lifted" in r["reasons"][r["attempts"] - 1]
        else:
            assert r["attempts"] == 5
        if r["b_success_top5"]:
            assert r["b_attempts"] == r["tried"] and "held against" in r["reasons"][-1]
            assert r["success_top5"] and r["attempts"] <= r["b_attempts"]  # B needs A
        else:
            assert r["b_attempts"] == 5
        assert len(r["failures"]) == r["tried"]
    assert row["power_side"]["first_grasp"] == "g3" and row["power_side"]["tried"] == 1
    overall = report["overall"]["graspkb"]
    assert overall["success_at_1"] == float(row["graspkb"]["success_at_1"])
    text = format_report(report)
    assert "can" in text and "overall" in text and "1 trials" in text
    # the report states what was simulated and how it was judged
    assert "simulated: bundled object (URDF of its mesh)" in text
    assert "friction: object 0.8, hand 1, table 0.5" in text
    assert "criterion B: after A, 1 x the object's weight along +x -x +y -y +z -z, 1 s each; " \
           "moves < 0.02 m in the hand" in text
    assert row["simulation"]["criterion_b"]["force"] == pytest.approx(
        row["simulation"]["mass"] * 9.81, rel=1e-5)
    assert report["hand"] == "right" and "1 instance(s) per object, right hand" in text


def test_evaluate_validates_its_inputs():
    with pytest.raises(ValueError, match=r"unknown objects \['teapot'\]"):
        evaluate(["teapot"])
    with pytest.raises(ValueError, match="objects names no object; give 'all'"):
        evaluate([])  # no trial: every figure would be NaN
    with pytest.raises(ValueError, match="instances must be >= 1"):
        evaluate(["can"], instances=0)
    with pytest.raises(ValueError, match="unknown methods"):
        evaluate(["can"], methods=("oracle",))
    with pytest.raises(ValueError, match="rank_pool must be one of all, other-objects, none"):
        evaluate(["can"], rank_pool="mine")
    with pytest.raises(ValueError, match="hand must be 'right' or 'left', got 'middle'"):
        evaluate(["can"], hand="middle")
    with pytest.raises(ValueError, match="placement must be one of upright, dropped, got 'up'"):
        evaluate(["can"], placement="up")
