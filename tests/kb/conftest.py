"""Fixtures of the knowledge-base tests: execution results to feed, and processes that start
together."""

from __future__ import annotations

import json

import pytest

# fork: the children share the parent's imports and start in milliseconds, so processes
# released by one barrier really race (spawn would import graspkb in each, seconds apart)


def _write_result(path, attempts=((True, "g1"), (False, "g2"))):
    """An execution result of `attempts` (success, grasp) on a cylinder's side; no context
    features, so each adds to the counted rank pool."""
    path.write_text(json.dumps({"graspkb": "execution-result", "version": 1,
                                "task": "pick_lift", "attempts": [
        {"rank": i + 1, "grasp": g, "primitive": "cylinder", "approach": "side",
         "part": "middle", "success": ok} for i, (ok, g) in enumerate(attempts)]}))
    return path


@pytest.fixture
def write_result():
    """``write_result(path, attempts=((True, "g1"), (False, "g2")))``: an execution result
    of (success, grasp) attempts on a cylinder's side, without context features."""
    return _write_result
