"""learning.learn on a small seeded set of engineer D's simulated demonstrations."""

from __future__ import annotations

import json

import pytest

from graspkb.kb import KnowledgeBase
from graspkb.learning import learn

demos = pytest.importorskip("graspkb.datasets.demos")


@pytest.fixture(scope="module")
def demo_set(tmp_path_factory):
    out = tmp_path_factory.mktemp("demos") / "set"
    return demos.generate_demonstrations(out, subjects=2, seed=3, objects=["mug"],
                                         primitives=["cylinder", "box"])


def test_learner_recovers_the_generating_tables(demo_set, tmp_path):
    kb_path = tmp_path / "kb.sqlite"
    summary = learn(demo_set.logs, demo_set.models_dir, kb_path,
                    questionnaire=demo_set.questionnaire)
    truth = json.loads(demo_set.ground_truth.read_text())
    assert summary.trials == demo_set.n_trials
    assert summary.trials_used >= 0.9 * demo_set.n_trials
    assert summary.region_agreement >= 0.8  # contacts land on the region drawn
    assert summary.questionnaire_answers == 2 * 78  # every subject answers all pairs
    with KnowledgeBase.open(kb_path) as kb:
        # psi (Eq. 26) is the mean D_v of the generated grasps of each type.
        for g, psi in kb.psi_thresholds().items():
            assert psi == pytest.approx(truth["psi"][g], rel=0.05)
        # Near-certain pair preferences of the Thurstone model are learned as such.
        w = kb.derived.preference
        from graspkb.kb.vocabulary import PRIMITIVE_IDS as Q

        strong = [(Q.index(p["a"]), Q.index(p["b"])) for p in truth["pair_preference"]
                  if p["p_a"] > 0.97]
        # With two answers per pair, W = 3/4 when both chose a, 1/2 on a split, 1/4 when
        # neither did (Eq. 22 with the rule of succession).
        values = [w[a, b] for a, b in strong]
        assert min(values) >= 0.5 and sum(values) / len(values) > 0.7
