"""URDF of the simulated hand, generated from :mod:`synthesis.hand`.

Every joint origin, axis and limit is taken from :class:`~synthesis.hand.HandModel`, so the
pybullet forward kinematics equals ``HandModel.link_poses`` (a test checks it to 1 mm).
Collision shapes are the hand model's boxes, capsules and fingertip spheres; links carry
contact parameters (friction) in pybullet's ``<contact>`` extension. The root link
``palm`` has its frame at the wrist (the hand frame); :mod:`synthesis.execution` drives it
as a free 6-DOF base through a fixed constraint.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import NDArray

from graspkb.kb import constants
from graspkb.synthesis.hand import HandModel, LinkSpec

__all__ = ["hand_urdf", "matrix_to_rpy", "write_hand_urdf", "cache_dir"]


def matrix_to_rpy(R: NDArray[np.float64]) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw of a rotation: R = Rz(yaw) Ry(pitch) Rx(roll) (fixed axes)."""
    R = np.asarray(R, dtype=np.float64)
    pitch = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    if np.hypot(R[0, 0], R[1, 0]) < 1e-9:  # gimbal lock: put everything into roll
        return float(np.arctan2(-R[1, 2], R[1, 1])), float(pitch), 0.0
    return float(np.arctan2(R[2, 1], R[2, 2])), float(pitch), float(np.arctan2(R[1, 0], R[0, 0]))


def _origin(T: NDArray[np.float64]) -> str:
    x, y, z = (f"{v:.9g}" for v in T[:3, 3])
    r, p, w = (f"{v:.9g}" for v in matrix_to_rpy(T[:3, :3]))
    return f'<origin xyz="{x} {y} {z}" rpy="{r} {p} {w}"/>'


def _geometry(link: LinkSpec) -> str:
    if link.shape == "box":
        return '<box size="{} {} {}"/>'.format(*(f"{v:.9g}" for v in link.size))
    if link.shape == "capsule":
        r, length = link.size
        return f'<capsule radius="{r:.9g}" length="{length:.9g}"/>'
    return f'<sphere radius="{link.size[0]:.9g}"/>'


def _link_xml(link: LinkSpec, friction: float) -> str:
    inertia = link.inertia
    inertial_origin = link.link_T_shape
    if link.finger == "palm":
        # The root's inertial frame is the hand frame (the wrist), so that pybullet's base
        # pose is the hand pose the constraint drives; parallel-axis shift of the inertia.
        d = link.link_T_shape[:3, 3]
        inertia = inertia + link.mass * (d @ d - d * d)
        inertial_origin = np.eye(4)
    ixx, iyy, izz = (max(v, 1e-6) for v in inertia)  # floor: tiny links stay stable
    parts = [
        f"  <link name={quoteattr(link.name)}>",
        "    <inertial>",
        f"      {_origin(inertial_origin)}",
        f'      <mass value="{link.mass:.9g}"/>',
        f'      <inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" '
        f'izz="{izz:.9g}"/>',
        "    </inertial>",
    ]
    if link.shape != "none":
        geometry = _geometry(link)
        colour = "0.85 0.75 0.65 1" if link.finger != "palm" else "0.3 0.3 0.35 1"
        parts += [
            "    <visual>",
            f"      {_origin(link.link_T_shape)}",
            f"      <geometry>{geometry}</geometry>",
            f'      <material name="{link.finger}"><color rgba="{colour}"/></material>',
            "    </visual>",
            "    <collision>",
            f"      {_origin(link.link_T_shape)}",
            f"      <geometry>{geometry}</geometry>",
            "    </collision>",
            "    <contact>",
            f'      <lateral_friction value="{friction:.6g}"/>',
            f'      <spinning_friction value="{constants.SIM_SPINNING_FRICTION:.6g}"/>',
            f'      <rolling_friction value="{constants.SIM_ROLLING_FRICTION:.6g}"/>',
            "    </contact>",
        ]
    parts.append("  </link>")
    return "\n".join(parts)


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
    out = ['<?xml version="1.0"?>', f'<robot name="graspkb_hand_{hand.side}">']
    out += [_link_xml(link, mu) for link in hand.links]
    for joint in hand.joints:
        ax = " ".join(f"{v:.9g}" for v in joint.axis)
        out += [
            f"  <joint name={quoteattr(joint.name)} type=\"revolute\">",
            f"    <parent link={quoteattr(joint.parent)}/>",
            f"    <child link={quoteattr(joint.child)}/>",
            f"    {_origin(joint.parent_T_joint)}",
            f'    <axis xyz="{ax}"/>',
            f'    <limit lower="{joint.lower:.9g}" upper="{joint.upper:.9g}" '
            f'effort="{joint.effort:.9g}" velocity="{joint.velocity:.9g}"/>',
            f'    <dynamics damping="{constants.SIM_JOINT_DAMPING:.6g}" friction="0"/>',
            "  </joint>",
        ]
    for finger, (chain, distal_T_tip) in hand._chains.items():
        out += [
            f'  <joint name="{finger}_tip_joint" type="fixed">',
            f'    <parent link="{chain[-1].child}"/>',
            f'    <child link="{finger}_tip"/>',
            f"    {_origin(distal_T_tip)}",
            "  </joint>",
        ]
    out.append("</robot>")
    return "\n".join(out) + "\n"


def cache_dir() -> Path:
    """Directory for generated files (URDFs, convex decompositions).

    ``$GRASPKB_CACHE`` if set, else ``<tmp>/graspkb-cache``; created on demand.
    """
    root = Path(os.environ.get("GRASPKB_CACHE") or Path(tempfile.gettempdir()) / "graspkb-cache")
    root.mkdir(parents=True, exist_ok=True)
    return root


def write_hand_urdf(side: str = "right", scale: float = 1.0, *,
                    friction: float | None = None, directory: str | Path | None = None
                    ) -> Path:
    """Write (once; the file name hashes the content) the hand URDF and return its path."""
    text = hand_urdf(HandModel(side, scale), friction=friction)
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    folder = Path(directory) if directory is not None else cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"graspkb_hand_{side}_{digest}.urdf"
    if not path.exists():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)  # atomic: parallel runs never read half a file
    return path
