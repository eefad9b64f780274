"""Reading and validating demonstration logs and pairwise questionnaires.

A log is long format, one row per tracker frame (``shared/DESIGN.md``, "Data formats"):
``trial, subject, object, task, t``, the wrist pose ``wrist_x … wrist_yaw``, per finger
``<f>_x … <f>_yaw`` and ``<f>_force``, the object pose ``object_x … object_yaw``, and
optionally ``grasp`` (g1-g33) and ``region``. Positions in metres in the tracker frame,
angles in radians (intrinsic Z-Y-X: yaw, pitch, roll), forces in newtons.

File-level problems (missing columns, non-numeric values) raise ``ValueError`` at once.
Trial-level problems (NaN in a pose, an unknown task or grasp name, metadata changing
within a trial, …) skip the trial and count it by reason, or raise at the first one with
``strict=True``.
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from graspkb.kb.constants import UNIT_WARNING_EXTENT
from graspkb.kb.files import file_sha256
from graspkb.kb.vocabulary import FINGERS, PRIMITIVE_IDS, check_region, check_task, grasp, primitive

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = [
    "ID_COLUMNS",
    "POSE_COLUMNS",
    "FORCE_COLUMNS",
    "REQUIRED_COLUMNS",
    "LOG_SUFFIXES",
    "DemoLog",
    "read_log",
    "read_questionnaire",
    "pose_columns",
]

logger = logging.getLogger(__name__)

_PARQUET_SUFFIXES, _CSV_SUFFIXES = (".parquet", ".pq"), (".csv", ".txt")
LOG_SUFFIXES = _PARQUET_SUFFIXES + _CSV_SUFFIXES  # what read_log reads

ID_COLUMNS: tuple[str, ...] = ("trial", "subject", "object", "task", "t")
_POSE_SUFFIXES = ("x", "y", "z", "roll", "pitch", "yaw")


def pose_columns(prefix: str) -> list[str]:
    """The six pose columns of ``prefix`` (``wrist``, a finger, ``object``).

    Parameters
    ----------
    prefix : str
        ``"wrist"``, a finger of :data:`kb.vocabulary.FINGERS` or ``"object"``; not checked.

    Returns
    -------
    list of str
        ``<prefix>_x, _y, _z`` (metres, tracker frame) then ``_roll, _pitch, _yaw``
        (radians, intrinsic Z-Y-X), in that order.
    """
    return [f"{prefix}_{s}" for s in _POSE_SUFFIXES]


POSE_COLUMNS: tuple[str, ...] = tuple(
    c for prefix in ("wrist", *FINGERS, "object") for c in pose_columns(prefix))
FORCE_COLUMNS: tuple[str, ...] = tuple(f"{f}_force" for f in FINGERS)
REQUIRED_COLUMNS: tuple[str, ...] = (*ID_COLUMNS, *POSE_COLUMNS, *FORCE_COLUMNS)
_NUMERIC = ("t", *POSE_COLUMNS, *FORCE_COLUMNS)


@dataclass(frozen=True)
class DemoLog:
    """A validated demonstration log.

    Attributes
    ----------
    path : Path
        The file read.
    sha256 : str
        Hex digest of the file bytes (provenance, duplicate refusal).
    frames : DataFrame
        Rows of the valid trials, sorted by ``trial`` then ``t``; ``task`` canonical,
        ``grasp`` a g-id or missing, ``region`` canonical or missing.
    rows, trials : int
        Rows and trials in the file.
    skipped : dict of str to int
        Trials skipped, by reason.
    skipped_trials : tuple of (trial, reason)
        Each skipped trial's id with the first reason it failed, in the order found.
    """

    path: Path
    sha256: str
    frames: pd.DataFrame
    rows: int
    trials: int
    skipped: dict[str, int] = field(default_factory=dict)
    skipped_trials: tuple[tuple[object, str], ...] = ()


def _read_table(path: Path) -> pd.DataFrame:
    """The raw table of a ``.csv``/``.txt`` or ``.parquet``/``.pq`` log, or a one-line error."""
    import pandas as pd

    if not path.is_file():
        raise FileNotFoundError(f"log {path} not found")
    suffix = path.suffix.lower()
    try:
        if suffix in _PARQUET_SUFFIXES:
            return pd.read_parquet(path)
        if suffix in _CSV_SUFFIXES:
            return pd.read_csv(path)
    except (ValueError, OSError) as exc:
        raise ValueError(f"cannot read log {path}: {str(exc).splitlines()[0]}") from None
    raise ValueError(f"log {path} must be .csv or .parquet, got {suffix or 'no suffix'!r}")


def _sorted_by_trial_and_time(frame: pd.DataFrame) -> bool:
    """Whether rows are already grouped by trial (ascending) with time ascending inside."""
    trial = frame["trial"]
    if not trial.is_monotonic_increasing:
        return False
    codes = trial.to_numpy()
    t = frame["t"].to_numpy(dtype=np.float64)
    same = codes[1:] == codes[:-1]
    return bool(np.all(t[1:][same] >= t[:-1][same]))


def _bad_trials(frame: pd.DataFrame, mask: np.ndarray) -> set:
    """The trial ids of the rows ``mask`` selects."""
    return set(frame.loc[mask, "trial"].unique().tolist()) if mask.any() else set()


def _canonical_names(values: pd.Series, check) -> tuple[pd.Series, np.ndarray]:
    """Map names through ``check``; return the mapped series and a bad-value mask."""
    import pandas as pd

    codes, uniques = pd.factorize(values)  # check each distinct name once
    canonical = []
    for v in uniques:
        try:
            canonical.append(check(v))
        except ValueError:
            canonical.append(None)
    lookup = np.array([*canonical, None], dtype=object)  # code -1 (missing) -> None
    mapped = lookup[codes]
    bad = (codes >= 0) & pd.isna(mapped)
    return pd.Series(mapped, index=values.index, dtype=object), bad


def read_log(path: str | Path, strict: bool = False) -> DemoLog:
    """Read and validate one demonstration log (CSV or Parquet).

    Parameters
    ----------
    path : str or Path
        A ``.csv`` (or ``.txt``) or ``.parquet`` (or ``.pq``) file in the long format of
        the module notes: positions in metres (tracker frame), angles in radians, forces
        in newtons. A wrist that moves more than :data:`kb.constants.UNIT_WARNING_EXTENT`
        in one trial, or an angle beyond 2π, is logged as a warning (millimetres,
        degrees), not refused.
    strict : bool
        Raise at the first bad trial instead of skipping it.

    Returns
    -------
    DemoLog
        The valid trials, sorted, with the skipped ones counted by reason.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Unreadable file, missing columns (all listed), non-numeric values in a numeric
        column, or (``strict``) the first bad trial.
    """
    import pandas as pd

    path = Path(path)
    frame = _read_table(path)
    missing = [c for c in REQUIRED_COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"log {path} lacks columns {', '.join(missing)} (see DESIGN.md, "
                         "demonstration logs)")
    for column in _NUMERIC:
        series = frame[column]
        if not pd.api.types.is_numeric_dtype(series) or pd.api.types.is_bool_dtype(series):
            converted = pd.to_numeric(series, errors="coerce")
            bad = converted.isna() & series.notna()
            if bad.any():
                example = series[bad].iloc[0]
                raise ValueError(f"log {path}: column {column} must be numeric, got "
                                 f"{example!r} in row {int(np.flatnonzero(bad)[0])}")
            frame[column] = converted
    if frame["trial"].isna().any():
        raise ValueError(f"log {path}: column trial has missing values in rows "
                         f"{np.flatnonzero(frame['trial'].isna())[:5].tolist()}")
    rows = len(frame)
    if not _sorted_by_trial_and_time(frame):
        frame = frame.sort_values(["trial", "t"], kind="stable").reset_index(drop=True)
    trials = int(frame["trial"].nunique())
    reasons: dict[object, str] = {}

    def flag(bad: set, reason: str) -> None:
        for trial in sorted(bad, key=str):
            reasons.setdefault(trial, reason)
            if strict:
                raise ValueError(f"log {path}: trial {trial}: {reason} (run without --strict "
                                 "to skip bad trials)")

    def not_finite(columns) -> np.ndarray:
        bad = np.zeros(rows, dtype=bool)
        for c in columns:  # column by column: no (rows x 52) copy
            bad |= ~np.isfinite(frame[c].to_numpy(dtype=np.float64))
        return bad

    flag(_bad_trials(frame, not_finite(POSE_COLUMNS)), "NaN or infinite value in a pose")
    flag(_bad_trials(frame, not_finite(FORCE_COLUMNS)), "NaN or infinite force")
    flag(_bad_trials(frame, not_finite(["t"])), "missing time t")
    for column in ("subject", "object", "task"):
        flag(_bad_trials(frame, frame[column].isna().to_numpy()), f"missing {column}")
    task, bad = _canonical_names(frame["task"], check_task)
    flag(_bad_trials(frame, bad), "unknown task")
    frame["task"] = task
    if "grasp" in frame.columns:
        labels, bad = _canonical_names(frame["grasp"], lambda g: grasp(g).id)
        flag(_bad_trials(frame, bad), "unknown grasp type")
        frame["grasp"] = labels
    if "region" in frame.columns:
        regions, bad = _canonical_names(frame["region"], check_region)
        flag(_bad_trials(frame, bad), "unknown region")
        frame["region"] = regions
    frame["object"] = frame["object"].astype("string").str.strip()
    # A trial is one demonstration: its subject, object, task (and label) cannot change.
    meta = [c for c in ("subject", "object", "task", "grasp", "region") if c in frame.columns]
    changing = frame.groupby("trial", sort=False)[meta].nunique(dropna=True).max(axis=1) > 1
    flag(set(changing[changing].index.tolist()), "subject, object, task or label changes "
         "within the trial")
    if reasons:
        keep = ~frame["trial"].isin(list(reasons)).to_numpy()
        frame = frame.loc[keep].reset_index(drop=True)
        logger.info("%s: skipped %d of %d trials", path, len(reasons), trials)
    if len(frame):  # units: a wrist that travels metres in one demonstration is in mm
        wrist = frame.groupby("trial", sort=False)[["wrist_x", "wrist_y", "wrist_z"]]
        extent = float((wrist.max() - wrist.min()).to_numpy().max())
        if extent > UNIT_WARNING_EXTENT:
            logger.warning("%s: the wrist moves over %.4g m in one trial, so the log is "
                           "probably in millimetres; graspkb logs are in metres (scale every "
                           "_x, _y, _z column by 0.001)", path, extent)
        angles = [c for c in POSE_COLUMNS if c.endswith(("_roll", "_pitch", "_yaw"))]
        largest = max(float(np.abs(frame[c].to_numpy()).max()) for c in angles)
        if largest > 2.0 * np.pi + 1e-6:
            logger.warning("%s: an angle of %.4g, beyond 2 pi, so the log's roll, pitch and "
                           "yaw are probably in degrees; graspkb logs are in radians (scale "
                           "them by pi / 180)", path, largest)
    return DemoLog(path=path, sha256=file_sha256(path), frames=frame, rows=rows,
                   trials=trials, skipped=dict(Counter(reasons.values())),
                   skipped_trials=tuple(reasons.items()))


def read_questionnaire(path: str | Path, strict: bool = False) -> tuple[pd.DataFrame, int]:
    """Read a pairwise questionnaire ``subject, primitive_a, primitive_b, choice``.

    Parameters
    ----------
    path : str or Path
        A CSV file with those four columns (others are kept); primitives by id or name
        (:func:`kb.vocabulary.primitive`).
    strict : bool
        Raise at the first bad row instead of skipping it (skipped rows are logged as one
        warning naming their lines).

    Returns
    -------
    answers : DataFrame
        Valid rows with canonical primitive ids and a column ``other`` (the primitive not
        chosen).
    skipped : int
        Rows skipped (an unknown primitive, the same primitive as a and b, or a choice
        that is neither a nor b).

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        ``path`` is a folder, the file cannot be read as CSV, columns are missing, or
        (``strict``) the first bad row.
    """
    import pandas as pd

    path = Path(path)
    if path.is_dir():
        raise ValueError(f"questionnaire {path} is a directory; give its CSV file")
    if not path.is_file():
        raise FileNotFoundError(f"questionnaire {path} not found")
    try:
        frame = pd.read_csv(path, dtype=str)
    except (ValueError, OSError) as exc:
        raise ValueError(f"cannot read questionnaire {path}: {exc}") from None
    required = ("subject", "primitive_a", "primitive_b", "choice")
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise ValueError(f"questionnaire {path} lacks columns {', '.join(missing)}")
    # Each bad row's reason (the first one wins), "" for a good row.
    reason = np.full(len(frame), "", dtype=object)
    for column in required[1:]:
        mapped, unknown = _canonical_names(frame[column], lambda q: primitive(q).id)
        frame[column] = mapped
        unknown |= frame[column].isna().to_numpy()
        reason[(reason == "") & unknown] = (f"{column} is not one of the primitives "
                                            f"({', '.join(PRIMITIVE_IDS)})")
    # A primitive against itself is no preference: it would count on the diagonal of the
    # pair table (Eq. 21), which compares two different primitives.
    same = (frame["primitive_a"] == frame["primitive_b"]).to_numpy()
    reason[(reason == "") & same] = "primitive_a and primitive_b are the same primitive"
    chosen_a = (frame["choice"] == frame["primitive_a"]).to_numpy()
    chosen_b = (frame["choice"] == frame["primitive_b"]).to_numpy()
    reason[(reason == "") & ~(chosen_a | chosen_b)] = "choice must be primitive_a or primitive_b"
    bad = reason != ""
    if bad.any():
        rows = np.flatnonzero(bad) + 2  # file lines: the header is line 1
        if strict:
            raise ValueError(f"questionnaire {path}: row {rows[0]}: {reason[bad][0]} (run "
                             "without --strict to skip bad rows)")
        logger.warning("questionnaire %s: skipped %d row(s) (line %s%s): each needs two "
                       "different valid primitives and a choice of one of them; --strict "
                       "stops at the first", path, len(rows), ", ".join(map(str, rows[:5])),
                       ", …" if len(rows) > 5 else "")
    frame = frame.loc[~bad].copy()
    frame["other"] = np.where(frame["choice"] == frame["primitive_a"], frame["primitive_b"],
                              frame["primitive_a"])
    return frame.reset_index(drop=True), int(bad.sum())
