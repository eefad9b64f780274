"""The five-finger hand modelled on the Shadow hand: structure, postures, the model.

- :mod:`~synthesis.hand.structure`: joints, links, sizes and frames; forward kinematics.
- :mod:`~synthesis.hand.postures`: the 33 grasp types' open and closed postures.
- :mod:`~synthesis.hand.model`: :class:`HandModel`, which caches both per side and scale
  and measures apertures; the URDF of a model is :func:`synthesis.urdf.hand_urdf`.
"""

from graspkb.synthesis.hand.model import HandModel, mean_squared_fingertip_distance
from graspkb.synthesis.hand.postures import Posture
from graspkb.synthesis.hand.structure import PALM_THICKNESS, FingerChain, JointSpec, LinkSpec

__all__ = [
    "FingerChain",
    "HandModel",
    "JointSpec",
    "LinkSpec",
    "PALM_THICKNESS",
    "Posture",
    "mean_squared_fingertip_distance",
]
