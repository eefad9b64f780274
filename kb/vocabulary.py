"""The fixed vocabulary of graspkb: primitives, grasp types, tasks, regions, fingers.

Everything here is immutable data with lookup by id and by name. The tables follow
``shared/DESIGN.md`` (13 primitives) and ``shared/TAXONOMY.md`` (the 33 grasp types of
Feix et al. 2016, the grasp list of the core paper). For the three rows that
``TAXONOMY.md`` marks as disputed (g18, g20, g25) the "B" resolution is used, as the
taxonomy's Fig. 4 cells do; those rows carry ``disputed=True``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = [
    "FINGERS",
    "FINGER_PAIRS",
    "GRASPS",
    "GRASP_IDS",
    "PRIMITIVES",
    "PRIMITIVE_IDS",
    "REGIONS",
    "TASKS",
    "APPROACHES",
    "HANDS",
    "Grasp",
    "Primitive",
    "check_approach",
    "check_finger",
    "check_hand",
    "check_region",
    "check_task",
    "grasp",
    "primitive",
]

FINGERS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")

# The seven fingertip pairs of Algorithm 3 / Eq. 25, in the paper's order:
# t-i, t-m, t-r, t-l, i-m, m-r, r-l.
FINGER_PAIRS: tuple[tuple[str, str], ...] = (
    ("thumb", "index"),
    ("thumb", "middle"),
    ("thumb", "ring"),
    ("thumb", "little"),
    ("index", "middle"),
    ("middle", "ring"),
    ("ring", "little"),
)

# Regions of a segmented object (core paper Section 3.1.1); a small object is `whole`.
REGIONS: tuple[str, ...] = ("top", "middle", "bottom", "whole")

# The core paper's three tasks (Section 4.4).
TASKS: tuple[str, ...] = ("pick_place", "pick_lift", "pick_pour")

APPROACHES: tuple[str, ...] = ("top", "side")

HANDS: tuple[str, ...] = ("right", "left")


def _normalise(name: str) -> str:
    """Lower case, ``_`` and ``-`` as spaces, runs of blanks as one: the lookup key."""
    return " ".join(str(name).strip().lower().replace("_", " ").replace("-", " ").split())


def _plural(noun: str) -> str:
    """English plural of a vocabulary noun: task -> tasks, approach -> approaches."""
    return noun + ("es" if noun.endswith(("s", "x", "z", "ch", "sh")) else "s")


def _check_choice(value: str, valid: tuple[str, ...], what: str) -> str:
    """``value`` normalised with underscores if it is in ``valid``, else a ``ValueError``."""
    if not isinstance(value, str):
        raise ValueError(f"{what} must be a string, got {type(value).__name__}")
    key = _normalise(value).replace(" ", "_")
    if key not in valid:
        raise ValueError(f"unknown {what} {value!r}; valid {_plural(what)}: "
                         f"{', '.join(valid)}")
    return key


def check_task(task: str) -> str:
    """Return the canonical task id, or raise ``ValueError`` listing the valid ones.

    Parameters
    ----------
    task : str
        Case, surrounding blanks, and ``-`` or a space for ``_`` are forgiven
        (``"Pick-Lift"`` -> ``"pick_lift"``).

    Returns
    -------
    str
        One of :data:`TASKS` (``pick_place``, ``pick_lift``, ``pick_pour``).

    Raises
    ------
    ValueError
        ``task`` is not a string, or names no known task; the message lists the valid
        tasks.
    """
    return _check_choice(task, TASKS, "task")


def check_region(region: str) -> str:
    """Return the canonical region name, or raise ``ValueError`` listing the valid ones.

    Parameters
    ----------
    region : str
        Case, surrounding blanks, and ``-`` or a space for ``_`` are forgiven
        (``" Top "`` -> ``"top"``).

    Returns
    -------
    str
        One of :data:`REGIONS` (``top``, ``middle``, ``bottom``, ``whole``).

    Raises
    ------
    ValueError
        ``region`` is not a string, or names no known region; the message lists the valid
        regions.
    """
    return _check_choice(region, REGIONS, "region")


def check_finger(finger: str) -> str:
    """Return the canonical finger name, or raise ``ValueError`` listing the valid ones.

    Parameters
    ----------
    finger : str
        Case, surrounding blanks, and ``-`` or a space for ``_`` are forgiven
        (``"Thumb"`` -> ``"thumb"``).

    Returns
    -------
    str
        One of :data:`FINGERS` (``thumb`` ... ``little``).

    Raises
    ------
    ValueError
        ``finger`` is not a string, or names no known finger; the message lists the valid
        fingers.
    """
    return _check_choice(finger, FINGERS, "finger")


def check_hand(hand: str, what: str = "hand") -> str:
    """Return ``hand`` if it is ``"right"`` or ``"left"`` (exactly), else raise ``ValueError``.

    Parameters
    ----------
    hand : str
        ``"right"`` or ``"left"``, lower case exactly (not normalised).
    what : str
        What the message calls the value (``"trial 3: hand"``).

    Returns
    -------
    str
        ``hand`` unchanged.

    Raises
    ------
    ValueError
        ``hand`` is anything else; the message names ``what``.
    """
    if hand not in HANDS:
        raise ValueError(f"{what} must be 'right' or 'left', got {hand!r}")
    return hand


def check_approach(approach: str) -> str:
    """Return ``"top"`` or ``"side"``, or raise ``ValueError``.

    Parameters
    ----------
    approach : str
        Case, surrounding blanks, and ``-`` or a space for ``_`` are forgiven
        (``"SIDE"`` -> ``"side"``).

    Returns
    -------
    str
        One of :data:`APPROACHES` (``top``, ``side``).

    Raises
    ------
    ValueError
        ``approach`` is not a string, or names no known approach; the message lists the valid
        approaches.
    """
    return _check_choice(approach, APPROACHES, "approach")


# --------------------------------------------------------------------------- primitives

ScaleRule = Literal["all_differ", "two_alike", "all_alike", "not_all_alike", "any"]


@dataclass(frozen=True)
class Primitive:
    """One of the 13 superquadric primitives (core paper Section 3.2).

    Attributes
    ----------
    id : str
        Stable identifier, e.g. ``"rounded_box"``.
    name : str
        Human-readable name.
    eps : tuple of float
        Prototype exponents (e1, e2); classification is nearest prototype.
    scales : str
        Which scale pattern the class needs: ``all_differ``, ``two_alike``,
        ``all_alike``, ``not_all_alike`` or ``any`` ("alike" = max/min <= 1.2).
    concave : bool
        True for the classes whose prototype needs exponents above 2 (the concave
        fitting range, up to 4.0).
    index : int
        Position in :data:`PRIMITIVES` (row of the knowledge-base tables).
    """

    id: str
    name: str
    eps: tuple[float, float]
    scales: ScaleRule
    concave: bool
    index: int


_PRIMITIVE_ROWS: tuple[tuple[str, str, tuple[float, float], ScaleRule], ...] = (
    ("box", "box", (0.1, 0.1), "all_differ"),
    ("cuboid", "cuboid (square prism)", (0.1, 0.1), "two_alike"),
    ("cube", "cube", (0.1, 0.1), "all_alike"),
    ("rounded_box", "rounded box", (0.5, 0.5), "any"),
    ("cylinder", "cylinder", (0.1, 1.0), "any"),
    ("ellipsoid", "ellipsoid", (1.0, 1.0), "not_all_alike"),
    ("sphere", "sphere", (1.0, 1.0), "all_alike"),
    ("octahedron", "octahedron", (2.0, 2.0), "any"),
    ("rounded_spinning_top", "rounded spinning-top (double cone)", (2.0, 1.0), "any"),
    ("squared_spinning_top", "squared spinning-top", (2.0, 0.1), "any"),
    ("star_spinning_top", "star spinning-top", (2.0, 3.0), "any"),
    ("spherical_arch", "variation 1 of the sphere (arch)", (1.0, 3.0), "any"),
    ("butterfly", "variation 2 of the sphere (butterfly)", (3.0, 1.0), "any"),
)

PRIMITIVES: tuple[Primitive, ...] = tuple(
    Primitive(pid, name, eps, scales, max(eps) > 2.0, i)
    for i, (pid, name, eps, scales) in enumerate(_PRIMITIVE_ROWS)
)
PRIMITIVE_IDS: tuple[str, ...] = tuple(p.id for p in PRIMITIVES)

_PRIMITIVE_LOOKUP: dict[str, Primitive] = {}
for _p in PRIMITIVES:
    _PRIMITIVE_LOOKUP[_normalise(_p.id)] = _p
    _PRIMITIVE_LOOKUP[_normalise(_p.name)] = _p
_PRIMITIVE_LOOKUP.update(
    {
        "square prism": PRIMITIVES[1],
        "double cone": PRIMITIVES[8],
        "arch": PRIMITIVES[11],
        "sphere variation 1": PRIMITIVES[11],
        "sphere variation 2": PRIMITIVES[12],
    }
)


def primitive(key: str | int | Primitive) -> Primitive:
    """Look a primitive up by id (``"rounded_box"``), name (``"rounded box"``) or index.

    Parameters
    ----------
    key : str, int or Primitive
        An id or name (case, ``_`` and ``-`` forgiven; aliases such as ``"double cone"``
        and ``"square prism"`` too), an index 0 … 12 into :data:`PRIMITIVES`, or a
        :class:`Primitive` (returned as it is).

    Returns
    -------
    Primitive

    Raises
    ------
    ValueError
        For an unknown key or an index out of range; the message lists the valid ids.
    """
    if isinstance(key, Primitive):
        return key
    if isinstance(key, int) and not isinstance(key, bool):
        if 0 <= key < len(PRIMITIVES):
            return PRIMITIVES[key]
        raise ValueError(f"primitive index must be in 0..{len(PRIMITIVES) - 1}, got {key}")
    found = _PRIMITIVE_LOOKUP.get(_normalise(key)) if isinstance(key, str) else None
    if found is None:
        raise ValueError(
            f"unknown primitive {key!r}; valid primitives: {', '.join(PRIMITIVE_IDS)}"
        )
    return found


# --------------------------------------------------------------------------- grasp types

GraspClass = Literal["power", "intermediate", "precision"]
Opposition = Literal["palm", "pad", "side"]
Thumb = Literal["abducted", "adducted"]


@dataclass(frozen=True)
class Grasp:
    """One of the 33 grasp types of the human grasp taxonomy (``shared/TAXONOMY.md``).

    Attributes
    ----------
    id : str
        ``"g1"`` … ``"g33"``.
    number : int
        1 … 33.
    name : str
        Lower-case name, e.g. ``"quadpod"``.
    grasp_class : str
        ``power``, ``intermediate`` or ``precision``.
    opposition : str
        ``palm``, ``pad`` or ``side``.
    vf2 : tuple of str
        Fingers forming virtual finger 2.
    vf3 : tuple of str
        A finger countering a task force (may be empty).
    thumb : str
        ``abducted`` or ``adducted``.
    disputed : bool
        True for the rows whose attributes the public tables disagree on (g18, g20,
        g25); tests should not assert on their attributes.
    """

    id: str
    number: int
    name: str
    grasp_class: GraspClass
    opposition: Opposition
    vf2: tuple[str, ...]
    vf3: tuple[str, ...]
    thumb: Thumb
    disputed: bool = False

    @property
    def index(self) -> int:
        """Position in :data:`GRASPS` (column of the knowledge-base tables)."""
        return self.number - 1

    @property
    def fingers(self) -> tuple[str, ...]:
        """Digits that take part: VF1 (thumb unless palm opposition), VF2 and VF3."""
        used = set(self.vf2) | set(self.vf3)
        if self.opposition != "palm" or self.thumb == "abducted":
            used.add("thumb")
        return tuple(f for f in FINGERS if f in used)


def _digits(spec: str) -> tuple[str, ...]:
    """'2-5' -> index..little; '1' -> thumb; '' -> ()."""
    if not spec:
        return ()
    if "-" in spec:
        lo, hi = (int(s) for s in spec.split("-"))
        return FINGERS[lo - 1 : hi]
    return (FINGERS[int(spec) - 1],)


_P, _I, _R = "power", "intermediate", "precision"
_GRASP_ROWS: tuple[tuple[str, str, str, str, str, str, bool], ...] = (
    # name, class, opposition, VF2, VF3, thumb (Abd/Add), disputed
    ("large diameter", _P, "palm", "2-5", "", "Abd", False),
    ("small diameter", _P, "palm", "2-5", "", "Abd", False),
    ("medium wrap", _P, "palm", "2-5", "", "Abd", False),
    ("adducted thumb", _P, "palm", "2-5", "1", "Add", False),
    ("light tool", _P, "palm", "2-5", "1", "Add", False),
    ("prismatic 4 finger", _R, "pad", "2-5", "", "Abd", False),
    ("prismatic 3 finger", _R, "pad", "2-4", "", "Abd", False),
    ("prismatic 2 finger", _R, "pad", "2-3", "", "Abd", False),
    ("palmar pinch", _R, "pad", "2", "", "Abd", False),
    ("power disk", _P, "palm", "2-5", "", "Abd", False),
    ("power sphere", _P, "palm", "2-5", "", "Abd", False),
    ("precision disk", _R, "pad", "2-5", "", "Abd", False),
    ("precision sphere", _R, "pad", "2-5", "", "Abd", False),
    ("tripod", _R, "pad", "2-3", "", "Abd", False),
    ("fixed hook", _P, "palm", "2-5", "", "Add", False),
    ("lateral", _I, "side", "2", "", "Add", False),
    ("index finger extension", _P, "palm", "3-5", "2", "Add", False),
    ("extension type", _P, "pad", "2-4", "", "Abd", True),
    ("distal type", _P, "pad", "2-5", "", "Abd", False),
    ("writing tripod", _R, "side", "3", "", "Abd", True),
    ("tripod variation", _I, "side", "3-4", "", "Abd", False),
    ("parallel extension", _R, "pad", "2-5", "", "Add", False),
    ("adduction grip", _I, "side", "2", "", "Abd", False),
    ("tip pinch", _R, "pad", "2", "", "Abd", False),
    ("lateral tripod", _I, "side", "3", "", "Abd", True),
    ("sphere 4 finger", _P, "pad", "2-4", "", "Abd", False),
    ("quadpod", _R, "pad", "2-4", "", "Abd", False),
    ("sphere 3 finger", _P, "pad", "2-3", "", "Abd", False),
    ("stick", _I, "side", "2", "", "Add", False),
    ("palmar", _P, "palm", "2-5", "", "Add", False),
    ("ring", _P, "pad", "2", "", "Abd", False),
    ("ventral", _I, "side", "2", "", "Add", False),
    ("inferior pincer", _R, "pad", "2", "", "Abd", False),
)

GRASPS: tuple[Grasp, ...] = tuple(
    Grasp(
        id=f"g{n}",
        number=n,
        name=name,
        grasp_class=cls,  # type: ignore[arg-type]
        opposition=opp,  # type: ignore[arg-type]
        vf2=_digits(vf2),
        vf3=_digits(vf3),
        thumb="abducted" if thumb == "Abd" else "adducted",
        disputed=disputed,
    )
    for n, (name, cls, opp, vf2, vf3, thumb, disputed) in enumerate(_GRASP_ROWS, start=1)
)
GRASP_IDS: tuple[str, ...] = tuple(g.id for g in GRASPS)

_GRASP_LOOKUP: dict[str, Grasp] = {}
for _g in GRASPS:
    _GRASP_LOOKUP[_g.id] = _g
    _GRASP_LOOKUP[_normalise(_g.name)] = _g


def grasp(key: str | int | Grasp) -> Grasp:
    """Look a grasp type up by id (``"g27"``), number (27) or name (``"quadpod"``).

    Parameters
    ----------
    key : str, int or Grasp
        An id ``"g1"`` … ``"g33"``, a name (case, ``_`` and ``-`` forgiven), a number
        1 … 33 (not an index: ``grasp(1)`` is g1), or a :class:`Grasp` (returned as it is).

    Returns
    -------
    Grasp

    Raises
    ------
    ValueError
        For an unknown key or a number out of range; the message lists the valid ids and
        names.
    """
    if isinstance(key, Grasp):
        return key
    if isinstance(key, int) and not isinstance(key, bool):
        if 1 <= key <= len(GRASPS):
            return GRASPS[key - 1]
        raise ValueError(f"grasp number must be in 1..{len(GRASPS)}, got {key}")
    found = _GRASP_LOOKUP.get(_normalise(key)) if isinstance(key, str) else None
    if found is None:
        valid = ", ".join(f"{g.id} ({g.name})" for g in GRASPS)
        raise ValueError(f"unknown grasp type {key!r}; valid grasp types: {valid}")
    return found
