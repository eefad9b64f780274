"""The hand's URDF, written with the core's URDF writer (:mod:`graspkb.kb.urdf`).

 Every joint origin, axis and limit is taken from
:class:`~synthesis.hand.HandModel`, so the pybullet forward kinematics equals
``HandModel.link_poses`` (a test checks it to 1 mm). Collision shapes are the hand model's
boxes, capsules and fingertip spheres; links carry contact parameters (friction) in
pybullet's ``<contact>`` extension. The root link ``palm`` has its frame at the wrist (the
hand frame); :mod:`synthesis.execution` drives it as a free 6-DOF base through a fixed
constraint.
"""

from __future__ import annotations

import hashlib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from graspkb.kb import constants
from graspkb.kb.files import atomic_write
from graspkb.kb.paths import cache_dir
from graspkb.kb.urdf import UrdfShape, add_joint, add_link, urdf_robot, urdf_text
from graspkb.synthesis.hand import HandModel, LinkSpec

__all__ = [
    "hand_urdf",
    "write_hand_urdf",
]

HAND_DIGITS = 9  # significant digits of the hand's URDF: joint origins to 1e-9 m
_HAND_COLOUR = (0.85, 0.75, 0.65, 1.0)
_PALM_COLOUR = (0.3, 0.3, 0.35, 1.0)


# ----------------------------------------------------------------------------- the hand


def _hand_link(robot: ET.Element, link: LinkSpec, friction: float) -> None:
    inertia = link.inertia
    inertial_T = link.link_T_shape
    if link.finger == "palm":
        # The root's inertial frame is the hand frame (the wrist), so that pybullet's base
        # pose is the hand pose the constraint drives; parallel-axis shift of the inertia.
        d = link.link_T_shape[:3, 3]
        inertia = inertia + link.mass * (d @ d - d * d)
        inertial_T = np.eye(4)
    inertia = np.array([max(v, 1e-6) for v in inertia])  # floor: tiny links stay stable
    visuals, collisions, contact = [], [], None
    if link.shape != "none":
        if link.shape == "box":
            dimensions = {"size": link.size}
        elif link.shape == "capsule":
            dimensions = {"radius": link.size[0], "length": link.size[1]}
        else:
            dimensions = {"radius": link.size[0]}
        colour = _HAND_COLOUR if link.finger != "palm" else _PALM_COLOUR
        visuals = [UrdfShape(link.shape, dimensions, link.link_T_shape,
                             material=(link.finger, colour))]
        collisions = [UrdfShape(link.shape, dimensions, link.link_T_shape)]
        contact = {"lateral_friction": friction,
                   "spinning_friction": constants.SIM_SPINNING_FRICTION,
                   "rolling_friction": constants.SIM_ROLLING_FRICTION}
    add_link(robot, link.name, mass=link.mass, inertia=inertia, inertial_T=inertial_T,
             visuals=visuals, collisions=collisions, contact=contact, digits=HAND_DIGITS)


def hand_urdf(hand: HandModel, *, friction: float | None = None) -> str:
    """The URDF text of ``hand``.

    Parameters
    ----------
    hand : HandModel
        The model (side and scale).
    friction : float, optional
        Lateral (Coulomb) friction coefficient of every link; default
        ``kb.constants.SIM_HAND_FRICTION`` (rubber-like finger pads).

    Returns
    -------
    str
        URDF with links ``palm``, ``<finger>_<segment>``, ``<finger>_tip`` and the 22
        revolute joints of ``hand.joint_names`` (plus fixed ``<finger>_tip_joint``).
    """
    mu = constants.SIM_HAND_FRICTION if friction is None else float(friction)
    if not (np.isfinite(mu) and mu >= 0):
        raise ValueError(f"friction must be a finite coefficient >= 0, got {friction}")
    robot = urdf_robot(f"graspkb_hand_{hand.side}")
    for link in hand.links:
        _hand_link(robot, link, mu)
    for joint in hand.joints:
        add_joint(robot, joint.name, "revolute", joint.parent, joint.child,
                  joint.parent_T_joint, axis=joint.axis,
                  limit={"lower": joint.lower, "upper": joint.upper, "effort": joint.effort,
                         "velocity": joint.velocity},
                  dynamics={"damping": constants.SIM_JOINT_DAMPING, "friction": 0.0},
                  digits=HAND_DIGITS)
    for finger, (chain, distal_T_tip) in hand.chains.items():
        add_joint(robot, f"{finger}_tip_joint", "fixed", chain[-1].child, f"{finger}_tip",
                  distal_T_tip, digits=HAND_DIGITS)
    return urdf_text(robot)


def write_hand_urdf(side: str = "right", scale: float = 1.0, *,
                    friction: float | None = None, directory: str | Path | None = None
                    ) -> Path:
    """Write (once; the file name hashes the content) the hand URDF and return its path.

    Parameters
    ----------
    side : {"right", "left"}
    scale : float
        Hand size factor (1 = Shadow size).
    friction : float, optional
        Lateral friction of every link (:func:`hand_urdf`).
    directory : path, optional
        Where to write it; default :func:`cache_dir`.

    Returns
    -------
    Path
        ``graspkb_hand_<side>_<hash>.urdf``.
    """
    text = hand_urdf(HandModel(side, scale), friction=friction)
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    folder = Path(directory) if directory is not None else cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"graspkb_hand_{side}_{digest}.urdf"
    if not path.exists():
        with atomic_write(path, "w") as fh:  # parallel runs never read half a file
            fh.write(text)
    return path
