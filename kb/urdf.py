"""The URDF writer: robots described with ElementTree, one precision per document.

:class:`UrdfShape`, :func:`urdf_robot`, :func:`add_link`, :func:`add_joint` and
:func:`urdf_text` build the XML with :mod:`xml.etree.ElementTree`, so names are escaped and
every element is well formed; a document formats all its numbers to one precision
(``digits`` significant digits). Both URDFs graspkb loads into pybullet go through it: the
hand's (:mod:`graspkb.synthesis.urdf`) and the everyday objects'
(:meth:`graspkb.datasets.objects.EverydayObject.to_urdf`). Orientations are written as
URDF's fixed-axis ``rpy`` (:func:`graspkb.kb.rotations.rpy_from_matrix`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb.files import atomic_write
from graspkb.kb.rotations import rpy_from_matrix

__all__ = ["UrdfShape", "add_joint", "add_link", "urdf_robot", "urdf_text", "write_urdf"]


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
    """One number to ``digits`` significant digits (``%g``)."""
    return f"{float(value) + 0.0:.{digits}g}"  # + 0.0: "0", never "-0"


def _numbers(values: float | Iterable[float], digits: int) -> str:
    """A number, or numbers separated by spaces (``xyz``, ``size``)."""
    if isinstance(values, (int, float, np.floating, np.integer)):
        return _number(values, digits)
    return " ".join(_number(v, digits) for v in values)


def _origin(parent: ET.Element, T: ArrayLike, digits: int) -> ET.Element:
    """Add ``<origin xyz rpy>`` of the (4, 4) pose ``T`` (metres, radians) to ``parent``."""
    T = np.asarray(T, dtype=np.float64)
    return ET.SubElement(parent, "origin", xyz=_numbers(T[:3, 3], digits),
                         rpy=_numbers(rpy_from_matrix(T[:3, :3]), digits))


def _shape(parent: ET.Element, tag: str, shape: UrdfShape, digits: int) -> None:
    """Add ``shape`` to the link ``parent`` as a ``<visual>`` or ``<collision>`` (``tag``)."""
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
        ``<robot name="...">`` with no children.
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
        Ending in a newline. ``robot`` is indented in place (its text and tails change).
    """
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def write_urdf(path: str | Path, robot: ET.Element) -> Path:
    """Write ``robot`` to ``path`` atomically (a reader never sees half a file).

    Parameters
    ----------
    path : str or Path
        Destination; its folder must exist.
    robot : Element
        From :func:`urdf_robot`.

    Returns
    -------
    Path
        ``path``, the file written (UTF-8).

    Raises
    ------
    OSError
        The file cannot be written (missing folder, full disk); the error names ``path``.
    """
    path = Path(path)
    with atomic_write(path, "w", encoding="utf-8") as fh:
        fh.write(urdf_text(robot))
    return path


