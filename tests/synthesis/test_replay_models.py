"""A replayed demonstration shows its object from any model file the learner reads (a
.pcd or .npy model made trimesh raise NotImplementedError before)."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from graspkb.decomposition import save_cloud
from graspkb.synthesis.replay import _object_body


@pytest.mark.parametrize("suffix", [".npy", ".pcd", ".ply"])
def test_a_cloud_model_is_shown_as_its_hull(tmp_path, rng, suffix):
    points = rng.uniform(-0.03, 0.03, size=(200, 3))
    path = tmp_path / f"cup{suffix}"
    if suffix == ".npy":
        np.save(path, points)
    else:
        save_cloud(path, points)
    client = p.connect(p.DIRECT)
    try:
        body = _object_body(p, client, path)  # trimesh reads no .pcd nor .npy: load_cloud does
        assert body is not None and body >= 0
        (shape,) = p.getVisualShapeData(body, physicsClientId=client)
        assert shape[2] == p.GEOM_MESH  # the cloud's convex hull, drawn (no collision shape)
    finally:
        p.disconnect(client)
