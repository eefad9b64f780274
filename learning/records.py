"""Learning the knowledge-base tables from recorded human grasps (one grasp per row).

Public human grasping data come in a simpler form than the core paper's fingertip logs:
"this object (size, shape, mass), this task, this grasp type" (the Yale Human Grasping
Dataset, Bullock, Feix & Dollar, IJRR 2015, and the data sets revised from it).
:func:`read_records` reads such a file (this module: the two layouts, their validation
and the rules below); :func:`graspkb.learning.from_records.learn_records` counts it into the
same tables as a demonstration log (:func:`learning.pipeline.learn`), in one transaction,
with provenance of kind ``records``.

Two layouts (``format``):

``graspkb``
    ``object, dim_a, dim_b, dim_c`` (metres, longest first), ``grasp`` (Feix number 1-33,
    ``g1``-``g33`` or the name of ``shared/TAXONOMY.md``); optional ``task`` (one of
    :data:`kb.vocabulary.TASKS`, ``other`` or empty), ``shape``, ``mass`` (kg),
    ``grasped_dimension`` (``a``, ``b/c``, …) and ``subject``.
``yale``
    The Yale layout as published: ``Object, A, B, C`` in cm, ``Mass`` in g, ``Type``
    (cylinder, short prism, …) and ``Shape`` (prolate, oblate, equant, bladed), ``Grasp``
    by its Yale/Feix name ("thumb-2 finger" is Feix's prismatic 2 finger, …; ``platform``
    and ``no grasp`` are skipped with a count), ``Task`` (free text) and ``Task_group`` (a
    verb group), ``GraspedDimension``; every other column is ignored.

What each record adds (the loose readings, each also in the README):

* **grasp type given primitive** (Section 4.5): every record, under its primitive. The
  primitive is named by the rules that name a fitted superquadric
  (:func:`decomposition.primitives.classify_primitive`): the stated shape gives the
  prototype exponents (a primitive id or name gives its own, ``cylinder``, ``sphere``, …;
  the shape classes ``disk`` the cylinder's, ``cubic`` and the prisms the box's), the
  dimensions as scales split box / cuboid / cube and ellipsoid / sphere (a stated primitive
  they rename is counted as ``renamed``). A record without a shape, or with a Yale
  ``Type`` that is no shape class (``irregular``), is read as its bounding box (the box's
  exponents), the one solid its three dimensions define.
* **grasp type given task** (Eq. 27): records whose task is one of the three.
* **graspable part** (Eqs. 27-28, Section 4.6): records whose ``grasped_dimension`` names
  one part of the object as the major-axis segmentation would cut it
  (:mod:`decomposition.segmentation`: one part ``whole`` below 5 cm of length, two halves
  from 5 cm, top / middle / bottom slabs from 7 cm). The grasped dimension is the one the
  hand spans (thumb against fingers). An object shorter than 5 cm is one part: ``whole``.
  A grasp spanning only b and/or c closes around the major axis; a record does not say
  where along it, and the middle slab, half the length (each end slab is a quarter), is the
  most probable part for a position unknown along the length: ``middle``. A grasp spanning
  the length (a, a/b, …) holds no one slab, and one across b or c of a two-halves object
  could be either half: neither counts a part (the summary says how many). Such records add
  the region chosen (task × object × region), the primitive chosen per task, and one
  observation of the object's components, each part with the record's primitive (a record
  gives one shape for the whole object). As for a demonstration, an object named by a
  primitive id teaches grasp types only.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from graspkb.kb import constants as C
from graspkb.kb.files import file_sha256
from graspkb.kb.vocabulary import PRIMITIVE_IDS, TASKS, grasp, primitive

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd


__all__ = [
    "RECORD_FORMATS",
    "Records",
    "grasp_from_name",
    "read_records",
    "task_from_text",
]

RECORD_FORMATS: tuple[str, ...] = ("graspkb", "yale")

# A records file whose median longest dimension exceeds this is in centimetres (or mm):
# the objects people grasp with one hand are centimetres to decimetres long; a broom is
# about 1.4 m, so a single long record is only refused above C.UNIT_WARNING_EXTENT (3 m).
MEDIAN_LENGTH_MAX = 1.0  # m
# One-handed grasps of the recorded kind lift a few kilograms at most; 50 kg is grams.
MASS_MAX = 50.0  # kg

# Yale/Feix grasp names that are not the TAXONOMY.md names (Feix et al. 2016, Fig. 4; the
# Yale data set labels Feix's prismatic grasps 6-8 by the fingers opposing the thumb).
_YALE_GRASP_NAMES = {
    "thumb 4 finger": "g6", "thumb 3 finger": "g7", "thumb 2 finger": "g8",
    "thumb index finger": "g9", "lateral pinch": "g16", "adduction": "g23",
    "sphere 4 finger": "g26", "sphere 3 finger": "g28",
    "medium diameter": "g3",
}
# Rows of a Yale file that are no Feix grasp: skipped, with a count.
_YALE_NON_GRASPS = {"platform": "platform (not a Feix grasp type)",
                    "no grasp": "no grasp"}

# Shape classes (Yale ``Type`` words and plain words) -> the primitive whose prototype
# exponents they give; the dimensions then split box/cuboid/cube and ellipsoid/sphere.
_SHAPE_CLASSES = {
    "cylindrical": "cylinder", "disk": "cylinder", "disc": "cylinder",
    "spherical": "sphere", "spheroid": "ellipsoid",
    "cubic": "cube", "prism": "box", "short prism": "box", "long prism": "box",
    "rectangular prism": "box",
}  # a primitive's own id or name (cylinder, sphere, cube, box, ...) gives its exponents
_NO_VALUE = {"", "na", "n/a", "nan", "none", "-"}

# The core paper's tasks are all "pick up and X": X decides (pour, place); pick alone lifts.
_TASK_WORDS = (
    ("pick_pour", re.compile(r"\bpour")),
    ("pick_place", re.compile(r"\b(plac|put\b|putting\b|set down|sets down|setting down)")),
    ("pick_lift", re.compile(r"\b(pick|lift|raise|raising)")),
)

_GENERIC = {"object": "object", "dim_a": "dim_a", "dim_b": "dim_b", "dim_c": "dim_c",
            "grasp": "grasp", "task": "task", "shape": "shape", "mass": "mass",
            "grasped_dimension": "grasped_dimension", "subject": "subject"}
_YALE = {"object": "object", "a": "dim_a", "b": "dim_b", "c": "dim_c", "grasp": "grasp",
         "task": "task", "task_group": "task_group", "type": "shape", "mass": "mass",
         "graspeddimension": "grasped_dimension", "subject": "subject",
         "shape": "zingg_shape"}
_REQUIRED = ("object", "dim_a", "dim_b", "dim_c", "grasp")


def _norm(text: object) -> str:
    """Lower case, ``_`` and ``-`` as spaces, runs of blanks as one: the lookup key."""
    return " ".join(str(text).strip().lower().replace("_", " ").replace("-", " ").split())


def grasp_from_name(value: object, yale: bool = False) -> str:
    """The grasp id (``"g8"``) of a Feix number (8 or ``"8"``), id or TAXONOMY.md name; with
    ``yale`` also the Yale names (``"thumb-2 finger"``).

    Parameters
    ----------
    value : object
        A cell of the ``grasp`` column: a number (``8``, ``"8"``, ``"8.0"``), an id
        (``"g8"``) or a name (case, ``_`` and ``-`` forgiven).
    yale : bool
        Also accept the Yale data set's names (``"thumb-2 finger"`` is g8, …).

    Returns
    -------
    str
        The grasp id, ``"g1"`` … ``"g33"``.

    Raises
    ------
    ValueError
        An unknown name or a number outside 1..33.
    """
    text = str(value).strip()
    if re.fullmatch(r"\d+(\.0*)?", text):
        return grasp(int(float(text))).id
    if yale and _norm(text) in _YALE_GRASP_NAMES:
        return _YALE_GRASP_NAMES[_norm(text)]
    try:
        return grasp(text).id
    except ValueError:
        extra = " or a Yale name such as 'thumb-2 finger'" if yale else ""
        raise ValueError(f"unknown grasp type {text!r}; give a Feix number 1-33, g1-g33, "
                         f"a name of shared/TAXONOMY.md (e.g. 'medium wrap'){extra}") from None


def task_from_text(task: object, group: object = "") -> str | None:
    """One of :data:`~kb.vocabulary.TASKS` for a free-text task and its verb group, or None.

    The verb group is read first, then the task. Pouring wins over placing, placing over
    picking up or lifting ("pick up and pour" is ``pick_pour``): the core paper's tasks all
    pick up, what follows decides.

    Parameters
    ----------
    task : object
        The free-text task (Yale ``Task``: "pour water from the jug", …).
    group : object
        Its verb group (Yale ``Task_group``); empty when not given.

    Returns
    -------
    str or None
        ``"pick_pour"``, ``"pick_place"`` or ``"pick_lift"``; None when neither text says
        pour, place/put/set down, or pick/lift/raise (or both are empty).
    """
    for text in (group, task):
        words = _norm(text)
        if words in _NO_VALUE:
            continue
        for task_id, pattern in _TASK_WORDS:
            if pattern.search(words):
                return task_id
    return None


@dataclass(frozen=True)
class Records:
    """One records file, read and validated.

    Attributes
    ----------
    path : Path
        The file read.
    sha256 : str
        Hex digest of the file bytes (provenance, duplicate refusal).
    format : str
        Its layout, one of :data:`RECORD_FORMATS`.
    rows : int
        Data rows in the file.
    frame : DataFrame
        One row per record used: ``line`` (of the file), ``object``, ``dim_a, dim_b,
        dim_c`` (m), ``mass`` (kg, NaN when not given), ``subject``, ``grasp`` (id),
        ``task`` (a task id or None), ``primitive``, ``shape_source`` (``shape``,
        ``renamed`` when the dimensions renamed a stated primitive, ``dimensions``),
        ``parts`` (1, 2 or 3: the object's segmentation), ``region`` (or None) and
        ``part_note`` (why no region, else "").
    skipped : dict of str to int
        Rows that are no grasp, by reason.
    other_tasks : int
        Records whose task is none of the three (``other``).
    """

    path: Path
    sha256: str
    format: str
    rows: int
    frame: pd.DataFrame
    skipped: dict[str, int] = field(default_factory=dict)
    other_tasks: int = 0

    def __len__(self) -> int:
        """The number of records used (rows of :attr:`frame`)."""
        return len(self.frame)


def _read_table(path: Path, fmt: str) -> pd.DataFrame:
    """The file's columns renamed to the generic names, checked present, as strings."""
    import pandas as pd

    if path.is_dir():
        raise ValueError(f"records {path} is a folder; give its CSV file")
    if not path.is_file():
        raise FileNotFoundError(f"records file {path} not found")
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False, encoding="utf-8-sig",
                            skipinitialspace=True)
    except pd.errors.EmptyDataError:
        raise ValueError(f"records {path} is empty; it needs a header and one grasp per "
                         "row") from None
    except (ValueError, OSError, UnicodeDecodeError) as exc:
        detail = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
        raise ValueError(f"cannot read records {path} as CSV: {detail}") from None
    names = _YALE if fmt == "yale" else _GENERIC
    key = [_norm(c).replace(" ", "_") for c in frame.columns]
    rename: dict[str, str] = {}
    seen: dict[str, str] = {}
    for original, k in zip(frame.columns, key, strict=True):
        target = names.get(k)
        if target is None:
            continue
        if target in seen:
            raise ValueError(f"records {path} has two columns for {target}: "
                             f"{seen[target]!r} and {original!r}")
        seen[target] = original
        rename[original] = target
    frame = frame.loc[:, list(rename)].rename(columns=rename)
    missing = [c for c in _REQUIRED if c not in frame.columns]
    if missing:
        if fmt == "yale":
            want = ", ".join({"dim_a": "A", "dim_b": "B", "dim_c": "C"}.get(c, c.capitalize())
                             for c in missing)
            raise ValueError(f"records {path} lacks the Yale columns {want}")
        yale_like = {"a", "b", "c"} <= {k.lower() for k in key}
        hint = ("; it looks like the Yale layout: pass --records-format yale" if yale_like
                else "; the columns are object, dim_a, dim_b, dim_c (metres), grasp")
        raise ValueError(f"records {path} lacks columns {', '.join(missing)}{hint}")
    if not len(frame):
        raise ValueError(f"records {path} holds no records (only a header)")
    return frame


class _Where:
    """Names a record by its file and line (the header is line 1; skipped rows keep their
    lines)."""

    def __init__(self, path: Path, line: np.ndarray) -> None:
        self.path, self.line = path, line

    def error(self, k: int, message: str) -> ValueError:
        """A ``ValueError`` naming the file and the line of record ``k``."""
        return ValueError(f"records {self.path}: line {int(self.line[k])}: {message}")


def _numbers(where: _Where, frame: pd.DataFrame, column: str, label: str,
             scale: float) -> np.ndarray:
    """A column as floats in SI units; a missing, non-numeric or non-positive value is an
    error naming its line."""
    import pandas as pd

    text = frame[column].str.strip()
    values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=np.float64)
    missing = text.str.lower().isin(_NO_VALUE).to_numpy()
    bad = ~np.isfinite(values) | missing
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        what = "is missing" if missing[k] else f"is not a number ({text.iloc[k]!r})"
        raise where.error(k, f"{label} {what}; every record needs its three dimensions")
    if (values <= 0).any():
        k = int(np.flatnonzero(values <= 0)[0])
        raise where.error(k, f"{label} must be positive, got {text.iloc[k]}")
    return values * scale


def _shape_prototype(word: str) -> tuple[str | None, bool]:
    """The primitive whose exponents a shape word gives, and whether it names a primitive
    itself (then a different name from the dimensions is noted as a renaming)."""
    key = _norm(word)
    if key in _SHAPE_CLASSES:
        return _SHAPE_CLASSES[key], False
    try:
        return primitive(key).id, True
    except ValueError:
        return None, False


def _primitives(where: _Where, frame: pd.DataFrame, dims: np.ndarray, yale: bool,
                ) -> tuple[np.ndarray, np.ndarray]:
    """Each record's primitive and where it came from (``shape``, ``renamed``,
    ``dimensions``); each distinct (shape, dimensions) is named once."""
    from graspkb.decomposition.primitives import classify_primitive

    shapes = (frame["shape"].astype(str).str.strip().to_numpy(dtype=object)
              if "shape" in frame.columns else np.full(len(frame), "", dtype=object))
    prims = np.empty(len(frame), dtype=object)
    source = np.empty(len(frame), dtype=object)
    cache: dict[tuple, tuple[str, str]] = {}
    box_eps = primitive("box").eps
    for k, (word, a, b, c) in enumerate(zip(shapes, dims[:, 0], dims[:, 1], dims[:, 2],
                                            strict=True)):
        key = (word, a, b, c)
        hit = cache.get(key)
        if hit is None:
            given = _norm(word) not in _NO_VALUE
            proto, names_one = _shape_prototype(word) if given else (None, False)
            if proto is None and given and not yale:
                raise where.error(
                    k, f"unknown shape {word!r}; give a primitive ({', '.join(PRIMITIVE_IDS)}"
                       "), a shape class (disk, cubic, prism, short prism, long prism) or "
                       "leave it empty")
            eps = primitive(proto).eps if proto is not None else box_eps
            name, _ = classify_primitive((a / 2, b / 2, c / 2), eps)
            if proto is None:
                src = "dimensions"
            elif names_one and name != proto:
                src = "renamed"
            else:
                src = "shape"
            hit = cache[key] = (name, src)
        prims[k], source[k] = hit
    return prims, source


def _grasped(where: _Where, frame: pd.DataFrame) -> list[frozenset[str] | None]:
    """Each record's grasped dimensions as a set of letters (None when not given)."""
    if "grasped_dimension" not in frame.columns:
        return [None] * len(frame)
    out: list[frozenset[str] | None] = []
    cache: dict[str, frozenset[str] | None] = {}
    for k, text in enumerate(frame["grasped_dimension"].astype(str)):
        if text not in cache:
            key = text.strip().lower()
            if key in _NO_VALUE:
                cache[text] = None
            else:
                letters = [s.strip() for s in re.split(r"[/,;+ ]+", key) if s.strip()]
                if not letters or any(s not in ("a", "b", "c") for s in letters):
                    raise where.error(k, f"grasped dimension {text!r} is not a, b, c or a "
                                         "combination such as b/c")
                cache[text] = frozenset(letters)
        out.append(cache[text])
    return out


def _part_of(length: float, grasped: frozenset[str] | None) -> tuple[int, str | None, str]:
    """``(number of parts, region or None, why no region)`` of one record (module
    docstring, "graspable part")."""
    if length >= C.SEGMENT_THREE_PARTS_MIN_LENGTH:
        parts = 3
    elif length >= C.SEGMENT_TWO_PARTS_MIN_LENGTH:
        parts = 2
    else:
        parts = 1
    if grasped is None:
        return parts, None, "no grasped dimension"
    if parts == 1:
        return parts, "whole", ""
    if "a" in grasped:
        return parts, None, "spans the length a: no one part"
    if parts == 2:
        return parts, None, "across b or c of an object of two halves: either half"
    return parts, "middle", ""


def _grasp_ids(path: Path, raw: pd.DataFrame, yale: bool, strict: bool,
               ) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
    """Each row's grasp id, which rows are grasps, and the others counted by reason; each
    distinct name is looked up once."""
    import pandas as pd

    codes, uniques = pd.factorize(raw["grasp"].astype(str).str.strip())
    where = _Where(path, np.arange(len(raw)) + 2)
    lookup: list[str | None] = []
    skipped: dict[str, int] = {}
    keep = np.ones(len(raw), dtype=bool)
    for j, value in enumerate(uniques):
        first = int(np.argmax(codes == j))
        if yale and _norm(value) in _YALE_NON_GRASPS:
            reason = _YALE_NON_GRASPS[_norm(value)]
            if strict:
                raise where.error(first, f"{reason} (run without --strict to skip such rows)")
            skipped[reason] = int(np.sum(codes == j))
            keep &= codes != j
            lookup.append(None)
        elif _norm(value) in _NO_VALUE:
            raise where.error(first, "the grasp type is missing")
        else:
            try:
                lookup.append(grasp_from_name(value, yale=yale))
            except ValueError as exc:
                raise where.error(first, str(exc)) from None
    return np.array(lookup, dtype=object)[codes], keep, skipped


def _dimensions(where: _Where, frame: pd.DataFrame, objects: np.ndarray,
                yale: bool) -> np.ndarray:
    """(n, 3) dimensions in metres, longest first, checked for their unit."""
    scale, unit = (0.01, "cm") if yale else (1.0, "m")
    dims = np.column_stack([
        _numbers(where, frame, c, f"{c[-1].upper() if yale else c} ({unit})", scale)
        for c in ("dim_a", "dim_b", "dim_c")])
    unsorted = np.flatnonzero((dims[:, 0] < dims[:, 1]) | (dims[:, 1] < dims[:, 2]))
    if unsorted.size:
        k = int(unsorted[0])
        raise where.error(k, f"dimensions {', '.join(f'{d:g}' for d in dims[k] / scale)} "
                             "are not longest first; give a >= b >= c (the grasped dimension "
                             "names them)")
    hint = ("the Yale layout gives centimetres: in millimetres? divide by 10" if yale else
            "dimensions are metres: in centimetres? divide by 100 (a 15 cm pen is 0.15), or "
            "read a file of the Yale layout (cm) with --records-format yale")
    too_long = np.flatnonzero(dims[:, 0] > C.UNIT_WARNING_EXTENT)
    if too_long.size:
        k = int(too_long[0])
        raise where.error(k, f"object {objects[k]!r} is {dims[k, 0]:g} m long; {hint}")
    median = float(np.median(dims[:, 0]))
    if median > MEDIAN_LENGTH_MAX:
        raise ValueError(f"records {where.path}: the median object is {median:g} m long; "
                         f"{hint}")
    return dims


def _masses(where: _Where, frame: pd.DataFrame, objects: np.ndarray,
            yale: bool) -> np.ndarray:
    """Masses in kg (NaN when not given)."""
    import pandas as pd

    mass = np.full(len(frame), np.nan)
    if "mass" not in frame.columns:
        return mass
    text = frame["mass"].astype(str).str.strip()
    given = ~text.str.lower().isin(_NO_VALUE).to_numpy()
    values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=np.float64)
    bad = given & (~np.isfinite(values) | (values <= 0))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise where.error(k, f"mass must be a positive number ({'g' if yale else 'kg'}), "
                             f"got {text.iloc[k]!r}")
    mass[given] = values[given] * (0.001 if yale else 1.0)
    heavy = np.flatnonzero(mass > MASS_MAX)
    if heavy.size:
        k = int(heavy[0])
        raise where.error(k, f"object {objects[k]!r} weighs {mass[k]:g} kg; records give "
                             "kg: in grams? divide by 1000")
    return mass


def _tasks(where: _Where, frame: pd.DataFrame, yale: bool) -> tuple[np.ndarray, int]:
    """Each record's task id (None: none of the three) and how many said another task."""
    import pandas as pd

    n = len(frame)
    empty = pd.Series([""] * n, index=frame.index)
    if yale:
        pairs = pd.MultiIndex.from_arrays([frame["task"].astype(str) if "task" in frame
                                           else empty,
                                           frame["task_group"].astype(str)
                                           if "task_group" in frame else empty])
        codes, uniques = pd.factorize(pairs)
        mapped = np.array([task_from_text(t, g) for t, g in uniques] + [None], dtype=object)
        tasks = mapped[codes]
        return tasks, int(np.sum(pd.isna(tasks)))
    if "task" not in frame.columns:
        return np.full(n, None, dtype=object), 0
    codes, uniques = pd.factorize(frame["task"].astype(str))
    mapped = []
    other = np.zeros(len(uniques), dtype=bool)
    for j, value in enumerate(uniques):
        key = _norm(value)
        if key in _NO_VALUE or key == "other":
            other[j] = key == "other"
            mapped.append(None)
        elif key.replace(" ", "_") in TASKS:
            mapped.append(key.replace(" ", "_"))
        else:
            raise where.error(int(np.argmax(codes == j)),
                              f"unknown task {value!r}; tasks: {', '.join(TASKS)}, other or "
                              "empty (free-text tasks: --records-format yale maps them)")
    return np.array(mapped, dtype=object)[codes], int(np.sum(other[codes]))


def read_records(path: str | Path, format: str = "graspkb", strict: bool = False) -> Records:
    """Read and validate a records file (module docstring for the layouts).

    Parameters
    ----------
    path : str or Path
        CSV file, one grasp per row.
    format : {"graspkb", "yale"}
        The layout: dimensions in metres and masses in kg (``graspkb``), or the Yale
        data set's centimetres and grams (``yale``), converted to metres and kg here.
    strict : bool
        Fail on a row that is no grasp (``platform``, ``no grasp``) instead of skipping it.

    Returns
    -------
    Records
        The records used, dimensions in metres and masses in kg, with their primitive,
        task and part.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        An unknown ``format``, a folder or an unreadable or empty file, no row that is a
        grasp, a missing column, an unknown grasp type, task or shape, a missing, non-positive or
        unsorted dimension, dimensions in centimetres where metres are expected, a mass in
        grams, a bad grasped dimension. The message names the file and line.
    """
    import pandas as pd

    if format not in RECORD_FORMATS:
        raise ValueError(f"unknown records format {format!r}; formats: "
                         f"{', '.join(RECORD_FORMATS)}")
    path = Path(path)
    yale = format == "yale"
    raw = _read_table(path, format).reset_index(drop=True)
    # grasp types first: rows that are no grasp leave before any other check
    grasp_ids, keep, skipped = _grasp_ids(path, raw, yale, strict)
    if not keep.any():
        raise ValueError(f"records {path}: none of its {len(raw)} rows is a grasp "
                         f"({', '.join(skipped)})")
    frame = raw.loc[keep].reset_index(drop=True)
    where = _Where(path, (np.arange(len(raw)) + 2)[keep])
    objects = frame["object"].astype(str).str.strip().to_numpy(dtype=object)
    empty = np.flatnonzero(objects == "")
    if empty.size:
        raise where.error(int(empty[0]), "the object name is missing")
    dims = _dimensions(where, frame, objects, yale)
    mass = _masses(where, frame, objects, yale)
    tasks, other = _tasks(where, frame, yale)
    prims, source = _primitives(where, frame, dims, yale)
    grasped = _grasped(where, frame)
    parts = np.empty(len(frame), dtype=np.int64)
    region = np.full(len(frame), None, dtype=object)
    note = np.full(len(frame), "", dtype=object)
    cache: dict[tuple, tuple[int, str | None, str]] = {}
    for k, key in enumerate(zip(dims[:, 0], grasped, strict=True)):
        if key not in cache:
            cache[key] = _part_of(*key)
        parts[k], region[k], note[k] = cache[key]
    # as in learning.pipeline: an object named by a primitive id (the shape study) offers
    # no choice of part and is no everyday object; it teaches grasp types only
    study = np.isin(objects.astype(str), PRIMITIVE_IDS) & pd.notna(region)
    region[study] = None
    note[study] = "object named by a primitive (a shape study): grasp types only"
    subject = (frame["subject"].astype(str).str.strip().to_numpy(dtype=object)
               if "subject" in frame.columns else np.full(len(frame), "", dtype=object))
    out = pd.DataFrame({
        "line": where.line, "object": objects, "dim_a": dims[:, 0], "dim_b": dims[:, 1],
        "dim_c": dims[:, 2], "mass": mass, "subject": subject, "grasp": grasp_ids[keep],
        "task": tasks, "primitive": prims, "shape_source": source, "parts": parts,
        "region": region, "part_note": note})
    return Records(path=path, sha256=file_sha256(path), format=format, rows=len(raw),
                   frame=out, skipped=skipped, other_tasks=other)
