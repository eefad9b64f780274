"""The knowledge base: one SQLite file of counts, learned thresholds and provenance.

Everything learned is stored as **counts** (or sums, for the grasp-feature moments) so that
learning more logs adds up exactly and smoothing stays exact; probabilities are derived on
read by :mod:`kb.inference`. The schema (version :data:`SCHEMA_VERSION`):

``schema_version``            one row, the schema version of the file
``meta``                      key/value text (feature names of the grasp classifier, …)
``pair_counts``               questionnaire (Eqs. 21-22, Fig. 13): ``primitive`` chosen over
                              ``other``, ``count``; all 13 × 13 present
``region_counts``             region chosen per ``task, object, region`` (Eq. 27, Fig. 16)
``task_primitive_counts``     primitive of the region chosen per ``task, primitive``
                              (the fallback for unknown objects, Section 4.4.1); all present
``grasp_primitive_counts``    grasp type per primitive (Section 4.5, Figs. 18-19); all
                              13 × 33 present
``grasp_task_counts``         grasp type per task, ``P(G | T)`` (Eq. 27); all present
``component_counts``          primitive per object component ``object, region, primitive``
                              (Section 4.6, Fig. 20); every region × primitive of a known
                              object present
``rank_pool``                 grasp outcomes ``primitive, grasp, approach, task, hand`` ->
                              ``successes, failures`` (core Section 5.2.1); task ``''`` = any;
                              a version-1 file (no ``hand``: every outcome the right hand's)
                              reads as the right hand's and is rebuilt with it in its first
                              write transaction (committed or rolled back with that write)
``rank_pool_trials``          one row per executed grasp with its context features
                              (:data:`kb.constants.RANK_POOL_FEATURES`), its ``object`` (``''``
                              when unknown), ``source`` (``practice`` or ``feedback``),
                              ``hand`` and ``success``: the rank pool's kernel-weighted
                              outcomes (:func:`kb.rank_pool.kernel_outcomes`); files made
                              before it existed gain it in their first write and read as empty,
                              files made before ``hand`` gain it (``right``) likewise and
                              read as the right hand's
``grasp_feature_counts``      per grasp type ``n`` labelled stable grasps and ``dv_sum`` of
                              their Eq. 25 ``D_v``; view ``psi_thresholds`` = ``dv_sum / n``
                              (the ψ of Eq. 26)
``grasp_feature_sums``        the stronger classifier's sufficient statistics: per grasp
``grasp_feature_products``    type ``sum x`` and ``sum x x^T`` of its feature vector, so the
                              per-class Gaussian (means, covariances) is exact across learns
``provenance``                every log / questionnaire / result learned: kind, file,
                              SHA-256, rows, trials, trials used, UTC time, ``recount``
                              (0, then 1, 2, … for each forced re-count); unique per
                              ``kind, sha256, recount`` (version 3)
``inference_results``         precomputed posteriors over the fixed vocabulary (Section
                              4.7): ``query, evidence, state, probability``; rebuilt on learn

Writes happen in one transaction (``BEGIN IMMEDIATE`` … ``COMMIT``, ``ROLLBACK`` on any
error), so a failed learn leaves the file byte-identical; the first write of a session runs
``PRAGMA quick_check`` and refuses a damaged file. The bundled default knowledge base, and a
file the user may not write, open read-only (``mode=ro``). SQLite errors a user can cause (a
locked, read-only or damaged file) are raised as one-line :class:`KnowledgeBaseError`.

**Counted exactly once.** :meth:`KnowledgeBase.add_provenance` looks the file's ``(kind,
sha256)`` up and inserts its row inside the caller's write transaction; ``BEGIN IMMEDIATE``
takes the write lock first, so two processes feeding the same file are serialised and the
second finds the first's row and rolls its whole write back (:class:`AlreadyCountedError`).
A UNIQUE index on ``provenance (kind, sha256, recount)`` backs that up in the file itself.
Writers queue for the lock up to ``_WRITER_TURNS`` busy timeouts (60 s), so concurrent
writers on different files all commit rather than time out under load.
A forced re-count (``--force``) is a row of its own with the next ``recount`` number (0 =
the first count, 1, 2, … each forced one), so the provenance says how often a file was
counted. A file from before version 3 gains the column and the index in its first write
transaction; rows it already holds twice (counted twice by the old race, or forced) are
kept and numbered as re-counts in ``id`` order: their counts are in the tables and cannot
be told apart any more, so deleting rows would only hide a double count (a warning names
how many).

**States of a file.** (a) A crash inside a commit leaves a *hot* rollback journal
(``KB.sqlite-journal``) beside the file. A read-write connection rolls it back when it first
reads; a read-only one (``mode=ro``) cannot and SQLite refuses it
(``SQLITE_READONLY_ROLLBACK``). Read-only opens therefore recover it themselves, and only
then (the healthy path costs nothing): when the user may write the file and its folder, a
short read-write connection rolls the journal back (what the next writer would do anyway:
it restores the last committed state and loses nothing committed); when they may not (the
bundled KB inside an installed package, a read-only mount), the file and its journal are
copied to a temporary folder, rolled back there and read from memory, leaving the original
untouched. WAL mode was weighed and not taken: a WAL reader needs to create ``-shm`` and
``-wal`` files beside the database, which the read-only folder of the bundled KB forbids,
and ``immutable=1`` would read the half-written pages of the interrupted commit. (b) A new
knowledge base is learned under a temporary name in its folder and linked into place only
when complete (:func:`learning.learn`), so a killed learn leaves no file. (c) Inference on
a file without any learned count (:attr:`KnowledgeBase.derived`) raises a one-line
:class:`KnowledgeBaseError` saying to run ``graspkb learn``, instead of flat posteriors.
Values read for inference are checked for type (a count column holding text or NULL names
its table and the file) while the arrays are built, at no extra query.

**``--kb default``.** :func:`resolve_kb_path` gives every command's ``--kb`` one meaning:
``default`` (or no path) is the bundled knowledge base, opened read-only; a command that
writes (``KnowledgeBase.open(..., write=True)``, ``create=True``) is refused with one line.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import logging
import os
import sqlite3
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import constants
from . import inference as inf
from .paths import default_kb_path
from .vocabulary import (
    GRASP_IDS,
    PRIMITIVE_IDS,
    REGIONS,
    TASKS,
    check_approach,
    check_hand,
    check_region,
    check_task,
    grasp,
    primitive,
)

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["KnowledgeBase", "KnowledgeBaseError", "AlreadyCountedError", "SCHEMA_VERSION",
           "COUNT_TABLES", "trial_arrays", "default_kb_path", "resolve_kb_path",
           "check_success", "check_trial_features"]

logger = logging.getLogger(__name__)

# 2: the counted rank pool is kept per hand; 3: provenance has ``recount`` and is unique
# per (kind, sha256, recount)
SCHEMA_VERSION = 3
_OLDEST_READABLE = 1  # 1: without it, read as the right hand's, upgraded with the first write
_PRIMITIVE_SET = frozenset(PRIMITIVE_IDS)
_REGION_SET = frozenset(REGIONS)
_SQLITE_MAGIC = b"SQLite format 3\x00"
_NUMBERS_OK = object()  # KnowledgeBase._numbers: no value that is not a number
_SQLITE_READONLY_ROLLBACK = 776
# A writer waits for the write lock up to this many busy timeouts (KB_BUSY_TIMEOUT each):
# writers queue for the one lock, each holding it for one short transaction.
_WRITER_TURNS = 12  # sqlite3.SQLITE_READONLY_ROLLBACK (Python >= 3.11)


class KnowledgeBaseError(ValueError):
    """A knowledge-base file that cannot be used (not SQLite, newer schema, locked, …)."""


class _HotJournal(Exception):
    """A read-only open met a hot journal (recovered by ``KnowledgeBase._recover``)."""


class AlreadyCountedError(KnowledgeBaseError):
    """The file was already counted into this knowledge base (and no re-count was asked)."""


def _is_damage(exc: sqlite3.Error) -> bool:
    """An SQLite error saying the file's content is damaged (SQLITE_CORRUPT, SQLITE_NOTADB):
    plain ``DatabaseError``, not its subclasses (a constraint, a bad statement, …)."""
    msg = str(exc)
    return (type(exc) is sqlite3.DatabaseError or "malformed" in msg
            or "file is not a database" in msg)


def _may_write(path: Path) -> bool:
    """Whether the user may write ``path`` and its folder (SQLite writes its journal beside
    the file); False on a read-only mount, even for root."""
    return os.access(path, os.W_OK) and os.access(path.absolute().parent, os.W_OK)


@dataclass(frozen=True)
class _CountTable:
    keys: tuple[str, ...]
    values: tuple[str, ...]
    integer: bool = True  # values are non-negative counts (else real sums)


# Additive tables: `add_counts` adds the value columns of rows with equal keys.
COUNT_TABLES: dict[str, _CountTable] = {
    "pair_counts": _CountTable(("primitive", "other"), ("count",)),
    "region_counts": _CountTable(("task", "object", "region"), ("count",)),
    "task_primitive_counts": _CountTable(("task", "primitive"), ("count",)),
    "grasp_primitive_counts": _CountTable(("primitive", "grasp"), ("count",)),
    "grasp_task_counts": _CountTable(("task", "grasp"), ("count",)),
    "component_counts": _CountTable(("object", "region", "primitive"), ("count",)),
    "rank_pool": _CountTable(("primitive", "grasp", "approach", "task", "hand"),
                             ("successes", "failures")),
    "grasp_feature_counts": _CountTable(("grasp",), ("n", "dv_sum"), integer=False),
    "grasp_feature_sums": _CountTable(("grasp", "feature"), ("value",), integer=False),
    "grasp_feature_products": _CountTable(("grasp", "i", "j"), ("value",), integer=False),
}

_KEY_TYPES = {"feature": "INTEGER", "i": "INTEGER", "j": "INTEGER"}


def _count_table_sql(name: str, spec: _CountTable) -> str:
    cols = [f"{k} {_KEY_TYPES.get(k, 'TEXT')} NOT NULL" for k in spec.keys]
    vtype = "INTEGER" if spec.integer else "REAL"
    cols += [f"{v} {vtype} NOT NULL DEFAULT 0" for v in spec.values]
    return f"CREATE TABLE {name} ({', '.join(cols)}, PRIMARY KEY ({', '.join(spec.keys)}))"


def _schema_sql() -> str:
    parts = [
        "CREATE TABLE schema_version (version INTEGER NOT NULL);",
        "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);",
    ]
    for name, spec in COUNT_TABLES.items():
        parts.append(_count_table_sql(name, spec) + ";")
    parts += [
        "CREATE VIEW psi_thresholds AS SELECT grasp, dv_sum / n AS psi, n "
        "FROM grasp_feature_counts WHERE n > 0;",
        "CREATE TABLE provenance (id INTEGER PRIMARY KEY AUTOINCREMENT, kind TEXT NOT NULL, "
        "file TEXT NOT NULL, sha256 TEXT NOT NULL, rows INTEGER NOT NULL, "
        "trials INTEGER NOT NULL, trials_used INTEGER NOT NULL, learned_at TEXT NOT NULL, "
        "recount INTEGER NOT NULL DEFAULT 0);",
        _PROVENANCE_ONCE_SQL + ";",
        "CREATE TABLE inference_results (query TEXT NOT NULL, evidence TEXT NOT NULL, "
        "state TEXT NOT NULL, probability REAL NOT NULL, "
        "PRIMARY KEY (query, evidence, state));",
        _TRIALS_SQL + ";",
    ]
    return "\n".join(parts).rstrip(";")


# what makes every count exactly-once (see the module docstring)
_PROVENANCE_ONCE_SQL = ("CREATE UNIQUE INDEX provenance_once ON provenance "
                        "(kind, sha256, recount)")

_TRIAL_KEYS = ("object", "source", "primitive", "grasp", "approach", "task", "hand")
# the text columns of the array form of the trials (trial_arrays)
_TRIAL_TEXT = ("grasp", "approach", "primitive", "task", "object", "source", "hand")


# Context features that are lengths or distances (>= 0); ``height``, the part centre's
# height above the table, may be slightly negative in a cloud reaching below the table.
_NONNEGATIVE_FEATURES = frozenset({"width", "part_height", "length", "lever"})


def check_trial_features(features: Mapping[str, Any], what: str = "trial") -> list[float]:
    """The :data:`kb.constants.RANK_POOL_FEATURES` of a trial as floats (metres), in that
    order; ``ValueError`` naming ``what`` for a missing, non-numeric or non-finite one, or a
    negative length."""
    missing = [f for f in constants.RANK_POOL_FEATURES if features.get(f) is None]
    if missing:
        raise ValueError(f"{what}: features lack {', '.join(missing)}; a rank-pool trial "
                         f"needs {', '.join(constants.RANK_POOL_FEATURES)} (metres)")
    out = []
    for f in constants.RANK_POOL_FEATURES:
        v = features[f]
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.number)):
            raise ValueError(f"{what}: feature {f} must be a number (metres), got {v!r}")
        v = float(v)
        if not np.isfinite(v) or (f in _NONNEGATIVE_FEATURES and v < 0.0):
            kind = "a finite length >= 0" if f in _NONNEGATIVE_FEATURES else "finite"
            raise ValueError(f"{what}: feature {f} must be {kind} (metres), got {v}")
        out.append(v)
    return out


def check_success(value: Any, what: str = "trial") -> bool:
    """An outcome as a bool: ``true``/``false`` (or 1/0), else ``ValueError`` naming
    ``what`` (a string ``"false"`` is no outcome: ``bool("false")`` is True)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise ValueError(f"{what}: success must be true or false, got {value!r}")


def trial_arrays(trials: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """Rank-pool trials (dicts with the ``rank_pool_trials`` columns) as arrays:
    ``grasp, approach, primitive, task, object, source, hand`` (n,) str (None as ``""``,
    a missing hand as ``"right"``, the only hand before trials recorded it),
    ``features`` (n, d) in the order of :data:`kb.constants.RANK_POOL_FEATURES`,
    ``success`` (n,) bool."""
    out = {c: np.array([t.get(c) or ("right" if c == "hand" else "") for t in trials],
                       dtype=object).astype(str)
           for c in _TRIAL_TEXT}
    out["features"] = np.array([[t[f] for f in constants.RANK_POOL_FEATURES] for t in trials],
                               dtype=np.float64).reshape(len(trials),
                                                         len(constants.RANK_POOL_FEATURES))
    out["success"] = np.array([bool(t["success"]) for t in trials], dtype=bool)
    return out
_TRIALS_SQL = (
    "CREATE TABLE rank_pool_trials (id INTEGER PRIMARY KEY AUTOINCREMENT, "
    + ", ".join(f"{k} TEXT NOT NULL" for k in _TRIAL_KEYS) + ", "
    + ", ".join(f"{f} REAL NOT NULL" for f in constants.RANK_POOL_FEATURES)
    + ", success INTEGER NOT NULL)")


def _canonical(column: str) -> Callable[[Any], str] | None:
    """Validator/normaliser for a key column holding vocabulary names."""
    if column in ("primitive", "other"):
        return lambda v: primitive(v).id
    if column == "grasp":
        return lambda v: grasp(v).id
    if column == "task":
        return check_task
    if column == "region":
        return check_region
    if column == "approach":
        return check_approach
    if column == "hand":
        return check_hand
    return None


def resolve_kb_path(path: str | Path | None, *, write: bool = False) -> tuple[Path, bool]:
    """The file a ``--kb`` value names, and whether it is the bundled default.

    ``None`` and ``"default"`` are the bundled knowledge base (a file of yours called
    ``default`` is ``./default``). ``write``: the caller will write it, and the bundled one
    is refused (it ships inside the package and is never written).

    Raises
    ------
    KnowledgeBaseError
        ``write`` and the bundled default.
    FileNotFoundError
        The bundled default is missing.
    """
    if path is not None and str(path) != "default":
        return Path(path), False
    bundled = default_kb_path()
    if write:
        raise KnowledgeBaseError(
            f"--kb default is the bundled knowledge base ({bundled}), read-only: graspkb "
            f"never writes it; copy it to a file of yours (cp {bundled} my_kb.sqlite) and "
            "pass --kb my_kb.sqlite")
    if not bundled.is_file():
        raise FileNotFoundError(
            f"the bundled default knowledge base {bundled} is missing; build it with "
            "`graspkb datasets build-default-kb` or pass --kb KB.sqlite")
    return bundled, True


def _journal(path: Path) -> Path:
    return path.with_name(path.name + "-journal")


def _hot_journal_error(exc: sqlite3.Error) -> bool:
    """A read-only connection that met a hot journal it may not roll back."""
    return (getattr(exc, "sqlite_errorcode", None) == _SQLITE_READONLY_ROLLBACK
            or "attempt to write a readonly database" in str(exc))


def _rolled_back_copy(path: Path) -> sqlite3.Connection:
    """An in-memory copy of ``path`` with its hot journal rolled back, for a file the user
    may not write: the file and journal are copied to a temporary folder, a read-write
    connection there rolls the journal back, and the result is copied into memory."""
    import shutil
    import tempfile

    with tempfile.TemporaryDirectory(prefix="graspkb-kb-") as tmp:
        copy = Path(tmp) / path.name
        shutil.copyfile(path, copy)
        shutil.copyfile(_journal(path), _journal(copy))
        disk = sqlite3.connect(copy, isolation_level=None)
        try:
            disk.execute("SELECT COUNT(*) FROM sqlite_master").fetchall()  # rolls back
            mem = sqlite3.connect(":memory:", isolation_level=None, check_same_thread=False)
            disk.backup(mem)
        finally:
            disk.close()
    return mem


@dataclass(frozen=True)
class _Derived:
    """Probability arrays derived from the counts, cached after open (kb.inference input)."""

    preference: np.ndarray  # (13, 13) W of Fig. 13
    grasp_given_primitive: np.ndarray  # (13, 33) Eq. 29 rows, Fig. 19
    grasp_given_task: np.ndarray  # (3, 33) P(G | T), Eq. 27 + Eq. 29
    task_primitive: np.ndarray  # (3, 13) counts
    region_counts: dict[str, np.ndarray]  # object -> (3, 4) counts
    objects: tuple[str, ...]
    components: np.ndarray  # (n_objects, 4, 13) P(Q | O, region), Eq. 29 over primitives
    component_counts: np.ndarray  # (n_objects, 4, 13) the raw counts behind it
    preference_counts: np.ndarray  # (13, 13) the pair counts behind ``preference``
    grasp_counts: np.ndarray  # (13 + 3, 33) grasp-type counts per primitive and per task


class KnowledgeBase:
    """A graspkb knowledge base stored in one SQLite file.

    Open with :meth:`open`; use as a context manager or call :meth:`close`.
    """

    def __init__(self, connection: sqlite3.Connection, path: Path, readonly: bool) -> None:
        self._con = connection
        self.path = path
        self.readonly = readonly
        self._depth = 0
        self._derived: _Derived | None = None
        self._trials: dict[str, np.ndarray] | None = None
        # whether PRAGMA quick_check passed this session (run before the first write)
        self._checked = False
        # whether an older file's schema is up to date (done in its first write transaction)
        self._upgraded = False
        self._unwritable = False  # opened for writing, but the file system refuses it
        # Inference on a file without any learned count raises (see ``derived``); the
        # simulated practice sets this: exploring from flat posteriors is its purpose.
        self.allow_empty = False

    # ------------------------------------------------------------------ opening

    @classmethod
    def open(cls, path: str | Path | None = None, *, create: bool = False,
             readonly: bool = False, write: bool = False) -> KnowledgeBase:
        """Open (or with ``create=True`` make) a knowledge base.

        Parameters
        ----------
        path : str or Path, optional
            The SQLite file. ``None`` (or ``"default"``) opens the bundled default
            knowledge base read-only (:func:`resolve_kb_path`).
        create : bool
            Create the file with an empty schema if it is missing (or empty); implies
            ``write``.
        readonly : bool
            Open an existing file read-only (``mode=ro``). A file the user may not write
            (or in a folder they may not write) opens read-only too; its writes raise
            ``KnowledgeBaseError``. A hot journal left by a crash is rolled back first (in
            a temporary copy when the file may not be written; see the module docstring).
        write : bool
            The caller is going to write: refuse the bundled default and a file that cannot
            be written now, before any work.

        Raises
        ------
        FileNotFoundError
            The file is missing and ``create`` is false.
        KnowledgeBaseError
            Not an SQLite file, not a graspkb knowledge base, a newer schema, locked,
            damaged, the bundled default or an unwritable file for ``write``, or a new
            file that cannot be created.
        """
        write = write or create
        path, bundled = resolve_kb_path(path, write=write)
        if bundled:
            readonly = True
        if path.is_dir():
            raise KnowledgeBaseError(f"{path} is a directory, not a knowledge-base file")
        exists = path.is_file() and path.stat().st_size > 0
        if not exists and not create:
            if path.is_file():
                raise KnowledgeBaseError(f"{path} is empty, not a graspkb knowledge base; "
                                         "build one with `graspkb learn`")
            raise FileNotFoundError(
                f"knowledge base {path} not found (the file does not exist); build one with "
                f"`graspkb learn LOG --models DIR --kb {path}`"
                + ("" if write else " or pass --kb default for the bundled one"))
        if exists:
            with path.open("rb") as fh:
                magic = fh.read(len(_SQLITE_MAGIC))
            if magic != _SQLITE_MAGIC:
                raise KnowledgeBaseError(
                    f"{path} is not an SQLite file, so not a graspkb knowledge base; pass "
                    "a .sqlite written by `graspkb learn`"
                )
        if not exists:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise KnowledgeBaseError(
                    f"cannot create knowledge base {path}: cannot make its folder "
                    f"{path.parent} ({exc.strerror or exc}); pick a writable folder") from None
        # A file the user may not write, e.g. on a read-only mount: open it read-only; a
        # write then says why.
        unwritable = exists and not readonly and not _may_write(path)
        readonly = readonly or unwritable
        con = cls._connect(path, "ro" if readonly else "rwc", exists)
        kb = cls(con, path, readonly)
        kb._unwritable = unwritable
        try:
            if write:
                kb.check_writable()
            if not exists:
                kb._upgraded = True  # a new file has the current schema
                kb._create_schema()
            try:
                kb._check_schema()
            except _HotJournal:
                kb._con.close()
                kb._con = cls._recover(path)
                try:
                    kb._check_schema()
                except _HotJournal:  # another crash in between: say so, do not loop
                    raise KnowledgeBaseError(
                        f"knowledge base {path} keeps a journal of an interrupted write; "
                        "run a writing command on it, or restore a copy") from None
        except BaseException:
            if kb._con is not None:
                kb._con.close()
            raise
        return kb

    @staticmethod
    def _connect(path: Path, mode: str, exists: bool = True) -> sqlite3.Connection:
        uri = f"{path.resolve().as_uri()}?mode={mode}"
        try:
            return sqlite3.connect(uri, uri=True, timeout=constants.KB_BUSY_TIMEOUT,
                                   isolation_level=None, check_same_thread=False)
        except sqlite3.Error as exc:  # e.g. /proc/kb.sqlite: "unable to open database file"
            verb = "open" if exists else "create"
            raise KnowledgeBaseError(f"cannot {verb} knowledge base {path} ({exc}); pick a "
                                     "file in a writable folder") from None

    @classmethod
    def _recover(cls, path: Path) -> sqlite3.Connection:
        """A read-only connection to ``path`` after a crash left a hot journal beside it
        (see the module docstring): rolled back in place when the user may write it, else
        in an in-memory copy."""
        if _may_write(path):
            logger.info("%s: rolling back the journal an interrupted write left", path)
            fix = cls._connect(path, "rw")
            try:
                fix.execute("SELECT COUNT(*) FROM sqlite_master").fetchall()  # rolls back
            except sqlite3.Error as exc:
                raise KnowledgeBaseError(
                    f"knowledge base {path} has the journal of an interrupted write that "
                    f"cannot be rolled back ({exc}); run a writing command on it, or "
                    "restore a copy") from None
            finally:
                fix.close()
            return cls._connect(path, "ro")
        logger.info("%s: reading a rolled-back copy (the journal of an interrupted write "
                    "is beside it and the folder is read-only)", path)
        try:
            return _rolled_back_copy(path)
        except (OSError, sqlite3.Error) as exc:
            raise KnowledgeBaseError(
                f"knowledge base {path} has the journal of an interrupted write and cannot "
                f"be read read-only ({exc}); copy it with its -journal file somewhere "
                "writable") from None

    def _create_schema(self) -> None:
        with self.transaction():
            # executescript would COMMIT first; run the statements one by one instead.
            for statement in _schema_sql().split(";\n"):
                self._con.execute(statement)
            self._con.execute("INSERT INTO schema_version VALUES (?)", (SCHEMA_VERSION,))
            # Histograms with all states present (issue: every primitive, grasp, task).
            self._con.executemany(
                "INSERT INTO pair_counts VALUES (?, ?, 0)",
                [(a, b) for a in PRIMITIVE_IDS for b in PRIMITIVE_IDS])
            self._con.executemany(
                "INSERT INTO grasp_primitive_counts VALUES (?, ?, 0)",
                [(q, g) for q in PRIMITIVE_IDS for g in GRASP_IDS])
            self._con.executemany(
                "INSERT INTO grasp_task_counts VALUES (?, ?, 0)",
                [(t, g) for t in TASKS for g in GRASP_IDS])
            self._con.executemany(
                "INSERT INTO task_primitive_counts VALUES (?, ?, 0)",
                [(t, q) for t in TASKS for q in PRIMITIVE_IDS])

    def _has_table(self, name: str) -> bool:
        return bool(self._query("SELECT 1 FROM sqlite_master WHERE name = ?", (name,)))

    def _upgrade_schema(self) -> None:
        """Bring an older file up to the current schema. Run inside the first write
        transaction of a session, so the upgrade commits with that write or rolls back with
        it: a read, or a failed write, leaves an older file byte-identical (its reads already
        cope with the older layout)."""
        self._add_trials_table()
        self._add_rank_pool_hand()
        self._add_provenance_once()
        self._con.execute("UPDATE schema_version SET version = ? WHERE version < ?",
                          (SCHEMA_VERSION, SCHEMA_VERSION))

    def _add_provenance_once(self) -> None:
        """Give a file from before version 3 the provenance's ``recount`` column and its
        UNIQUE index on ``(kind, sha256, recount)``. Rows it holds twice (the old race
        counted a file twice, or ``--force`` did) are kept and numbered 1, 2, … in ``id``
        order: their counts are in the tables, so they are re-counts the provenance must
        keep showing, not rows to drop."""
        if not self._has_table("provenance"):
            return  # (a damaged file without it says so when it is read)
        if not any(row[1] == "recount" for row in self._query("PRAGMA table_info(provenance)")):
            self._con.execute("ALTER TABLE provenance ADD COLUMN recount INTEGER NOT NULL "
                              "DEFAULT 0")
            total = self._con.execute(
                "UPDATE provenance SET recount = (SELECT COUNT(*) FROM provenance AS p "
                "WHERE p.kind = provenance.kind AND p.sha256 = provenance.sha256 "
                "AND p.id < provenance.id)").rowcount
            n = self._con.execute("SELECT COUNT(*) FROM provenance WHERE recount > 0"
                                  ).fetchone()[0]
            if n:
                logger.warning("%s: %d of %d provenance rows count a file again that was "
                               "already counted; kept as re-counts (see `graspkb kb show %s "
                               "provenance`)", self.path, n, total, self.path)
        self._con.execute(_PROVENANCE_ONCE_SQL.replace("INDEX", "INDEX IF NOT EXISTS", 1))

    def _add_trials_table(self) -> None:
        """Add ``rank_pool_trials`` to a file written before it existed, and its ``hand``
        column to one written before trials recorded the hand (every earlier trial was the
        right hand's)."""
        if not self._has_table("rank_pool_trials"):
            self._con.execute(_TRIALS_SQL)
        elif not self._trials_have_hand():
            self._con.execute("ALTER TABLE rank_pool_trials ADD COLUMN hand TEXT NOT NULL "
                              "DEFAULT 'right'")

    def _add_rank_pool_hand(self) -> None:
        """Rebuild a version-1 file's counted rank pool with the ``hand`` key (every
        earlier outcome the right hand's). SQLite cannot change
        a primary key in place: the table is copied."""
        if not self._has_table("rank_pool") or self._rank_pool_has_hand():
            return  # (a damaged file without it says so when it is read)
        spec = COUNT_TABLES["rank_pool"]
        old = ", ".join(k for k in spec.keys if k != "hand")
        values = ", ".join(spec.values)
        self._con.execute("ALTER TABLE rank_pool RENAME TO rank_pool_v1")
        self._con.execute(_count_table_sql("rank_pool", spec))
        self._con.execute(f"INSERT INTO rank_pool ({old}, hand, {values}) "
                          f"SELECT {old}, 'right', {values} FROM rank_pool_v1")
        self._con.execute("DROP TABLE rank_pool_v1")

    def _rank_pool_has_hand(self) -> bool:
        return any(row[1] == "hand" for row in self._query("PRAGMA table_info(rank_pool)"))

    def _trials_have_hand(self) -> bool:
        return any(row[1] == "hand" for row in
                   self._query("PRAGMA table_info(rank_pool_trials)"))

    def _check_schema(self) -> None:
        try:
            row = self._con.execute("SELECT version FROM schema_version").fetchone()
        except sqlite3.DatabaseError as exc:
            msg = str(exc)
            if self.readonly and _hot_journal_error(exc) and _journal(self.path).exists():
                raise _HotJournal() from None
            if "no such table" in msg:
                raise KnowledgeBaseError(
                    f"{self.path} is an SQLite file but not a graspkb knowledge base (no "
                    "schema_version table); build one with `graspkb learn`") from None
            if "locked" in msg:
                raise self._locked_error() from None
            if _is_damage(exc):
                raise self._damaged_error(exc) from None
            raise KnowledgeBaseError(f"{self.path} is not a usable SQLite file ({msg}); "
                                     "pass a .sqlite written by `graspkb learn`") from None
        if row is None:
            raise KnowledgeBaseError(f"{self.path} has an empty schema_version table; "
                                     "rebuild it with `graspkb learn`")
        version = int(row[0])
        if version > SCHEMA_VERSION:
            raise KnowledgeBaseError(
                f"knowledge base {self.path} has schema version {version}, newer than this "
                f"graspkb reads ({SCHEMA_VERSION}); upgrade graspkb")
        if version < _OLDEST_READABLE:
            raise KnowledgeBaseError(
                f"knowledge base {self.path} has old schema version {version} (this graspkb "
                f"reads {_OLDEST_READABLE}-{SCHEMA_VERSION}); rebuild it with `graspkb learn`")

    def _locked_error(self, waited: float | None = None) -> KnowledgeBaseError:
        waited = constants.KB_BUSY_TIMEOUT if waited is None else waited
        return KnowledgeBaseError(
            f"knowledge base {self.path} is locked by another process (waited "
            f"{waited:g} s); wait for it to finish and retry")

    def _begin_write(self) -> None:
        """``BEGIN IMMEDIATE``, waiting for the writers ahead (up to :data:`_WRITER_TURNS`
        busy timeouts): concurrent writers queue for the one write lock, and under load
        six short commits (each fsync-ed) can take longer than one busy timeout."""
        deadline = time.monotonic() + constants.KB_BUSY_TIMEOUT * (_WRITER_TURNS - 1)
        while True:
            try:
                self._con.execute("BEGIN IMMEDIATE")
                return
            except sqlite3.OperationalError as exc:
                if "locked" not in str(exc) and "busy" not in str(exc):
                    raise
                if time.monotonic() >= deadline:
                    raise self._locked_error(constants.KB_BUSY_TIMEOUT * _WRITER_TURNS
                                             ) from None

    def _unwritable_error(self) -> KnowledgeBaseError:
        return KnowledgeBaseError(
            f"knowledge base {self.path} cannot be written (read-only file or folder); copy "
            "it somewhere writable")

    def _damaged_error(self, detail: object) -> KnowledgeBaseError:
        return KnowledgeBaseError(
            f"knowledge base {self.path} is damaged ({detail}); rebuild it with `graspkb "
            "learn` or restore a copy")

    def _sqlite_error(self, exc: sqlite3.Error, writing: bool = False) -> Exception:
        """The one-line :class:`KnowledgeBaseError` of an SQLite error a user can cause (a
        locked, read-only or damaged file); ``exc`` itself for anything else (a bug)."""
        msg = str(exc)
        if "no such table" in msg:
            table = msg.split(":")[-1].strip()
            return KnowledgeBaseError(
                f"knowledge base {self.path} has no table {table!r} (damaged or not made by "
                "graspkb); rebuild it with `graspkb learn`")
        if "locked" in msg or "busy" in msg:
            return self._locked_error()
        # a read-only file, or (the journal cannot be made) a read-only folder
        if "readonly" in msg or (writing and "unable to open database file" in msg):
            return self._unwritable_error()
        if _is_damage(exc):
            return self._damaged_error(msg)
        if "disk I/O error" in msg or "disk is full" in msg:
            return KnowledgeBaseError(f"knowledge base {self.path} could not be "
                                      f"{'written' if writing else 'read'} ({msg})")
        return exc

    def close(self) -> None:
        """Close the connection (idempotent)."""
        if self._con is not None:
            self._con.close()
            self._con = None  # type: ignore[assignment]

    def __enter__(self) -> KnowledgeBase:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"KnowledgeBase({str(self.path)!r}, readonly={self.readonly})"

    # ------------------------------------------------------------------ low level

    def _query(self, sql: str, params: Sequence[Any] = ()) -> list[tuple]:
        if self._con is None:
            raise KnowledgeBaseError("the knowledge base is closed")
        try:
            return self._con.execute(sql, params).fetchall()
        except sqlite3.DatabaseError as exc:
            err = self._sqlite_error(exc, writing=self._depth > 0)
            if err is exc:
                raise
            raise err from None

    def check_writable(self) -> None:
        """Raise the one-line :class:`KnowledgeBaseError` a write would raise when this
        knowledge base cannot be written (opened read-only, or a file or folder the user may
        not write), before long work whose result would then be lost."""
        if self._unwritable:
            raise self._unwritable_error()
        if self.readonly:
            raise KnowledgeBaseError(
                f"knowledge base {self.path} is read-only (the bundled default is); copy it "
                "to a file of yours or pass --kb KB.sqlite")

    @contextlib.contextmanager
    def transaction(self) -> Iterator[None]:
        """One write transaction (``BEGIN IMMEDIATE`` … ``COMMIT``); nested calls join it.

        Any exception rolls the whole transaction back, leaving the file as it was.
        """
        self.check_writable()
        if self._con is None:
            raise KnowledgeBaseError("the knowledge base is closed")
        if self._depth:
            self._depth += 1
            try:
                yield
            finally:
                self._depth -= 1
            return
        try:
            self._begin_write()
            if not self._checked:
                # Refuse to write into a damaged file (a write could succeed and spread the
                # damage): PRAGMA quick_check, once a session, costs ~5 ms on the 1 MB
                # bundled KB; it raises on some damage and reports the rest as rows.
                rows = self._con.execute("PRAGMA quick_check(1)").fetchall()
                if rows != [("ok",)]:
                    logger.debug("%s: PRAGMA quick_check: %s", self.path, rows)
                    self._con.execute("ROLLBACK")
                    raise self._damaged_error("database disk image is malformed")
                self._checked = True
        except sqlite3.DatabaseError as exc:
            self._rollback()
            err = self._sqlite_error(exc, writing=True)
            if err is exc:
                raise
            raise err from None
        self._depth = 1
        upgrading = not self._upgraded
        try:
            if upgrading:
                self._upgrade_schema()
            yield
            self._con.execute("COMMIT")
            self._upgraded = self._upgraded or upgrading
        except BaseException as exc:
            self._rollback()
            if isinstance(exc, sqlite3.DatabaseError):
                err = self._sqlite_error(exc, writing=True)
                if err is not exc:
                    raise err from None
            raise
        finally:
            self._depth = 0
            self._derived = None
            self._trials = None

    def _rollback(self) -> None:
        """Roll back an open transaction (SQLite may have rolled it back itself)."""
        if self._con is not None and self._con.in_transaction:
            with contextlib.suppress(sqlite3.Error):
                self._con.execute("ROLLBACK")

    # ------------------------------------------------------------------ tables

    def tables(self) -> list[str]:
        """Names of the tables and views, in schema order."""
        rows = self._query("SELECT name FROM sqlite_master WHERE type IN ('table', 'view') "
                           "AND name NOT LIKE 'sqlite_%' ORDER BY rowid")
        return [r[0] for r in rows]

    def table(self, name: str) -> pd.DataFrame:
        """One table (or view) as a DataFrame.

        Raises
        ------
        KnowledgeBaseError
            An unknown table; the message lists the tables.
        """
        import pandas as pd

        names = self.tables()
        if name not in names:
            raise KnowledgeBaseError(f"no table {name!r} in {self.path}; tables: "
                                     f"{', '.join(names)}")
        try:
            cur = self._con.execute(f'SELECT * FROM "{name}"')
            columns = [d[0] for d in cur.description]
            rows = cur.fetchall()
        except sqlite3.DatabaseError as exc:
            err = self._sqlite_error(exc)
            if err is exc:
                raise
            raise err from None
        return pd.DataFrame(rows, columns=columns)

    def add_counts(self, table: str, frame: pd.DataFrame) -> None:
        """Add count rows to an additive table (rows with equal keys add up).

        Parameters
        ----------
        table : str
            One of :data:`COUNT_TABLES` (``grasp_primitive_counts``, ``rank_pool``, …).
        frame : DataFrame
            The table's key columns (vocabulary names are validated and made canonical)
            and value columns (non-negative for counts).

        Raises
        ------
        KnowledgeBaseError
            Unknown table, missing columns, unknown names or negative counts.
        """
        spec = COUNT_TABLES.get(table)
        if spec is None:
            raise KnowledgeBaseError(f"{table!r} is not a count table; count tables: "
                                     f"{', '.join(COUNT_TABLES)}")
        missing = [c for c in (*spec.keys, *spec.values) if c not in frame.columns]
        if missing:
            raise KnowledgeBaseError(f"rows for {table} lack columns {', '.join(missing)}")
        if len(frame) == 0:
            return
        frame = frame.loc[:, [*spec.keys, *spec.values]].copy()
        for key in spec.keys:
            check = _canonical(key)
            if check is not None:
                try:
                    mapping = {v: check(v) for v in frame[key].unique()
                               if not (key == "task" and table == "rank_pool" and v == "")}
                except ValueError as exc:
                    raise KnowledgeBaseError(f"{table}: {exc}") from None
                if mapping:
                    frame[key] = frame[key].map(lambda v, m=mapping: m.get(v, v))
            elif key == "object":
                if frame[key].isna().any() or (frame[key].astype(str).str.len() == 0).any():
                    raise KnowledgeBaseError(f"{table}: object names must be non-empty")
        values = frame.loc[:, list(spec.values)].to_numpy(dtype=np.float64)
        if not np.all(np.isfinite(values)):
            raise KnowledgeBaseError(f"{table}: values must be finite")
        if spec.integer:
            if np.any(values < 0) or np.any(values != np.round(values)):
                raise KnowledgeBaseError(f"{table}: counts must be non-negative integers")
        keys = ", ".join(spec.keys)
        cols = ", ".join((*spec.keys, *spec.values))
        marks = ", ".join("?" * (len(spec.keys) + len(spec.values)))
        updates = ", ".join(f"{v} = {v} + excluded.{v}" for v in spec.values)
        sql = (f"INSERT INTO {table} ({cols}) VALUES ({marks}) "
               f"ON CONFLICT ({keys}) DO UPDATE SET {updates}")
        key_rows = frame.loc[:, list(spec.keys)].astype(object).to_numpy().tolist()
        cast = int if spec.integer else float
        rows = [(*[int(k) if isinstance(k, (np.integer,)) else k for k in kr],
                 *[cast(v) for v in vr]) for kr, vr in zip(key_rows, values.tolist(), strict=True)]
        with self.transaction():
            self._con.executemany(sql, rows)
            self._fill_object_states(table, frame)

    def _fill_object_states(self, table: str, frame: pd.DataFrame) -> None:
        """Every task × region / region × primitive of a known object is present."""
        if table == "region_counts":
            objects = frame["object"].unique().tolist()
            self._con.executemany(
                "INSERT OR IGNORE INTO region_counts VALUES (?, ?, ?, 0)",
                [(t, o, r) for o in objects for t in TASKS for r in REGIONS])
        elif table == "component_counts":
            objects = frame["object"].unique().tolist()
            self._con.executemany(
                "INSERT OR IGNORE INTO component_counts VALUES (?, ?, ?, 0)",
                [(o, r, q) for o in objects for r in REGIONS for q in PRIMITIVE_IDS])

    def set_meta(self, key: str, value: Any) -> None:
        """Store a JSON-serialisable value under ``key`` (replaces)."""
        with self.transaction():
            self._con.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                              (key, json.dumps(value)))

    def meta(self, key: str, default: Any = None) -> Any:
        rows = self._query("SELECT value FROM meta WHERE key = ?", (key,))
        return json.loads(rows[0][0]) if rows else default

    # ------------------------------------------------------------------ provenance

    def has_log(self, sha256: str, kind: str | None = None) -> bool:
        """Whether a file with this SHA-256 was learned (of ``kind``, when given) already."""
        return self.provenance_of(sha256, kind) is not None

    def provenance_of(self, sha256: str, kind: str | None = None) -> dict[str, Any] | None:
        """The first provenance row of the file with this SHA-256 (of ``kind``, when given):
        ``kind, file, sha256, rows, trials, trials_used, learned_at``; None if never
        learned."""
        cols = ("kind", "file", "sha256", "rows", "trials", "trials_used", "learned_at")
        where, params = "sha256 = ?", [sha256]
        if kind is not None:
            where, params = where + " AND kind = ?", [*params, kind]
        rows = self._query(f"SELECT {', '.join(cols)} FROM provenance WHERE {where} "
                           "ORDER BY id LIMIT 1", params)
        return dict(zip(cols, rows[0], strict=True)) if rows else None

    def add_provenance(self, kind: str, file: str, sha256: str, rows: int, trials: int,
                       trials_used: int, *, recount: bool = False) -> int:
        """Record a learned file (``kind`` ``log``, ``questionnaire``, ``practice`` or
        ``feedback``) with the UTC time, exactly once.

        Call it inside the write transaction that adds the file's counts: the look-up and
        the insert then hold the write lock together (``BEGIN IMMEDIATE``), so of several
        processes counting one file only the first commits; the others raise here and
        roll their counts back.

        Parameters
        ----------
        recount : bool
            Count the file again although it is already recorded (``--force``): a row of
            its own with the next ``recount`` number.

        Returns
        -------
        int
            The row's ``recount``: 0 for the first count, 1, 2, … for each forced one.

        Raises
        ------
        AlreadyCountedError
            ``(kind, sha256)`` is recorded already and ``recount`` is false; the
            enclosing transaction rolls back.
        """
        when = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        with self.transaction():
            seen = self._con.execute(
                "SELECT MIN(learned_at), MAX(recount) FROM provenance WHERE kind = ? AND "
                "sha256 = ?", (kind, sha256)).fetchone()
            if seen[0] is not None and not recount:
                raise self._already_counted(kind, file, sha256, seen[0])
            number = 0 if seen[0] is None else int(seen[1]) + 1
            try:
                self._con.execute(
                    "INSERT INTO provenance (kind, file, sha256, rows, trials, trials_used, "
                    "learned_at, recount) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    (kind, str(file), sha256, int(rows), int(trials), int(trials_used), when,
                     number))
            except sqlite3.IntegrityError:  # the UNIQUE index: cannot happen under the lock
                raise self._already_counted(kind, file, sha256, when) from None
        return number

    def _already_counted(self, kind: str, file: str, sha256: str, when: str
                         ) -> AlreadyCountedError:
        name, short = Path(str(file)).name, f"SHA-256 {sha256[:12]}…"
        if kind == "feedback":
            return AlreadyCountedError(
                f"{name} was already fed to {self.path} on {when} ({short}): its outcomes "
                "are counted once; pass --force to count them again")
        if kind in ("log", "questionnaire"):
            return AlreadyCountedError(
                f"{name} was already learned into {self.path} on {when} ({short}); pass "
                "--force to learn it again")
        return AlreadyCountedError(f"{kind} {name} is already counted in {self.path} "
                                   f"(since {when}, {short})")

    # ------------------------------------------------------------------ rank pool

    def record_outcome(self, primitive: str, grasp: str, approach: str, task: str | None,
                       success: bool, count: int = 1, hand: str = "right") -> None:
        """Add ``count`` successes (or failures) of ``hand`` to the rank pool (core
        Section 5.2.1)."""
        import pandas as pd

        if count < 0:
            raise ValueError(f"count must be non-negative, got {count}")
        row = {"primitive": primitive, "grasp": grasp, "approach": approach,
               "task": "" if task is None else task, "hand": hand,
               "successes": count if success else 0, "failures": 0 if success else count}
        self.add_counts("rank_pool", pd.DataFrame([row]))

    def _rank_pool_hand_sql(self) -> str:
        """The rank pool's hand column, or the right hand for a read-only version-1 file."""
        return "hand" if self._rank_pool_has_hand() else "'right'"

    def outcome_counts(self, primitive: str, grasp: str, approach: str,
                       task: str | None = None, hand: str = "right") -> tuple[int, int]:
        """``(successes, failures)`` of ``hand`` in this context (0, 0 when never tried)."""
        key = (_canonical("primitive")(primitive), _canonical("grasp")(grasp),
               check_approach(approach), "" if task is None else check_task(task),
               check_hand(hand))
        rows = self._query("SELECT successes, failures FROM rank_pool WHERE primitive = ? "
                           "AND grasp = ? AND approach = ? AND task = ? AND "
                           f"{self._rank_pool_hand_sql()} = ?", key)
        if not rows:
            return (0, 0)
        s = self._numbers("rank_pool", "successes", [rows[0][0]])
        f = self._numbers("rank_pool", "failures", [rows[0][1]])
        return int(s[0]), int(f[0])

    def record_trials(self, trials: Sequence[Mapping[str, Any]]) -> int:
        """Store executed grasps with their context features (the rank pool's evidence).

        Parameters
        ----------
        trials : sequence of dict
            Each with ``primitive``, ``grasp``, ``approach``, ``success``, every feature of
            :data:`kb.constants.RANK_POOL_FEATURES` (metres), and optionally ``task``,
            ``object`` (the object's name when known), ``source`` (default
            ``"feedback"``) and ``hand`` (the hand that executed, default ``"right"``).

        Returns
        -------
        int
            Rows written (all or none: one transaction).
        """
        rows = []
        for i, t in enumerate(trials):
            missing = [k for k in ("primitive", "grasp", "approach", "success",
                                   *constants.RANK_POOL_FEATURES) if t.get(k) is None]
            if missing:
                raise ValueError(f"trial {i} lacks {', '.join(missing)}; a rank-pool trial "
                                 "needs its grasp context, features and outcome")
            feats = check_trial_features(t, f"trial {i}")
            success = check_success(t["success"], f"trial {i}")
            task = t.get("task")
            hand = check_hand(str(t.get("hand") or "right"), f"trial {i}: hand")
            rows.append((str(t.get("object") or ""), str(t.get("source") or "feedback"),
                         _canonical("primitive")(t["primitive"]),
                         _canonical("grasp")(t["grasp"]), check_approach(t["approach"]),
                         "" if task in (None, "") else check_task(task), hand, *feats,
                         int(success)))
        if not rows:
            return 0
        cols = (*_TRIAL_KEYS, *constants.RANK_POOL_FEATURES, "success")
        with self.transaction():
            self._con.executemany(
                f"INSERT INTO rank_pool_trials ({', '.join(cols)}) "
                f"VALUES ({', '.join('?' * len(cols))})", rows)
        self._trials = None
        return len(rows)

    def outcome_table(self, task: str | None = None, hand: str | None = None
                      ) -> dict[tuple[str, str, str], tuple[int, int]]:
        """Every ``(primitive, grasp, approach) -> (successes, failures)`` of one task's
        contexts (``None``: the task-free ones) and one hand (``None``: both hands'
        summed), in one read."""
        key = "" if task is None else check_task(task)
        where, params = "task = ?", [key]
        if hand is not None:
            where += f" AND {self._rank_pool_hand_sql()} = ?"
            params.append(check_hand(hand))
        # summed here, not by SQL SUM(), which reads text as 0 and would hide a bad row
        rows = self._query("SELECT primitive, grasp, approach, successes, failures FROM "
                           f"rank_pool WHERE {where}", params)
        wins = self._numbers("rank_pool", "successes", [r[3] for r in rows]).tolist()
        losses = self._numbers("rank_pool", "failures", [r[4] for r in rows]).tolist()
        out: dict[tuple[str, str, str], tuple[int, int]] = {}
        for r, w, f in zip(rows, wins, losses, strict=True):
            s0, f0 = out.get((r[0], r[1], r[2]), (0, 0))
            out[(r[0], r[1], r[2])] = (s0 + int(w), f0 + int(f))
        return out

    def delete_practice(self) -> int:
        """Remove the simulated practice's trials and provenance (``datasets.practice``
        replaces them); feedback trials stay. Returns the trials removed."""
        if not self._has_table("rank_pool_trials"):
            return 0
        with self.transaction():
            n = self._con.execute(
                "DELETE FROM rank_pool_trials WHERE source = 'practice'").rowcount
            self._con.execute("DELETE FROM provenance WHERE kind = 'practice'")
            self._con.execute("DELETE FROM meta WHERE key = 'practice'")
        self._trials = None
        return int(n)

    def rank_pool_trials(self, exclude_object: str | None = None,
                         exclude_source: str | None = None) -> dict[str, np.ndarray]:
        """The stored trials in the array form of :func:`trial_arrays` (empty for a file
        without the table).

        ``exclude_object`` drops that object's rows (leave-one-object-out evaluation),
        ``exclude_source`` those of that source (a practice being replaced).
        """
        if getattr(self, "_trials", None) is None:
            cols = (*_TRIAL_TEXT, *constants.RANK_POOL_FEATURES, "success")
            if not self._has_table("rank_pool_trials"):
                rows = []
            else:  # a read-only file from before the hand column: the right hand's trials
                select = [c if c != "hand" or self._trials_have_hand() else "'right'"
                          for c in cols]
                rows = self._query(f"SELECT {', '.join(select)} FROM rank_pool_trials "
                                   "ORDER BY id")
            first = len(_TRIAL_TEXT)
            for j, col in enumerate(cols[first:], start=first):
                self._numbers("rank_pool_trials", col, [r[j] for r in rows],
                              count=col == "success")
            self._trials = trial_arrays([dict(zip(cols, r, strict=True)) for r in rows])
        out = self._trials
        keep = np.ones(len(out["success"]), dtype=bool)
        if exclude_object:
            keep &= out["object"] != exclude_object
        if exclude_source:
            keep &= out["source"] != exclude_source
        return out if keep.all() else {k: v[keep] for k, v in out.items()}

    # ------------------------------------------------------------------ derived arrays

    def _numbers(self, table: str, column: str, values: Sequence[Any],
                 count: bool = True) -> np.ndarray:
        """``values`` read from ``table.column`` as floats; a one-line
        :class:`KnowledgeBaseError` naming the table and the file for text, NULL, a
        non-finite number or (``count``) a negative count. One pass over values already
        fetched: no query of its own."""
        if not values:
            return np.zeros(0)
        bad = next((v for v in values if type(v) is not int and type(v) is not float),
                   _NUMBERS_OK)
        if bad is _NUMBERS_OK:
            out = np.fromiter(values, dtype=np.float64, count=len(values))
            wrong = ~np.isfinite(out) | ((out < 0) if count else False)
            if not wrong.any():
                return out
            bad = float(out[np.flatnonzero(wrong)[0]])
        what = "a count >= 0" if count else "a finite number"
        raise KnowledgeBaseError(
            f"knowledge base {self.path}: table {table} column {column} holds {bad!r}, not "
            f"{what}; rebuild it with `graspkb learn` or restore a copy")

    def _keys(self, table: str, column: str, index: Mapping[str, int], key: Any) -> int:
        """The index of a key read from ``table.column``, or a one-line error."""
        try:
            return index[key]
        except (KeyError, TypeError):
            raise KnowledgeBaseError(
                f"knowledge base {self.path}: table {table} column {column} holds {key!r}, "
                "not a graspkb name; rebuild it with `graspkb learn` or restore a copy"
            ) from None

    def _counts_array(self, table: str, row_col: str, rows: Sequence[str], col_col: str,
                      cols: Sequence[str], value: str = "count",
                      where: str = "", params: Sequence[Any] = ()) -> np.ndarray:
        out = np.zeros((len(rows), len(cols)))
        ri = {r: i for i, r in enumerate(rows)}
        ci = {c: i for i, c in enumerate(cols)}
        found = self._query(f"SELECT {row_col}, {col_col}, {value} FROM {table} {where}",
                            params)
        values = self._numbers(table, value, [f[2] for f in found])
        for (r, c, _), v in zip(found, values.tolist(), strict=True):
            if r in ri and c in ci:
                out[ri[r], ci[c]] += v
        return out

    @property
    def derived(self) -> _Derived:
        """The probability arrays inference uses, built once and cached until a write.

        Raises
        ------
        KnowledgeBaseError
            The file holds no learned count at all (an empty or unfinished knowledge
            base: its posteriors would be flat; unless :attr:`allow_empty`), or a count
            that is not a number.
        """
        if self._derived is None:
            derived = self._build_derived()
            learned = (derived.preference_counts.any() or derived.grasp_counts.any()
                       or derived.task_primitive.any() or derived.component_counts.any()
                       or any(c.any() for c in derived.region_counts.values()))
            if not (learned or self.allow_empty):
                raise KnowledgeBaseError(
                    f"knowledge base {self.path} holds no learned counts (empty, or a learn "
                    f"that never finished); run `graspkb learn LOG --models DIR --kb "
                    f"{self.path}` first")
            self._derived = derived
        return self._derived

    def _build_derived(self) -> _Derived:
        pair = self._counts_array("pair_counts", "primitive", PRIMITIVE_IDS, "other",
                                  PRIMITIVE_IDS)
        gq = self._counts_array("grasp_primitive_counts", "primitive", PRIMITIVE_IDS,
                                "grasp", GRASP_IDS)
        gt = self._counts_array("grasp_task_counts", "task", TASKS, "grasp", GRASP_IDS)
        tq = self._counts_array("task_primitive_counts", "task", TASKS, "primitive",
                                PRIMITIVE_IDS)
        region_counts: dict[str, np.ndarray] = {}
        t_idx = {t: i for i, t in enumerate(TASKS)}
        r_idx = {r: i for i, r in enumerate(REGIONS)}
        found = self._query("SELECT task, object, region, count FROM region_counts")
        values = self._numbers("region_counts", "count", [f[3] for f in found])
        for (task, obj, region, _), count in zip(found, values.tolist(), strict=True):
            arr = region_counts.setdefault(obj, np.zeros((len(TASKS), len(REGIONS))))
            arr[self._keys("region_counts", "task", t_idx, task),
                self._keys("region_counts", "region", r_idx, region)] += count
        comp_rows = self._query("SELECT object, region, primitive, count FROM "
                                "component_counts ORDER BY object")
        values = self._numbers("component_counts", "count", [r[3] for r in comp_rows])
        objects = tuple(dict.fromkeys(r[0] for r in comp_rows))
        o_idx = {o: i for i, o in enumerate(objects)}
        q_idx = {q: i for i, q in enumerate(PRIMITIVE_IDS)}
        comp = np.zeros((len(objects), len(REGIONS), len(PRIMITIVE_IDS)))
        for (obj, region, prim, _), count in zip(comp_rows, values.tolist(), strict=True):
            comp[o_idx[obj], self._keys("component_counts", "region", r_idx, region),
                 self._keys("component_counts", "primitive", q_idx, prim)] += count
        return _Derived(
            preference=inf.pair_preference(pair),
            grasp_given_primitive=inf.rule_of_succession(
                gq, axis=1, chi=constants.SUCCESSION_CHI_GRASPS),  # Eq. 29
            grasp_given_task=inf.rule_of_succession(
                gt, axis=1, chi=constants.SUCCESSION_CHI_GRASPS),
            task_primitive=tq,
            region_counts=region_counts,
            objects=objects,
            components=inf.rule_of_succession(comp, axis=2),
            component_counts=comp,
            preference_counts=pair,
            grasp_counts=np.vstack([gq, gt]),
        )

    # ------------------------------------------------------------------ inference

    @staticmethod
    def _primitive_ids(primitives: str | Sequence[str]) -> list[str]:
        if isinstance(primitives, str):
            primitives = [p.strip() for p in primitives.split(",")]
            if "" in primitives and any(primitives):  # "cylinder,,box" is not two parts
                raise ValueError(f"primitives {','.join(primitives)!r} have an empty entry; "
                                 "give one primitive per part, e.g. cylinder,cylinder,box")
            primitives = [p for p in primitives if p]
        # Canonical ids pass straight through (the hot path of infer); others are looked up.
        ids = [p if p in _PRIMITIVE_SET else primitive(p).id for p in primitives]
        if not ids:
            raise ValueError("give at least one primitive")
        return ids

    @staticmethod
    def _regions(regions: Sequence[str] | None, n: int) -> tuple[str, ...]:
        if regions is None:
            return inf.default_regions(n)
        if isinstance(regions, tuple) and set(regions) <= _REGION_SET and len(regions) == n \
                and len(set(regions)) == n:
            return regions
        if isinstance(regions, str):
            regions = regions.split(",")
        out = tuple(check_region(r) for r in regions)
        if len(out) != n:
            raise ValueError(f"got {n} primitives but {len(out)} regions; give one region "
                             "per part")
        if len(set(out)) != n:
            raise ValueError(f"regions must be distinct, got {', '.join(out)}")
        return out

    def part_posterior(self, primitives: str | Sequence[str],
                       regions: Sequence[str] | None = None,
                       vertical: bool = False) -> dict[str, float]:
        """Graspable part from the pair table (Eq. 23, Section 4.3).

        Parameters
        ----------
        primitives : sequence of str
            Primitive id of each part, top → bottom.
        regions : sequence of str, optional
            Region of each part; by default ``whole`` / ``top, bottom`` /
            ``top, middle, bottom``.
        vertical : bool
            The object stands upright: the vertical-bottom bias applies.

        Returns
        -------
        dict
            region -> posterior, the sequential update over every pair of parts (the
            dual-combination winner is :meth:`dual_combination`).
        """
        ids = self._primitive_ids(primitives)
        regions = self._regions(regions, len(ids))
        idx = [PRIMITIVE_IDS.index(q) for q in ids]
        prior = inf.part_prior(regions, vertical)
        post = inf.part_posterior_pairs(self.derived.preference, idx, prior)
        return dict(zip(regions, post.tolist(), strict=True))

    def dual_combination(self, primitives: str | Sequence[str],
                         regions: Sequence[str] | None = None,
                         vertical: bool = False) -> tuple[str, list[dict[str, float]]]:
        """The paper's dual-combination decision: ``(winning region, stage posteriors)``."""
        ids = self._primitive_ids(primitives)
        regions = self._regions(regions, len(ids))
        idx = [PRIMITIVE_IDS.index(q) for q in ids]
        result = inf.dual_combination(self.derived.preference, idx,
                                      inf.part_prior(regions, vertical))
        stages = [{regions[s.first]: s.p_first, regions[s.second]: s.p_second}
                  for s in result.stages]
        return regions[result.winner], stages

    def part_posterior_task(self, primitives: str | Sequence[str],
                            regions: Sequence[str] | None, task: str,
                            object_name: str | None = None,
                            prior: Sequence[float] | None = None) -> dict[str, float]:
        """Graspable part given a task (Eq. 28, Section 4.4.1).

        The object's own region table is used when ``object_name`` is known; otherwise
        (an unknown object, Section 4.4.1) each part is judged by its primitive.

        Parameters
        ----------
        prior : sequence of float, optional
            ``P(q_i)`` per part (e.g. :meth:`part_posterior`); default the learned
            frequency of each part (or primitive) being chosen.
        """
        ids = self._primitive_ids(primitives)
        regions = self._regions(regions, len(ids))
        t = TASKS.index(task if task in TASKS else check_task(task))
        d = self.derived
        counts_obj = d.region_counts.get(object_name) if object_name else None
        if counts_obj is not None and counts_obj[:, [REGIONS.index(r) for r in regions]].sum():
            counts = counts_obj[:, [REGIONS.index(r) for r in regions]]
        else:
            if object_name and counts_obj is None:
                logger.info("object %r not in the knowledge base; using its primitives",
                            object_name)
            counts = d.task_primitive[:, [PRIMITIVE_IDS.index(q) for q in ids]]
        likelihood, learned_prior = inf.task_likelihood(counts, t)
        if prior is None:
            prior_arr = learned_prior
        else:
            prior_arr = np.asarray(prior, dtype=np.float64)
            if prior_arr.shape != (len(ids),):
                raise ValueError(f"prior must have one value per part ({len(ids)}), got "
                                 f"shape {prior_arr.shape}")
        post = inf.part_posterior_task(likelihood, prior_arr)  # Eq. 28
        return dict(zip(regions, post.tolist(), strict=True))

    def grasp_prior(self, task: str | None = None) -> np.ndarray:
        """Prior ``P(G)`` of Eq. 30: ``P(G | task)`` (Eq. 27) for a task, else uniform."""
        if task is None:
            return np.full(len(GRASP_IDS), 1.0 / len(GRASP_IDS))
        return self.derived.grasp_given_task[TASKS.index(task if task in TASKS
                                                         else check_task(task))]

    def grasp_posterior(self, primitives: str | Sequence[str], task: str | None = None,
                        prior: Mapping[str, float] | Sequence[float] | str | None = None,
                        ) -> dict[str, float]:
        """Grasp types given one or a sequence of primitives (Eq. 30).

        Parameters
        ----------
        primitives : str or sequence of str
            One primitive id, or several (comma-separated or a sequence) for the sequential
            update.
        task : str, optional
            The task; its grasp table ``P(G | T)`` is the prior.
        prior : mapping, sequence of 33 floats, ``"uniform"`` or ``"task"``, optional
            Overrides the prior; ``None`` = ``"task"`` when a task is given, else uniform.
        """
        ids = self._primitive_ids(primitives)
        if prior is None or prior == "task":
            p = self.grasp_prior(task)
        elif prior == "uniform":
            p = self.grasp_prior(None)
        elif isinstance(prior, Mapping):
            p = np.zeros(len(GRASP_IDS))
            for g, v in prior.items():
                p[grasp(g).index] = float(v)
        else:
            p = np.asarray(prior, dtype=np.float64)
            if p.shape != (len(GRASP_IDS),):
                raise ValueError(f"prior must have 33 values, got shape {p.shape}")
        post = inf.grasp_posterior(self.derived.grasp_given_primitive,
                                   [PRIMITIVE_IDS.index(q) for q in ids], p)
        return dict(zip(GRASP_IDS, post.tolist(), strict=True))

    def primitive_posterior(self, grasps: str | Sequence[str]) -> dict[str, float]:
        """Primitives given one or a sequence of grasp types, uniform prior (Eq. 31)."""
        if isinstance(grasps, str):
            grasps = [g for g in grasps.split(",") if g.strip()]
        idx = [grasp(g).index for g in grasps]
        post = inf.primitive_posterior(self.derived.grasp_given_primitive, idx)
        return dict(zip(PRIMITIVE_IDS, post.tolist(), strict=True))

    def object_posterior(self, primitives: str | Sequence[str],
                         regions: Sequence[str] | None = None) -> dict[str, float]:
        """Object identity from its ordered parts (Eq. 32), uniform ``P(O)``.

        Raises
        ------
        KnowledgeBaseError
            The knowledge base holds no object component counts.
        """
        ids = self._primitive_ids(primitives)
        regions = self._regions(regions, len(ids))
        d = self.derived
        if not d.objects:
            raise KnowledgeBaseError(
                f"knowledge base {self.path} has no object component counts; learn "
                "demonstrations of objects with `graspkb learn`")
        post = inf.object_posterior(d.components, [REGIONS.index(r) for r in regions],
                                    [PRIMITIVE_IDS.index(q) for q in ids])
        return dict(zip(d.objects, post.tolist(), strict=True))

    def psi_thresholds(self) -> dict[str, float]:
        """The learned ψ of Eq. 26 per grasp type (mean Eq. 25 ``D_v``, m^2)."""
        rows = self._query("SELECT grasp, psi FROM psi_thresholds")
        psi = self._numbers("grasp_feature_counts", "dv_sum / n", [r[1] for r in rows], False)
        return {r[0]: p for r, p in zip(rows, psi.tolist(), strict=True)}

    def grasp_feature_moments(self) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray,
                                            np.ndarray]:
        """Sufficient statistics of the stored grasp classifier.

        Returns
        -------
        classes : list of str
            Grasp ids with at least one labelled example.
        n : ndarray, shape (k,)
        dv_sum : ndarray, shape (k,)
        sums : ndarray, shape (k, f)
            ``sum x`` of the feature vectors.
        products : ndarray, shape (k, f, f)
            ``sum x x^T``.
        """
        rows = self._query("SELECT grasp, n, dv_sum FROM grasp_feature_counts")
        n_all = self._numbers("grasp_feature_counts", "n", [r[1] for r in rows])
        dv_all = self._numbers("grasp_feature_counts", "dv_sum", [r[2] for r in rows], False)
        by = {r[0]: (nv, dvv) for r, nv, dvv in zip(rows, n_all.tolist(), dv_all.tolist(),
                                                    strict=True) if nv > 0}
        gidx = {g: i for i, g in enumerate(GRASP_IDS)}
        classes = sorted(by, key=lambda g: self._keys("grasp_feature_counts", "grasp",
                                                      gidx, g))
        n = np.array([by[g][0] for g in classes], dtype=np.float64)
        dv = np.array([by[g][1] for g in classes], dtype=np.float64)
        found = self._query("SELECT grasp, feature, value FROM grasp_feature_sums")
        feat = self._numbers("grasp_feature_sums", "feature", [r[1] for r in found])
        vals = self._numbers("grasp_feature_sums", "value", [r[2] for r in found], False)
        n_feat = int(feat.max()) + 1 if feat.size else 0
        ci = {g: i for i, g in enumerate(classes)}
        sums = np.zeros((len(classes), n_feat))
        for r, f, v in zip(found, feat.astype(int).tolist(), vals.tolist(), strict=True):
            if r[0] in ci:
                sums[ci[r[0]], f] = v
        found = self._query("SELECT grasp, i, j, value FROM grasp_feature_products")
        ii = self._numbers("grasp_feature_products", "i", [r[1] for r in found]).astype(int)
        jj = self._numbers("grasp_feature_products", "j", [r[2] for r in found]).astype(int)
        vals = self._numbers("grasp_feature_products", "value", [r[3] for r in found], False)
        if found and max(ii.max(), jj.max()) >= n_feat:
            raise KnowledgeBaseError(
                f"knowledge base {self.path}: table grasp_feature_products has feature "
                f"index {max(ii.max(), jj.max())} but grasp_feature_sums only {n_feat} "
                "features; rebuild it with `graspkb learn` or restore a copy")
        prods = np.zeros((len(classes), n_feat, n_feat))
        for r, i, j, v in zip(found, ii.tolist(), jj.tolist(), vals.tolist(), strict=True):
            if r[0] in ci:
                prods[ci[r[0]], i, j] = v
        return classes, n, dv, sums, prods

    def infer(self, primitives: str | Sequence[str], task: str | None = None,
              vertical: bool = False, object_name: str | None = None,
              regions: Sequence[str] | None = None, top: int | None = None,
              ) -> dict[str, dict[str, float]]:
        """Every posterior for one object: the parts, the grasp types, the object identity.

        Returns
        -------
        dict
            ``"part"`` (Eq. 23, or Eq. 28 with the Eq. 23 posterior as prior when a task
            is given), ``"grasp"`` (Eq. 30 over all the parts, ``top`` best only when
            given), ``"grasp_by_part"`` is not included (call :meth:`grasp_posterior`), and
            ``"object"`` (Eq. 32; empty when the KB knows no objects).
        """
        ids = self._primitive_ids(primitives)
        regions = self._regions(regions, len(ids))
        part = self.part_posterior(ids, regions, vertical)
        if task is not None:
            part = self.part_posterior_task(ids, regions, task, object_name,
                                            prior=list(part.values()))
        grasps = self.grasp_posterior(ids, task=task)
        if top is not None:
            grasps = dict(sorted(grasps.items(), key=lambda kv: -kv[1])[:top])
        objects = self.object_posterior(ids, regions) if self.derived.objects else {}
        return {"part": part, "grasp": grasps, "object": objects}

    # ------------------------------------------------------------------ Section 4.7

    def rebuild_inference(self) -> int:
        """Recompute the precomputed posteriors over the fixed vocabulary (Section 4.7).

        Stored queries: ``grasp|primitive`` (evidence ``q`` and ``q;task``, Eq. 30),
        ``primitive|grasp`` (``g``, Eq. 31), ``primitive|task`` (``task``, Eq. 28 over
        the 13 primitives), ``region|task,object`` (``task;object``, Eq. 28) and
        ``object|primitives`` (each known object's most frequent primitives, Eq. 32).

        Returns
        -------
        int
            Number of rows written.
        """
        with self.transaction():
            # built directly: an empty knowledge base stores its (flat) results too
            self._derived = d = self._build_derived()
            rows: list[tuple[str, str, str, float]] = []
            for qi, q in enumerate(PRIMITIVE_IDS):
                for task in (None, *TASKS):
                    post = inf.grasp_posterior(d.grasp_given_primitive, [qi],
                                               self.grasp_prior(task))
                    ev = q if task is None else f"{q};{task}"
                    rows += [("grasp|primitive", ev, g, p)
                             for g, p in zip(GRASP_IDS, post, strict=True)]
            for gi, g in enumerate(GRASP_IDS):
                post = inf.primitive_posterior(d.grasp_given_primitive, [gi])
                rows += [("primitive|grasp", g, q, p)
                         for q, p in zip(PRIMITIVE_IDS, post, strict=True)]
            for ti, task in enumerate(TASKS):
                lik, pri = inf.task_likelihood(d.task_primitive, ti)
                post = inf.part_posterior_task(lik, pri)
                rows += [("primitive|task", task, q, p)
                         for q, p in zip(PRIMITIVE_IDS, post, strict=True)]
                for obj, counts in d.region_counts.items():
                    seen = [i for i in range(len(REGIONS)) if counts[:, i].sum() > 0]
                    if not seen:
                        continue
                    lik, pri = inf.task_likelihood(counts[:, seen], ti)
                    post = inf.part_posterior_task(lik, pri)
                    rows += [("region|task,object", f"{task};{obj}", REGIONS[i], p)
                             for i, p in zip(seen, post, strict=True)]
            for _oi, obj in enumerate(d.objects):
                raw = self._query("SELECT region, primitive, count FROM component_counts "
                                  "WHERE object = ? AND count > 0 ORDER BY count DESC", (obj,))
                best: dict[str, str] = {}
                for region, prim, _ in raw:
                    best.setdefault(region, prim)
                order = [r for r in REGIONS if r in best]
                if not order:
                    continue
                post = inf.object_posterior(d.components, [REGIONS.index(r) for r in order],
                                            [PRIMITIVE_IDS.index(best[r]) for r in order])
                ev = ",".join(best[r] for r in order)
                rows += [("object|primitives", ev, o, p)
                         for o, p in zip(d.objects, post, strict=True)]
            self._con.execute("DELETE FROM inference_results")
            self._con.executemany("INSERT OR REPLACE INTO inference_results VALUES "
                                  "(?, ?, ?, ?)", [(a, b, c, float(p)) for a, b, c, p in rows])
        return len(rows)

    def precomputed(self, query: str, evidence: str) -> dict[str, float]:
        """A stored Section 4.7 result, e.g. ``precomputed("grasp|primitive", "cylinder")``.

        Raises
        ------
        KnowledgeBaseError
            Nothing stored for that query and evidence (rebuilt by every learn).
        """
        rows = self._query("SELECT state, probability FROM inference_results WHERE query = ? "
                           "AND evidence = ?", (query, evidence))
        if not rows:
            raise KnowledgeBaseError(
                f"no precomputed result for {query!r} given {evidence!r} in {self.path}; "
                "run `graspkb learn` to rebuild them")
        probs = self._numbers("inference_results", "probability", [r[1] for r in rows])
        return {r[0]: p for r, p in zip(rows, probs.tolist(), strict=True)}

