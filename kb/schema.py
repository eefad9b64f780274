"""The knowledge base's SQLite schema: its tables, their SQL, new files and older ones.

Everything learned is stored as **counts** (or sums, for the grasp-feature moments) so that
learning more logs adds up exactly and smoothing stays exact; probabilities are derived on
read (:mod:`kb.tables`, :mod:`kb.inference`). The schema (version :data:`SCHEMA_VERSION`):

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

An older file is read as it is and brought up to date by :func:`upgrade_schema` inside its
first write transaction (so a read, or a failed write, leaves it byte-identical). A file
from before version 3 gains the provenance's ``recount`` and its UNIQUE index; rows it
already holds twice (counted twice by the old race, or forced) are kept and numbered as
re-counts in ``id`` order: their counts are in the tables and cannot be told apart any
more, so deleting rows would only hide a double count (a warning names how many).
"""

from __future__ import annotations

import logging
import sqlite3
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import constants
from .database import (
    HotJournal,
    KnowledgeBaseError,
    Query,
    damaged_error,
    is_damage,
    is_hot_journal_error,
    journal_path,
    locked_error,
)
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

__all__ = ["SCHEMA_VERSION", "OLDEST_READABLE", "CountTable", "COUNT_TABLES", "TRIAL_KEYS",
           "TRIAL_TEXT", "TRIALS_SQL", "PROVENANCE_ONCE_SQL", "count_table_sql", "schema_sql",
           "canonical", "has_table", "has_column", "create_schema", "upgrade_schema",
           "check_version", "count_rows", "fill_object_states"]

logger = logging.getLogger(__name__)

# 2: the counted rank pool is kept per hand; 3: provenance has ``recount`` and is unique
# per (kind, sha256, recount)
SCHEMA_VERSION = 3
OLDEST_READABLE = 1  # 1: without it, read as the right hand's, upgraded with the first write


@dataclass(frozen=True)
class CountTable:
    """An additive table: rows with equal ``keys`` add their ``values`` up.

    Attributes
    ----------
    keys : tuple of str
        The key columns (the primary key).
    values : tuple of str
        The value columns.
    integer : bool
        The values are non-negative integer counts (else real sums).
    """

    keys: tuple[str, ...]
    values: tuple[str, ...]
    integer: bool = True


# Additive tables: `KnowledgeBase.add_counts` adds the value columns of rows with equal keys.
COUNT_TABLES: dict[str, CountTable] = {
    "pair_counts": CountTable(("primitive", "other"), ("count",)),
    "region_counts": CountTable(("task", "object", "region"), ("count",)),
    "task_primitive_counts": CountTable(("task", "primitive"), ("count",)),
    "grasp_primitive_counts": CountTable(("primitive", "grasp"), ("count",)),
    "grasp_task_counts": CountTable(("task", "grasp"), ("count",)),
    "component_counts": CountTable(("object", "region", "primitive"), ("count",)),
    "rank_pool": CountTable(("primitive", "grasp", "approach", "task", "hand"),
                            ("successes", "failures")),
    "grasp_feature_counts": CountTable(("grasp",), ("n", "dv_sum"), integer=False),
    "grasp_feature_sums": CountTable(("grasp", "feature"), ("value",), integer=False),
    "grasp_feature_products": CountTable(("grasp", "i", "j"), ("value",), integer=False),
}

_KEY_TYPES = {"feature": "INTEGER", "i": "INTEGER", "j": "INTEGER"}

# what makes every count exactly-once (see kb.store)
PROVENANCE_ONCE_SQL = ("CREATE UNIQUE INDEX provenance_once ON provenance "
                       "(kind, sha256, recount)")

# the key columns of rank_pool_trials, in table order
TRIAL_KEYS = ("object", "source", "primitive", "grasp", "approach", "task", "hand")
# the text columns of the array form of the trials (kb.trials.trial_arrays)
TRIAL_TEXT = ("grasp", "approach", "primitive", "task", "object", "source", "hand")

TRIALS_SQL = (
    "CREATE TABLE rank_pool_trials (id INTEGER PRIMARY KEY AUTOINCREMENT, "
    + ", ".join(f"{k} TEXT NOT NULL" for k in TRIAL_KEYS) + ", "
    + ", ".join(f"{f} REAL NOT NULL" for f in constants.RANK_POOL_FEATURES)
    + ", success INTEGER NOT NULL)")


def count_table_sql(name: str, spec: CountTable) -> str:
    """The ``CREATE TABLE`` statement of a count table.

    Parameters
    ----------
    name : str
        The table's name.
    spec : CountTable
        Its key and value columns.

    Returns
    -------
    str
        One statement, without the closing ``;``.
    """
    cols = [f"{k} {_KEY_TYPES.get(k, 'TEXT')} NOT NULL" for k in spec.keys]
    vtype = "INTEGER" if spec.integer else "REAL"
    cols += [f"{v} {vtype} NOT NULL DEFAULT 0" for v in spec.values]
    return f"CREATE TABLE {name} ({', '.join(cols)}, PRIMARY KEY ({', '.join(spec.keys)}))"


def schema_sql() -> str:
    """The statements that make the current schema, joined by ``";\\n"``.

    Returns
    -------
    str
        The tables, the ``psi_thresholds`` view and the provenance index, in schema order.
    """
    parts = [
        "CREATE TABLE schema_version (version INTEGER NOT NULL);",
        "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);",
    ]
    for name, spec in COUNT_TABLES.items():
        parts.append(count_table_sql(name, spec) + ";")
    parts += [
        "CREATE VIEW psi_thresholds AS SELECT grasp, dv_sum / n AS psi, n "
        "FROM grasp_feature_counts WHERE n > 0;",
        "CREATE TABLE provenance (id INTEGER PRIMARY KEY AUTOINCREMENT, kind TEXT NOT NULL, "
        "file TEXT NOT NULL, sha256 TEXT NOT NULL, rows INTEGER NOT NULL, "
        "trials INTEGER NOT NULL, trials_used INTEGER NOT NULL, learned_at TEXT NOT NULL, "
        "recount INTEGER NOT NULL DEFAULT 0);",
        PROVENANCE_ONCE_SQL + ";",
        "CREATE TABLE inference_results (query TEXT NOT NULL, evidence TEXT NOT NULL, "
        "state TEXT NOT NULL, probability REAL NOT NULL, "
        "PRIMARY KEY (query, evidence, state));",
        TRIALS_SQL + ";",
    ]
    return "\n".join(parts).rstrip(";")


def canonical(column: str) -> Callable[[Any], str] | None:
    """The validator and normaliser of a key column holding vocabulary names.

    Parameters
    ----------
    column : str
        A key column (``primitive``, ``other``, ``grasp``, ``task``, ``region``,
        ``approach``, ``hand``, …).

    Returns
    -------
    callable or None
        Name -> canonical id (``ValueError`` for an unknown name); None for a column
        of free names (``object``) or numbers.
    """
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


def _rows(con: sqlite3.Connection) -> Query:
    return lambda sql, params=(): con.execute(sql, params).fetchall()


def has_table(query: Query, name: str) -> bool:
    """Whether the file has a table (or view) ``name``.

    Parameters
    ----------
    query : callable
        ``(sql, params) -> rows`` on the file (e.g. ``KnowledgeBase.fetch``).
    name : str
        The table.

    Returns
    -------
    bool
    """
    return bool(query("SELECT 1 FROM sqlite_master WHERE name = ?", (name,)))


def has_column(query: Query, table: str, column: str) -> bool:
    """Whether ``table`` has ``column`` (older files lack some).

    Parameters
    ----------
    query : callable
        ``(sql, params) -> rows`` on the file (e.g. ``KnowledgeBase.fetch``).
    table, column : str
        The table and the column.

    Returns
    -------
    bool
    """
    return any(row[1] == column for row in query(f"PRAGMA table_info({table})"))


def create_schema(con: sqlite3.Connection) -> None:
    """Make the current schema in an empty file, inside the caller's write transaction.

    The histograms of the fixed vocabulary are filled with every state at count 0 (every
    primitive, grasp type and task present).

    Parameters
    ----------
    con : sqlite3.Connection
        A connection inside ``BEGIN IMMEDIATE``.
    """
    # executescript would COMMIT first; run the statements one by one instead.
    for statement in schema_sql().split(";\n"):
        con.execute(statement)
    con.execute("INSERT INTO schema_version VALUES (?)", (SCHEMA_VERSION,))
    con.executemany("INSERT INTO pair_counts VALUES (?, ?, 0)",
                    [(a, b) for a in PRIMITIVE_IDS for b in PRIMITIVE_IDS])
    con.executemany("INSERT INTO grasp_primitive_counts VALUES (?, ?, 0)",
                    [(q, g) for q in PRIMITIVE_IDS for g in GRASP_IDS])
    con.executemany("INSERT INTO grasp_task_counts VALUES (?, ?, 0)",
                    [(t, g) for t in TASKS for g in GRASP_IDS])
    con.executemany("INSERT INTO task_primitive_counts VALUES (?, ?, 0)",
                    [(t, q) for t in TASKS for q in PRIMITIVE_IDS])


def upgrade_schema(con: sqlite3.Connection, path: Path) -> None:
    """Bring an older file up to the current schema, inside its first write transaction.

    The upgrade commits with that write or rolls back with it: a read, or a failed write,
    leaves an older file byte-identical (its reads already cope with the older layout).

    Parameters
    ----------
    con : sqlite3.Connection
        A connection inside ``BEGIN IMMEDIATE``.
    path : Path
        The file (named by the warning about rows counted twice).
    """
    _add_trials_table(con)
    _add_rank_pool_hand(con)
    _add_provenance_once(con, path)
    con.execute("UPDATE schema_version SET version = ? WHERE version < ?",
                (SCHEMA_VERSION, SCHEMA_VERSION))


def _add_provenance_once(con: sqlite3.Connection, path: Path) -> None:
    """Give a file from before version 3 the provenance's ``recount`` column and its
    UNIQUE index on ``(kind, sha256, recount)``. Rows it holds twice (the old race
    counted a file twice, or ``--force`` did) are kept and numbered 1, 2, … in ``id``
    order: their counts are in the tables, so they are re-counts the provenance must
    keep showing, not rows to drop."""
    if not has_table(_rows(con), "provenance"):
        return  # (a damaged file without it says so when it is read)
    if not has_column(_rows(con), "provenance", "recount"):
        con.execute("ALTER TABLE provenance ADD COLUMN recount INTEGER NOT NULL DEFAULT 0")
        total = con.execute(
            "UPDATE provenance SET recount = (SELECT COUNT(*) FROM provenance AS p "
            "WHERE p.kind = provenance.kind AND p.sha256 = provenance.sha256 "
            "AND p.id < provenance.id)").rowcount
        n = con.execute("SELECT COUNT(*) FROM provenance WHERE recount > 0").fetchone()[0]
        if n:
            logger.warning("%s: %d of %d provenance rows count a file again that was "
                           "already counted; kept as re-counts (see `graspkb kb show %s "
                           "provenance`)", path, n, total, path)
    con.execute(PROVENANCE_ONCE_SQL.replace("INDEX", "INDEX IF NOT EXISTS", 1))


def _add_trials_table(con: sqlite3.Connection) -> None:
    """Add ``rank_pool_trials`` to a file written before it existed, and its ``hand``
    column to one written before trials recorded the hand (every earlier trial was the
    right hand's)."""
    if not has_table(_rows(con), "rank_pool_trials"):
        con.execute(TRIALS_SQL)
    elif not has_column(_rows(con), "rank_pool_trials", "hand"):
        con.execute("ALTER TABLE rank_pool_trials ADD COLUMN hand TEXT NOT NULL "
                    "DEFAULT 'right'")


def _add_rank_pool_hand(con: sqlite3.Connection) -> None:
    """Rebuild a version-1 file's counted rank pool with the ``hand`` key (every
    earlier outcome the right hand's). SQLite cannot change a primary key in place: the
    table is copied."""
    query = _rows(con)
    if not has_table(query, "rank_pool") or has_column(query, "rank_pool", "hand"):
        return  # (a damaged file without it says so when it is read)
    spec = COUNT_TABLES["rank_pool"]
    old = ", ".join(k for k in spec.keys if k != "hand")
    values = ", ".join(spec.values)
    con.execute("ALTER TABLE rank_pool RENAME TO rank_pool_v1")
    con.execute(count_table_sql("rank_pool", spec))
    con.execute(f"INSERT INTO rank_pool ({old}, hand, {values}) "
                f"SELECT {old}, 'right', {values} FROM rank_pool_v1")
    con.execute("DROP TABLE rank_pool_v1")


def check_version(con: sqlite3.Connection, path: Path, readonly: bool) -> None:
    """Check that ``path`` is a graspkb knowledge base of a schema this graspkb reads.

    Parameters
    ----------
    con : sqlite3.Connection
        A fresh connection to the file (its first read).
    path : Path
        The file (named by the errors).
    readonly : bool
        The connection is read-only (it may meet a hot journal it cannot roll back).

    Raises
    ------
    HotJournal
        ``readonly`` and a hot journal beside the file: recover it and check again.
    KnowledgeBaseError
        Not a graspkb knowledge base, locked, damaged, an empty ``schema_version``, or a
        schema newer than :data:`SCHEMA_VERSION` or older than :data:`OLDEST_READABLE`.
    """
    try:
        row = con.execute("SELECT version FROM schema_version").fetchone()
    except sqlite3.DatabaseError as exc:
        msg = str(exc)
        if readonly and is_hot_journal_error(exc) and journal_path(path).exists():
            raise HotJournal() from None
        if "no such table" in msg:
            raise KnowledgeBaseError(
                f"{path} is an SQLite file but not a graspkb knowledge base (no "
                "schema_version table); build one with `graspkb learn`") from None
        if "locked" in msg:
            raise locked_error(path) from None
        if is_damage(exc):
            raise damaged_error(path, exc) from None
        raise KnowledgeBaseError(f"{path} is not a usable SQLite file ({msg}); "
                                 "pass a .sqlite written by `graspkb learn`") from None
    if row is None:
        raise KnowledgeBaseError(f"{path} has an empty schema_version table; "
                                 "rebuild it with `graspkb learn`")
    version = int(row[0])
    if version > SCHEMA_VERSION:
        raise KnowledgeBaseError(
            f"knowledge base {path} has schema version {version}, newer than this "
            f"graspkb reads ({SCHEMA_VERSION}); upgrade graspkb")
    if version < OLDEST_READABLE:
        raise KnowledgeBaseError(
            f"knowledge base {path} has old schema version {version} (this graspkb "
            f"reads {OLDEST_READABLE}-{SCHEMA_VERSION}); rebuild it with `graspkb learn`")


def count_rows(table: str, frame: pd.DataFrame) -> tuple[str, list[tuple]]:
    """The upsert statement and checked rows that add ``frame`` to a count table.

    Parameters
    ----------
    table : str
        One of :data:`COUNT_TABLES`.
    frame : DataFrame
        The table's key columns (vocabulary names are validated and made canonical)
        and value columns (non-negative integers for counts), one row per key.

    Returns
    -------
    sql : str
        ``INSERT … ON CONFLICT DO UPDATE`` adding the values of equal keys.
    rows : list of tuple
        Keys then values, for ``executemany``; empty for an empty frame.

    Raises
    ------
    KnowledgeBaseError
        Unknown table, missing columns, unknown names, empty object names, non-finite
        values or counts that are not non-negative integers.
    """
    spec = COUNT_TABLES.get(table)
    if spec is None:
        raise KnowledgeBaseError(f"{table!r} is not a count table; count tables: "
                                 f"{', '.join(COUNT_TABLES)}")
    missing = [c for c in (*spec.keys, *spec.values) if c not in frame.columns]
    if missing:
        raise KnowledgeBaseError(f"rows for {table} lack columns {', '.join(missing)}")
    keys = ", ".join(spec.keys)
    cols = ", ".join((*spec.keys, *spec.values))
    marks = ", ".join("?" * (len(spec.keys) + len(spec.values)))
    updates = ", ".join(f"{v} = {v} + excluded.{v}" for v in spec.values)
    sql = (f"INSERT INTO {table} ({cols}) VALUES ({marks}) "
           f"ON CONFLICT ({keys}) DO UPDATE SET {updates}")
    if len(frame) == 0:
        return sql, []
    frame = _canonical_keys(table, spec, frame.loc[:, [*spec.keys, *spec.values]].copy())
    values = frame.loc[:, list(spec.values)].to_numpy(dtype=np.float64)
    if not np.all(np.isfinite(values)):
        raise KnowledgeBaseError(f"{table}: values must be finite")
    if spec.integer:
        if np.any(values < 0) or np.any(values != np.round(values)):
            raise KnowledgeBaseError(f"{table}: counts must be non-negative integers")
    key_rows = frame.loc[:, list(spec.keys)].astype(object).to_numpy().tolist()
    cast = int if spec.integer else float
    rows = [(*[int(k) if isinstance(k, (np.integer,)) else k for k in kr],
             *[cast(v) for v in vr]) for kr, vr in zip(key_rows, values.tolist(), strict=True)]
    return sql, rows


def _canonical_keys(table: str, spec: CountTable, frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` (a copy) with its vocabulary keys checked and made canonical, and its
    object names checked non-empty."""
    for key in spec.keys:
        check = canonical(key)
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
    return frame


def fill_object_states(con: sqlite3.Connection, table: str, frame: pd.DataFrame) -> None:
    """Make every task × region (or region × primitive) of the objects counted present.

    Parameters
    ----------
    con : sqlite3.Connection
        A connection inside the write transaction that added the counts.
    table : str
        The count table written; only ``region_counts`` and ``component_counts`` are
        filled (the others are complete from :func:`create_schema`).
    frame : DataFrame
        The rows just counted (their ``object`` column names the objects).
    """
    if table == "region_counts":
        objects = frame["object"].unique().tolist()
        con.executemany("INSERT OR IGNORE INTO region_counts VALUES (?, ?, ?, 0)",
                        [(t, o, r) for o in objects for t in TASKS for r in REGIONS])
    elif table == "component_counts":
        objects = frame["object"].unique().tolist()
        con.executemany("INSERT OR IGNORE INTO component_counts VALUES (?, ?, ?, 0)",
                        [(o, r, q) for o in objects for r in REGIONS for q in PRIMITIVE_IDS])
