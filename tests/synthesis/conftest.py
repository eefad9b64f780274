"""Shared fixtures of the synthesis tests."""

from __future__ import annotations

import pandas as pd
import pytest

from graspkb.kb import KnowledgeBase


@pytest.fixture
def small_kb(tmp_path):
    """Cylinder: g1 x8, g2 x2; box: g27 x5; cylinder chosen over box 9 times of 10."""
    kb = KnowledgeBase.open(tmp_path / "kb.sqlite", create=True)
    kb.add_counts("grasp_primitive_counts", pd.DataFrame(
        {"primitive": ["cylinder", "cylinder", "box"], "grasp": ["g1", "g2", "g27"],
         "count": [8, 2, 5]}))
    kb.add_counts("pair_counts", pd.DataFrame(
        {"primitive": ["cylinder", "box"], "other": ["box", "cylinder"], "count": [9, 1]}))
    yield kb
    kb.close()


@pytest.fixture
def kb_path(tmp_path):
    """A knowledge-base file of grasp-type counts only (cylinder: g1 x8, g2 x2; box: g27 x5)."""
    path = tmp_path / "kb.sqlite"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.add_counts("grasp_primitive_counts", pd.DataFrame(
            {"primitive": ["cylinder", "cylinder", "box"], "grasp": ["g1", "g2", "g27"],
             "count": [8, 2, 5]}))
    return path
