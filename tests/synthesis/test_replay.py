import numpy as np
import pandas as pd
import pytest

from kb.vocabulary import FINGERS
from synthesis.hand import HandModel
from synthesis.replay import replay_log, retarget


@pytest.fixture(scope="module")
def hand():
    return HandModel("right")


@pytest.mark.parametrize("gid", ["g1", "g24", "g27"])
def test_retarget_reaches_fingertip_targets(hand, gid):
    q_true = hand.grasp_posture(gid, 0.04)
    targets = hand.fingertip_positions(q_true)
    q, errors = retarget(hand, targets)  # from the flat hand
    assert errors.shape == (5,)
    assert np.all(errors < 1e-3)
    np.testing.assert_allclose(hand.fingertip_positions(q), targets, atol=1e-3)


def test_retarget_ignores_missing_fingers(hand):
    targets = hand.fingertip_positions(hand.grasp_posture("g24", 0.02))
    targets[2:] = np.nan  # middle, ring, little not tracked
    q, errors = retarget(hand, targets)
    assert np.all(errors[:2] < 1e-3) and np.all(np.isnan(errors[2:]))


def test_retarget_validates_targets(hand):
    with pytest.raises(ValueError, match=r"targets must have shape \(5, 3\)"):
        retarget(hand, np.zeros((4, 3)))


def _log(hand, path):
    """Three frames of a trial: the wrist 0.3 m above the table, the hand closing."""
    rows = []
    for k, s in enumerate((0.0, 0.5, 1.0)):
        tips = hand.fingertip_positions(hand.synergy_postures("g3", s)) + [0.0, 0.0, 0.3]
        row = {"trial": "t1", "subject": "s1", "object": "can", "task": "pick_lift",
               "t": k / 120, "wrist_x": 0.0, "wrist_y": 0.0, "wrist_z": 0.3, "wrist_roll": 0.0,
               "wrist_pitch": 0.0, "wrist_yaw": 0.0, "object_x": 0.0, "object_y": 0.0,
               "object_z": 0.0, "object_roll": 0.0, "object_pitch": 0.0, "object_yaw": 0.0}
        for f, (x, y, z) in zip(FINGERS, tips, strict=True):
            row.update({f"{f}_x": x, f"{f}_y": y, f"{f}_z": z, f"{f}_roll": 0.0,
                        f"{f}_pitch": 0.0, f"{f}_yaw": 0.0, f"{f}_force": 1.0})
        rows.append(row)
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def test_replay_log_retargets_a_trial(hand, tmp_path):
    log = _log(hand, tmp_path / "demo.csv")
    out = replay_log(log, "t1", every=1, record=tmp_path / "replay.gif")
    assert out["frames"] == 3
    assert out["max_error"] < 1e-3
    assert (tmp_path / "replay.gif").stat().st_size > 0
    with pytest.raises(ValueError, match="trial 'nope' is not in demo.csv"):
        replay_log(log, "nope")
