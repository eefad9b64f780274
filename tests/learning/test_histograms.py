"""learning.histograms: every state present; Eq. 29 on long tables."""

from __future__ import annotations

import pandas as pd
import pytest

from graspkb.learning.histograms import count_table, pair_counts, succession_table


def test_count_table_has_every_state():
    obs = pd.DataFrame({"task": ["pick_lift", "pick_lift", "pick_pour"],
                        "grasp": ["g1", "g1", "g2"]})
    table = count_table(obs, {"task": ["pick_place", "pick_lift", "pick_pour"],
                              "grasp": ["g1", "g2", "g3"]})
    assert len(table) == 9 and table["count"].sum() == 3
    assert table.set_index(["task", "grasp"]).loc[("pick_lift", "g1"), "count"] == 2
    assert table.set_index(["task", "grasp"]).loc[("pick_place", "g3"), "count"] == 0
    with pytest.raises(ValueError, match="outside its states: g9"):
        count_table(pd.DataFrame({"grasp": ["g9"]}), {"grasp": ["g1"]})


def test_succession_table_eq29():
    counts = pd.DataFrame({"primitive": ["box"] * 3, "grasp": ["g1", "g2", "g3"],
                           "count": [2, 0, 0]})
    # chi = 33 grasp types, N = 2: seen (2 + 1)/35, unseen 1/35.
    probs = succession_table(counts, over="grasp", chi=33).set_index("grasp")["probability"]
    assert probs["g1"] == pytest.approx(3 / 35) and probs["g2"] == pytest.approx(1 / 35)
    # Default chi = the number of states present (3): (2+1)/5, 1/5.
    probs = succession_table(counts, over="grasp").set_index("grasp")["probability"]
    assert probs.tolist() == pytest.approx([0.6, 0.2, 0.2])


def test_pair_counts_from_answers():
    answers = pd.DataFrame({"choice": ["box", "box", "sphere"],
                            "other": ["sphere", "sphere", "box"]})
    table = pair_counts(answers, ["box", "sphere"]).set_index(["primitive", "other"])["count"]
    assert table[("box", "sphere")] == 2 and table[("sphere", "box")] == 1
    assert table[("box", "box")] == 0
