"""Posteriors of kb.inference worked by hand (core paper Eqs. 20-32)."""

from __future__ import annotations

import numpy as np
import pytest

from graspkb.kb import inference as inf
from graspkb.kb.vocabulary import GRASP_IDS, PRIMITIVE_IDS, REGIONS

CYL, BOX, SPH = (PRIMITIVE_IDS.index(q) for q in ("cylinder", "box", "sphere"))


def _pairs(*wins: tuple[int, int, int]) -> np.ndarray:
    counts = np.zeros((13, 13))
    for a, b, n in wins:
        counts[a, b] = n
    return counts


def test_bayes_update_eq20_and_map():
    # prior (0.5, 0.25, 0.25), likelihood (0.2, 0.4, 0.4): joint 0.1, 0.1, 0.1 -> 1/3 each.
    post = inf.bayes_update([0.5, 0.25, 0.25], [0.2, 0.4, 0.4])
    np.testing.assert_allclose(post, [1 / 3] * 3)
    assert inf.map_estimate([0.1, 0.7, 0.2], ("a", "b", "c")) == "b"


def test_sequential_update_posterior_becomes_prior():
    # Two observations with likelihoods (0.9, 0.1) then (0.5, 0.5) then (0.2, 0.8):
    # product 0.09 vs 0.04 -> 9/13, 4/13.
    post = inf.sequential_update([0.5, 0.5], [[0.9, 0.1], [0.5, 0.5], [0.2, 0.8]])
    np.testing.assert_allclose(post, [9 / 13, 4 / 13])


def test_bayes_update_rejects_zero_evidence_and_bad_shapes():
    with pytest.raises(ValueError, match="zero posterior"):
        inf.bayes_update([1.0, 0.0], [0.0, 1.0])
    with pytest.raises(ValueError, match="equal length"):
        inf.bayes_update([1.0, 0.0], [0.0, 1.0, 0.5])
    with pytest.raises(ValueError, match="non-negative"):
        inf.bayes_update([1.0, -1.0], [0.5, 0.5])
    with pytest.raises(ValueError, match="finite"):
        inf.bayes_update([1.0, np.nan], [0.5, 0.5])
    with pytest.raises(ValueError, match="finite"):
        inf.bayes_update([1.0, np.inf], [0.5, 0.5])


def test_rule_of_succession_eq29():
    np.testing.assert_allclose(inf.rule_of_succession([2, 0, 0]), [3 / 5, 1 / 5, 1 / 5])
    # 33 grasp types, N = 5 occurrences: an unseen grasp gets 1 / (5 + 33).
    counts = np.zeros(33)
    counts[0] = 5
    p = inf.rule_of_succession(counts, chi=33)
    assert p[1] == pytest.approx(1 / 38) and p[0] == pytest.approx(6 / 38)
    assert p.sum() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="non-negative"):
        inf.rule_of_succession([1, -1])


def test_normalise_counts_eq22():
    np.testing.assert_allclose(inf.normalise_counts([[1, 3], [0, 0]]), [[0.25, 0.75], [0, 0]])


def test_pair_preference_table():
    # cylinder chosen over box 3 times, box over cylinder once: (3+1)/(4+2) = 2/3.
    w = inf.pair_preference(_pairs((CYL, BOX, 3), (BOX, CYL, 1)))
    assert w[CYL, BOX] == pytest.approx(2 / 3) and w[BOX, CYL] == pytest.approx(1 / 3)
    assert w[SPH, BOX] == 0.5 and w[CYL, CYL] == 0.5  # unasked pair, same primitive
    with pytest.raises(ValueError, match="square"):
        inf.pair_preference(np.zeros((13, 12)))


def test_two_parts_and_vertical_bottom_bias():
    w = inf.pair_preference(_pairs((CYL, BOX, 3), (BOX, CYL, 1)))
    regions = ("top", "bottom")
    # Horizontal: uniform prior, top = W[cyl, box] = 2/3.
    post = inf.part_posterior_pairs(w, [CYL, BOX], inf.part_prior(regions, vertical=False))
    np.testing.assert_allclose(post, [2 / 3, 1 / 3])
    # Vertical, factor 0.5: prior (2/3, 1/3); top ∝ 2/3·2/3 = 4/9, bottom ∝ 1/3·1/3 = 1/9
    # -> top 0.8, bottom 0.2.
    prior = inf.part_prior(regions, vertical=True, factor=0.5)
    np.testing.assert_allclose(prior, [2 / 3, 1 / 3])
    post = inf.part_posterior_pairs(w, [CYL, BOX], prior)
    np.testing.assert_allclose(post, [0.8, 0.2])
    with pytest.raises(ValueError, match="factor"):
        inf.part_prior(regions, vertical=True, factor=0.0)


def test_three_parts_full_posterior_and_dual_combination():
    # W[sph, cyl] = (3+1)/(4+2) = 2/3, W[cyl, box] = 2/3, W[sph, box] = (1+1)/(1+2) = 2/3.
    w = inf.pair_preference(_pairs((SPH, CYL, 3), (CYL, SPH, 1), (CYL, BOX, 3), (BOX, CYL, 1),
                                   (SPH, BOX, 1)))
    prior = inf.part_prior(("top", "middle", "bottom"), vertical=False)
    # Parts top = cylinder, middle = sphere, bottom = box:
    # cyl ∝ W[c,s] W[c,b] = 1/3 · 2/3 = 2/9; sph ∝ 2/3 · 2/3 = 4/9; box ∝ 1/3 · 1/3 = 1/9
    # -> 2/7, 4/7, 1/7.
    post = inf.part_posterior_pairs(w, [CYL, SPH, BOX], prior)
    np.testing.assert_allclose(post, [2 / 7, 4 / 7, 1 / 7])
    # Dual combination: top vs middle -> (1/3, 2/3), middle wins; middle vs bottom ->
    # (2/3, 1/3), middle wins.
    dual = inf.dual_combination(w, [CYL, SPH, BOX], prior)
    assert dual.winner == 1
    assert [(s.first, s.second) for s in dual.stages] == [(0, 1), (1, 2)]
    assert dual.stages[0].p_second == pytest.approx(2 / 3)
    assert dual.stages[1].p_first == pytest.approx(2 / 3)


def test_part_posterior_task_eq28():
    # Mug, parts (top, middle); tasks (place, lift, pour): place 0, 0; lift 2, 2; pour 1, 6.
    counts = np.array([[0, 0], [2, 2], [1, 6]])
    lik, prior = inf.task_likelihood(counts, task_index=2)
    # P(pour | top) = (1+1)/(3+3) = 1/3, P(pour | middle) = (6+1)/(8+3) = 7/11.
    np.testing.assert_allclose(lik, [1 / 3, 7 / 11])
    # P(top) = (3+1)/(11+2) = 4/13, P(middle) = 9/13.
    np.testing.assert_allclose(prior, [4 / 13, 9 / 13])
    # top ∝ 1/3·4/13 = 44/429, middle ∝ 7/11·9/13 = 189/429 -> 44/233, 189/233.
    post = inf.part_posterior_task(lik, prior)
    np.testing.assert_allclose(post, [44 / 233, 189 / 233])


def _grasp_table():
    counts = np.zeros((13, 33))
    counts[CYL, 0] = 2  # cylinder: g1 twice (N = 2)
    counts[BOX, 1] = 1  # box: g2 once (N = 1)
    return inf.rule_of_succession(counts, axis=1, chi=33)


def test_grasp_posterior_single_primitive_is_its_fig19_row():
    table = _grasp_table()
    # P(g1 | cylinder) = (2+1)/(2+33) = 3/35, unseen 1/35.
    assert table[CYL, 0] == pytest.approx(3 / 35) and table[CYL, 5] == pytest.approx(1 / 35)
    np.testing.assert_allclose(inf.grasp_posterior(table, [CYL]), table[CYL])


def test_grasp_posterior_sequence_of_primitives_eq30():
    table = _grasp_table()
    # cylinder then box, uniform prior: g1 ∝ 3/35·1/34, g2 ∝ 1/35·2/34, others 1/35·1/34:
    # weights 3, 2 and 31 × 1 -> g1 = 3/36, g2 = 2/36, others 1/36.
    post = inf.grasp_posterior(table, [CYL, BOX])
    assert post[0] == pytest.approx(3 / 36) and post[1] == pytest.approx(2 / 36)
    assert post[7] == pytest.approx(1 / 36)


def test_long_sequence_equals_stepwise_update():
    table = _grasp_table()
    seq = [CYL, BOX] * 6  # 12 > the one-product shortcut: the step-by-step path
    stepwise = inf.sequential_update(np.full(33, 1 / 33), [table[i] for i in seq])
    np.testing.assert_allclose(inf.grasp_posterior(table, seq), stepwise)
    np.testing.assert_allclose(inf.grasp_posterior(table, seq[:4]),
                               inf.sequential_update(np.full(33, 1 / 33),
                                                     [table[i] for i in seq[:4]]))


def test_grasp_posterior_with_task_prior():
    table = _grasp_table()
    task_counts = np.zeros(33)
    task_counts[1] = 3  # g2 seen 3 times in the task: P(g2 | T) = 4/36, others 1/36
    prior = inf.rule_of_succession(task_counts, chi=33)
    # cylinder: g1 ∝ 3·1, g2 ∝ 1·4, 31 others ∝ 1·1 -> total 38; g2 = 4/38.
    post = inf.grasp_posterior(table, [CYL], prior)
    assert post[1] == pytest.approx(4 / 38) and post[0] == pytest.approx(3 / 38)


def test_primitive_posterior_eq31_uniform_prior():
    table = _grasp_table()
    post = inf.primitive_posterior(table, [GRASP_IDS.index("g1")])
    # P(g1 | cyl) = 3/35, P(g1 | box) = 1/34, unseen primitives 1/33 (11 of them).
    weights = np.full(13, 1 / 33)
    weights[CYL], weights[BOX] = 3 / 35, 1 / 34
    np.testing.assert_allclose(post, weights / weights.sum())
    assert PRIMITIVE_IDS[int(np.argmax(post))] == "cylinder"


def test_object_posterior_eq32():
    top, bottom = REGIONS.index("top"), REGIONS.index("bottom")
    counts = np.zeros((2, 4, 13))
    counts[0, top, CYL] = counts[0, bottom, BOX] = 1  # object A: cylinder over box
    counts[1, top, SPH] = counts[1, bottom, BOX] = 1  # object B: sphere over box
    tables = inf.rule_of_succession(counts, axis=2)  # per region: seen 2/14, unseen 1/14
    # Query (cylinder, box): A ∝ 2/14·2/14, B ∝ 1/14·2/14 -> A = 2/3.
    post = inf.object_posterior(tables, [top, bottom], [CYL, BOX])
    np.testing.assert_allclose(post, [2 / 3, 1 / 3])
    with pytest.raises(ValueError, match="equal"):
        inf.object_posterior(tables, [top], [CYL, BOX])


def test_default_regions():
    assert inf.default_regions(1) == ("whole",)
    assert inf.default_regions(3) == ("top", "middle", "bottom")
    with pytest.raises(ValueError, match="1 to 3 parts"):
        inf.default_regions(4)
