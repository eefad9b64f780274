"""The open hand's occupancy as points, for the feasibility rules' collision checks.

A grid over the palm slab and the straight (open) fingers, in the hand frame of
:mod:`graspkb.synthesis.hand` (wrist at the origin, +z along the middle finger, the palm
facing -y), with the sizes of :mod:`graspkb.kb.constants` (multi paper Fig. 8.9).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C

__all__ = ["hand_volume_points"]


@lru_cache(maxsize=4)
def _hand_points_local(wrist_to_palm: float) -> NDArray[np.float64]:
    """Points (n, 4) homogeneous, hand frame: the palm slab and the open (straight) fingers.

    A 5 x 2 x 9 grid (about 2 cm apart across the palm, 2.4 cm along it): across the palm
    (x), the palm surface and the back of the hand (y = 0, thickness), from the palm's wrist
    edge to the finger tips (z).
    """
    half_w = C.HAND_PALM_WIDTH / 2
    z0 = wrist_to_palm - C.HAND_PALM_LENGTH / 2
    z1 = wrist_to_palm + C.HAND_PALM_LENGTH / 2 + C.HAND_FINGER_LENGTH
    x, y, z = np.meshgrid(np.linspace(-half_w, half_w, 5), [0.0, C.HAND_THICKNESS],
                          np.linspace(z0, z1, 9), indexing="ij")
    pts = np.column_stack([x.ravel(), y.ravel(), z.ravel(), np.ones(x.size)])
    pts.setflags(write=False)
    return pts


def hand_volume_points(
    object_T_hand: ArrayLike, wrist_to_palm: float = C.HAND_WRIST_TO_PALM
) -> NDArray[np.float64]:
    """Points representing the open hand's occupancy (multi paper Fig. 8.9).

    Parameters
    ----------
    object_T_hand : array_like, shape (4, 4) or (k, 4, 4)
        Hand pose(s) in the object frame.
    wrist_to_palm : float
        ΔW_H (m).

    Returns
    -------
    ndarray, shape (n, 3) or (k, n, 3)
        The points in the object frame (m).

    Raises
    ------
    ValueError
        ``object_T_hand`` has another shape.
    """
    T = np.asarray(object_T_hand, dtype=np.float64)
    if T.shape[-2:] != (4, 4):
        raise ValueError(f"object_T_hand must have shape (4, 4) or (k, 4, 4), got {T.shape}")
    local = _hand_points_local(float(wrist_to_palm))
    return (local @ np.swapaxes(T, -1, -2))[..., :3]
