"""URDF files graspkb writes: one ElementTree writer, and the hand's description with it.

**The writer** (:class:`UrdfShape`, :func:`urdf_robot`, :func:`add_link`, :func:`add_joint`,
:func:`urdf_text`) builds the XML with :mod:`xml.etree.ElementTree`, so names are escaped
and every element is well formed; a document formats all its numbers to one precision
(``digits`` significant digits). Both URDFs graspkb loads into pybullet go through it: the
hand's (:func:`hand_urdf`, below) and the everyday objects'
(:meth:`datasets.objects.EverydayObject.to_urdf`).

**The hand.** Every joint origin, axis and limit is taken from
:class:`~synthesis.hand.HandModel`, so the pybullet forward kinematics equals
``HandModel.link_poses`` (a test checks it to 1 mm). Collision shapes are the hand model's
boxes, capsules and fingertip spheres; links carry contact parameters (friction) in
pybullet's ``<contact>`` extension. The root link ``palm`` has its frame at the wrist (the
hand frame); :mod:`synthesis.execution` drives it as a free 6-DOF base through a fixed
constraint.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants
from graspkb.kb.files import atomic_write
from graspkb.synthesis.hand import HandModel, LinkSpec

__all__ = [
    "UrdfShape",
    "add_joint",
    "add_link",
    "cache_dir",
    "hand_urdf",
    "matrix_to_rpy",
    "urdf_robot",
    "urdf_text",
    "write_hand_urdf",
    "write_urdf",
]

HAND_DIGITS = 9  # significant digits of the hand's URDF: joint origins to 1e-9 m
_HAND_COLOUR = (0.85, 0.75, 0.65, 1.0)
_PALM_COLOUR = (0.3, 0.3, 0.35, 1.0)


# ----------------------------------------------------------------------------- the writer


def matrix_to_rpy(R: NDArray[np.float64]) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw of a rotation: R = Rz(yaw) Ry(pitch) Rx(roll) (fixed axes).

    Parameters
    ----------
    R : ndarray, shape (3, 3)
        Rotation matrix.

    Returns
    -------
    tuple of float
        (roll, pitch, yaw), rad; at gimbal lock (pitch = ±π/2) the yaw is 0.
    """
    R = np.asarray(R, dtype=np.float64)
    pitch = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    if np.hypot(R[0, 0], R[1, 0]) < 1e-9:  # gimbal lock: put everything into roll
        return float(np.arctan2(-R[1, 2], R[1, 1])), float(pitch), 0.0
    return float(np.arctan2(R[2, 1], R[2, 2])), float(pitch), float(np.arctan2(R[1, 0], R[0, 0]))


@dataclass(frozen=True, eq=False)
class UrdfShape:
    """One ``<visual>`` or ``<collision>`` of a link.

    Attributes
    ----------
    geometry : {"box", "capsule", "sphere", "cylinder", "mesh"}
        The URDF geometry element.
    dimensions : mapping of str to float, sequence of float or str
        Its attributes: ``{"size": (x, y, z)}`` (box, full extents, m), ``{"radius": r,
        "length": l}`` (capsule, cylinder; m), ``{"radius": r}`` (sphere), ``{"filename":
        "part.obj", "scale": (1, 1, 1)}`` (mesh). Numbers are formatted by the document.
    link_T_shape : ndarray, shape (4, 4)
        Pose of the shape in the link frame, metres.
    name : str, optional
        The element's ``name`` attribute.
    material : tuple of (str, tuple of float), optional
        Visuals only: a material name and its RGBA colour, each in [0, 1].
    """

    geometry: str
    dimensions: Mapping[str, float | Sequence[float] | str]
    link_T_shape: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    name: str | None = None
    material: tuple[str, tuple[float, float, float, float]] | None = None


def _number(value: float, digits: int) -> str:
    return f"{float(value) + 0.0:.{digits}g}"  # + 0.0: "0", never "-0"


def _numbers(values: float | Iterable[float], digits: int) -> str:
    if isinstance(values, (int, float, np.floating, np.integer)):
        return _number(values, digits)
    return " ".join(_number(v, digits) for v in values)


def _origin(parent: ET.Element, T: ArrayLike, digits: int) -> ET.Element:
    T = np.asarray(T, dtype=np.float64)
    return ET.SubElement(parent, "origin", xyz=_numbers(T[:3, 3], digits),
                         rpy=_numbers(matrix_to_rpy(T[:3, :3]), digits))


def _shape(parent: ET.Element, tag: str, shape: UrdfShape, digits: int) -> None:
    element = ET.SubElement(parent, tag)
    if shape.name is not None:
        element.set("name", shape.name)
    _origin(element, shape.link_T_shape, digits)
    attributes = {k: v if isinstance(v, str) else _numbers(v, digits)
                  for k, v in shape.dimensions.items()}
    ET.SubElement(ET.SubElement(element, "geometry"), shape.geometry, attributes)
    if tag == "visual" and shape.material is not None:
        name, rgba = shape.material
        material = ET.SubElement(element, "material", name=name)
        # colours to 3 decimals: 1/255 steps, and "1" rather than "1.000"
        ET.SubElement(material, "color", rgba=" ".join(f"{round(c, 3):g}" for c in rgba))


def urdf_robot(name: str) -> ET.Element:
    """An empty ``<robot>`` element to add links and joints to.

    Parameters
    ----------
    name : str
        The robot's name.

    Returns
    -------
    xml.etree.ElementTree.Element
    """
    return ET.Element("robot", name=name)


def add_link(robot: ET.Element, name: str, *, mass: float, inertia: ArrayLike,
             inertial_T: ArrayLike | None = None, visuals: Sequence[UrdfShape] = (),
             collisions: Sequence[UrdfShape] = (), contact: Mapping[str, float] | None = None,
             digits: int = 6) -> ET.Element:
    """Add a ``<link>`` with its inertial, visuals, collisions and pybullet contact.

    The keyword options are the link element's children, each optional but the mass and
    inertia, so that a call reads as the URDF it writes.

    Parameters
    ----------
    robot : Element
        From :func:`urdf_robot`.
    name : str
        Link name.
    mass : float
        kg.
    inertia : array_like, shape (3, 3) or (3,)
        Inertia tensor about the inertial frame, kg m², or its diagonal.
    inertial_T : array_like, shape (4, 4), optional
        Pose of the inertial frame (centre of mass) in the link frame, metres; identity by
        default.
    visuals, collisions : sequence of UrdfShape
        In order.
    contact : mapping of str to float, optional
        pybullet's ``<contact>`` children, e.g. ``{"lateral_friction": 1.0}``.
    digits : int
        Significant digits of every number.

    Returns
    -------
    Element
        The link.
    """
    link = ET.SubElement(robot, "link", name=name)
    inertial = ET.SubElement(link, "inertial")
    _origin(inertial, np.eye(4) if inertial_T is None else inertial_T, digits)
    ET.SubElement(inertial, "mass", value=_number(mass, digits))
    tensor = np.asarray(inertia, dtype=np.float64)
    if tensor.shape == (3,):
        tensor = np.diag(tensor)
    ET.SubElement(inertial, "inertia", {
        key: _number(tensor[i, j], digits)
        for key, (i, j) in (("ixx", (0, 0)), ("ixy", (0, 1)), ("ixz", (0, 2)),
                            ("iyy", (1, 1)), ("iyz", (1, 2)), ("izz", (2, 2)))})
    for shape in visuals:
        _shape(link, "visual", shape, digits)
    for shape in collisions:
        _shape(link, "collision", shape, digits)
    if contact:
        element = ET.SubElement(link, "contact")
        for key, value in contact.items():
            ET.SubElement(element, key, value=_number(value, digits))
    return link


def add_joint(robot: ET.Element, name: str, kind: str, parent: str, child: str,
              parent_T_joint: ArrayLike, *, axis: ArrayLike | None = None,
              limit: Mapping[str, float] | None = None,
              dynamics: Mapping[str, float] | None = None, digits: int = 6) -> ET.Element:
    """Add a ``<joint>``.

    The five positional arguments are what every URDF joint needs; the keyword options
    are its optional children (``axis``, ``limit``, ``dynamics``), as in the file.

    Parameters
    ----------
    robot : Element
        From :func:`urdf_robot`.
    name, kind : str
        Joint name and type (``"revolute"``, ``"fixed"``, …).
    parent, child : str
        Link names.
    parent_T_joint : array_like, shape (4, 4)
        Joint frame in the parent link frame, metres.
    axis : array_like, shape (3,), optional
        Unit axis in the joint frame.
    limit, dynamics : mapping of str to float, optional
        Attributes of ``<limit>`` (``lower``, ``upper`` rad, ``effort`` N m, ``velocity``
        rad/s) and ``<dynamics>`` (``damping``, ``friction``).
    digits : int
        Significant digits of every number.

    Returns
    -------
    Element
        The joint.
    """
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    _origin(joint, parent_T_joint, digits)
    if axis is not None:
        ET.SubElement(joint, "axis", xyz=_numbers(np.asarray(axis, dtype=float), digits))
    for tag, values in (("limit", limit), ("dynamics", dynamics)):
        if values is not None:
            ET.SubElement(joint, tag, {k: _number(v, digits) for k, v in values.items()})
    return joint


def urdf_text(robot: ET.Element) -> str:
    """The URDF document of ``robot``: an XML declaration, then the indented tree.

    Parameters
    ----------
    robot : Element
        From :func:`urdf_robot`.

    Returns
    -------
    str
        Ending in a newline.
    """
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def write_urdf(path: str | Path, robot: ET.Element) -> Path:
    """Write ``robot`` to ``path`` atomically (a reader never sees half a file).

    Parameters
    ----------
    path : path
        Destination; its folder must exist.
    robot : Element
        From :func:`urdf_robot`.

    Returns
    -------
    Path
    """
    path = Path(path)
    with atomic_write(path, "w", encoding="utf-8") as fh:
        fh.write(urdf_text(robot))
    return path


def cache_dir() -> Path:
    """Directory for generated files (URDFs, convex decompositions).

    Returns
    -------
    Path
        ``$GRASPKB_CACHE`` if set, else ``<tmp>/graspkb-cache``; created on demand.
    """
    root = Path(os.environ.get("GRASPKB_CACHE") or Path(tempfile.gettempdir()) / "graspkb-cache")
    root.mkdir(parents=True, exist_ok=True)
    return root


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
