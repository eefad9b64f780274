"""Hand-built demonstration logs for the learning tests.

A trial holds ``n`` frames at 100 Hz of a hand grasping a standing cylinder (radius 3 cm,
height 20 cm, model ``bottle.obj``; top region z in [5, 10] cm of its centroid frame).
Thumb, index and middle touch the surface at height ``z`` from frame 10 to 39 with 2 N;
ring and little hover (0 N) at ``spread`` from the index. The object sits at
``tracker_T_object`` (translated and turned 0.3 rad about z), the wrist 12 cm beside it and
turned, so every frame change of the learner is exercised.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from graspkb.kb.vocabulary import FINGERS

RADIUS = 0.03
HEIGHT = 0.2


def pose(xyz, yaw=0.0, pitch=0.0, roll=0.0) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()
    out[:3, 3] = xyz
    return out


TRACKER_T_OBJECT = pose([0.5, 0.1, 0.1], yaw=0.3)


def fingertips_object(z: float, spread: float) -> np.ndarray:
    """Object-frame fingertip positions (5, 3): thumb, index, middle on the surface."""
    return np.array([
        [RADIUS, 0.0, z],                      # thumb
        [-RADIUS, 0.0, z],                     # index
        [-RADIUS * 0.8, RADIUS * 0.6, z],      # middle, on the surface too
        [-RADIUS - spread, RADIUS, z - spread],        # ring, hovering
        [-RADIUS - spread, 2 * RADIUS, z - 2 * spread],  # little, hovering
    ])


def trial_frame(trial, subject, *, grasp=None, z=0.07, spread=0.02, task="pick_lift",
                obj="bottle", n=50, touch=(10, 40), force=2.0, region=None) -> pd.DataFrame:
    t = np.arange(n) / 100.0
    tips_o = fingertips_object(z, spread)
    tips_t = tips_o @ TRACKER_T_OBJECT[:3, :3].T + TRACKER_T_OBJECT[:3, 3]
    tracker_T_wrist = TRACKER_T_OBJECT @ pose([0.12, 0.0, z], yaw=2.5, roll=0.4)
    cols: dict[str, object] = {"trial": trial, "subject": subject, "object": obj,
                               "task": task, "t": t}

    def put(prefix, T):
        cols[f"{prefix}_x"], cols[f"{prefix}_y"], cols[f"{prefix}_z"] = T[:3, 3]
        yaw, pitch, roll = Rotation.from_matrix(T[:3, :3]).as_euler("ZYX")
        cols[f"{prefix}_roll"], cols[f"{prefix}_pitch"], cols[f"{prefix}_yaw"] = roll, pitch, yaw

    put("wrist", tracker_T_wrist)
    on = np.zeros(n)
    on[touch[0]:touch[1]] = force
    for i, f in enumerate(FINGERS):
        tip = np.eye(4)
        tip[:3, 3] = tips_t[i]
        put(f, tip)
        cols[f"{f}_force"] = on if i < 3 else np.zeros(n)
    put("object", TRACKER_T_OBJECT)
    if grasp is not None:
        cols["grasp"] = grasp
    if region is not None:
        cols["region"] = region
    return pd.DataFrame({k: np.broadcast_to(v, n) if np.ndim(v) == 0 else v
                         for k, v in cols.items()})


def make_log(trials) -> pd.DataFrame:
    return pd.concat([trial_frame(*a, **k) for a, k in trials], ignore_index=True)


@pytest.fixture(scope="session")
def models_dir(tmp_path_factory):
    import trimesh

    path = tmp_path_factory.mktemp("models")
    trimesh.creation.cylinder(radius=RADIUS, height=HEIGHT, sections=48).export(
        path / "bottle.obj")
    return path
