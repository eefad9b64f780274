"""The knowledge base: one SQLite file of counts, learned thresholds and provenance.

:class:`KnowledgeBase` opens a file (read-only or writable), writes it in transactions,
records what was counted exactly once, adds counts (:mod:`kb.schema` lists the tables) and
keeps the rank pool's outcomes and trials; its inference queries over the stored counts are
:class:`kb.queries.KnowledgeQueries`, which it mixes in.

Writes happen in one transaction (``BEGIN IMMEDIATE`` … ``COMMIT``, ``ROLLBACK`` on any
error), so a failed learn leaves the file byte-identical; the first write of a session runs
``PRAGMA quick_check`` and refuses a damaged file, and brings an older file up to the
current schema (:func:`kb.schema.upgrade_schema`). The bundled default knowledge base, and
a file the user may not write, open read-only (``mode=ro``). SQLite errors a user can cause
(a locked, read-only or damaged file) are raised as one-line :class:`KnowledgeBaseError`.

**Counted exactly once.** :meth:`KnowledgeBase.add_provenance` looks the file's ``(kind,
sha256)`` up and inserts its row inside the caller's write transaction; ``BEGIN IMMEDIATE``
takes the write lock first, so two processes feeding the same file are serialised and the
second finds the first's row and rolls its whole write back (:class:`AlreadyCountedError`).
A UNIQUE index on ``provenance (kind, sha256, recount)`` backs that up in the file itself.
Writers queue for the lock up to ``_WRITER_TURNS`` busy timeouts (60 s), so concurrent
writers on different files all commit rather than time out under load.
A forced re-count (``--force``) is a row of its own with the next ``recount`` number (0 =
the first count, 1, 2, … each forced one), so the provenance says how often a file was
counted.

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
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import constants
from . import schema as sch
from .database import (
    AlreadyCountedError,
    HotJournal,
    KnowledgeBaseError,
    check_kb_file,
    connect,
    damaged_error,
    locked_error,
    recovered_connection,
    sqlite_error,
    unwritable_error,
)
from .paths import default_kb_path
from .queries import KnowledgeQueries
from .schema import COUNT_TABLES, SCHEMA_VERSION
from .trials import RankPoolRecords, check_success, check_trial_features, trial_arrays

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

# (COUNT_TABLES, SCHEMA_VERSION and the trial checks are kb.schema's and kb.trials'; they
# stay importable from here, where callers found them.)
__all__ = ["KnowledgeBase", "KnowledgeBaseError", "AlreadyCountedError", "SCHEMA_VERSION",
           "COUNT_TABLES", "trial_arrays", "default_kb_path", "resolve_kb_path",
           "check_success", "check_trial_features"]

logger = logging.getLogger(__name__)

# A writer waits for the write lock up to this many busy timeouts (KB_BUSY_TIMEOUT each):
# writers queue for the one lock, each holding it for one short transaction.
_WRITER_TURNS = 12


def _may_write(path: Path) -> bool:
    """Whether the user may write ``path`` and its folder (SQLite writes its journal beside
    the file); False on a read-only mount, even for root."""
    return os.access(path, os.W_OK) and os.access(path.absolute().parent, os.W_OK)


def resolve_kb_path(path: str | Path | None, *, write: bool = False) -> tuple[Path, bool]:
    """The file a ``--kb`` value names, and whether it is the bundled default.

    Parameters
    ----------
    path : str or Path, optional
        The ``--kb`` value. ``None`` and ``"default"`` are the bundled knowledge base (a
        file of yours called ``default`` is ``./default``).
    write : bool
        The caller will write it, and the bundled one is refused (it ships inside the
        package and is never written).

    Returns
    -------
    path : Path
        The knowledge-base file.
    bundled : bool
        Whether it is the bundled default.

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


class KnowledgeBase(RankPoolRecords, KnowledgeQueries):
    """A graspkb knowledge base stored in one SQLite file.

    Open with :meth:`open`; use as a context manager or call :meth:`close`. The inference
    queries (:meth:`infer`, :meth:`grasp_posterior`, …) are those of
    :class:`kb.queries.KnowledgeQueries`.

    Parameters
    ----------
    connection : sqlite3.Connection
        An open connection to the file (autocommit mode).
    path : Path
        The file.
    readonly : bool
        Whether writes are refused.
    """

    def __init__(self, connection: sqlite3.Connection, path: Path, readonly: bool) -> None:
        self._con = connection
        self.path = path
        self.readonly = readonly
        self._depth = 0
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

        Returns
        -------
        KnowledgeBase
            Open; read-only for the bundled default and a file the user may not write.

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
        exists = check_kb_file(path, create, write)
        # A file the user may not write, e.g. on a read-only mount: open it read-only; a
        # write then says why.
        unwritable = exists and not readonly and not _may_write(path)
        readonly = readonly or unwritable
        con = connect(path, "ro" if readonly else "rwc", exists)
        kb = cls(con, path, readonly)
        kb._unwritable = unwritable
        try:
            if write:
                kb.check_writable()
            if not exists:
                kb._upgraded = True  # a new file has the current schema
                kb._create_schema()
            kb._check_schema()
        except BaseException:
            if kb._con is not None:
                kb._con.close()
            raise
        return kb

    def _create_schema(self) -> None:
        with self.transaction():
            sch.create_schema(self._con)

    def _check_schema(self) -> None:
        """Check the file's schema version; a read-only open that meets a hot journal
        recovers it (see the module docstring) and checks again."""
        try:
            sch.check_version(self._con, self.path, self.readonly)
        except HotJournal:
            self._con.close()
            self._con = recovered_connection(self.path, _may_write(self.path))
            try:
                sch.check_version(self._con, self.path, self.readonly)
            except HotJournal:  # another crash in between: say so, do not loop
                raise KnowledgeBaseError(
                    f"knowledge base {self.path} keeps a journal of an interrupted write; "
                    "run a writing command on it, or restore a copy") from None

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
                    waited = constants.KB_BUSY_TIMEOUT * _WRITER_TURNS
                    raise locked_error(self.path, waited) from None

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

    def fetch(self, sql: str, params: Sequence[Any] = ()) -> list[tuple]:
        """The rows of one read.

        Parameters
        ----------
        sql : str
            One SQL statement.
        params : sequence
            The values of its ``?`` placeholders.

        Returns
        -------
        list of tuple
            Every row.

        Raises
        ------
        KnowledgeBaseError
            The knowledge base is closed, or SQLite raised an error a user can cause (a
            missing table, a locked or damaged file; :func:`kb.database.sqlite_error`).
        """
        if self._con is None:
            raise KnowledgeBaseError("the knowledge base is closed")
        try:
            return self._con.execute(sql, params).fetchall()
        except sqlite3.DatabaseError as exc:
            err = sqlite_error(self.path, exc, writing=self._depth > 0)
            if err is exc:
                raise
            raise err from None

    def check_writable(self) -> None:
        """Raise the one-line :class:`KnowledgeBaseError` a write would raise when this
        knowledge base cannot be written (opened read-only, or a file or folder the user may
        not write), before long work whose result would then be lost."""
        if self._unwritable:
            raise unwritable_error(self.path)
        if self.readonly:
            raise KnowledgeBaseError(
                f"knowledge base {self.path} is read-only (the bundled default is); copy it "
                "to a file of yours or pass --kb KB.sqlite")

    @contextlib.contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """One write transaction (``BEGIN IMMEDIATE`` … ``COMMIT``); nested calls join it.

        Any exception rolls the whole transaction back, leaving the file as it was. The
        session's first one checks the file (``PRAGMA quick_check``) and upgrades an older
        schema (:func:`kb.schema.upgrade_schema`); every one drops the cached reads.

        Yields
        ------
        sqlite3.Connection
            The connection, to write through.

        Raises
        ------
        KnowledgeBaseError
            Read-only, closed, locked, damaged, or an SQLite error a user can cause.
        """
        self.check_writable()
        if self._con is None:
            raise KnowledgeBaseError("the knowledge base is closed")
        if self._depth:
            self._depth += 1
            try:
                yield self._con
            finally:
                self._depth -= 1
            return
        try:
            self._begin_write()
            if not self._checked:
                self._quick_check()
        except sqlite3.DatabaseError as exc:
            self._rollback()
            err = sqlite_error(self.path, exc, writing=True)
            if err is exc:
                raise
            raise err from None
        self._depth = 1
        upgrading = not self._upgraded
        try:
            if upgrading:
                sch.upgrade_schema(self._con, self.path)
            yield self._con
            self._con.execute("COMMIT")
            self._upgraded = self._upgraded or upgrading
        except BaseException as exc:
            self._rollback()
            if isinstance(exc, sqlite3.DatabaseError):
                err = sqlite_error(self.path, exc, writing=True)
                if err is not exc:
                    raise err from None
            raise
        finally:
            self._depth = 0
            self.forget_trials()
            self.forget_derived()

    def _quick_check(self) -> None:
        """Refuse to write into a damaged file (a write could succeed and spread the
        damage): PRAGMA quick_check, once a session, costs ~5 ms on the 1 MB bundled KB; it
        raises on some damage and reports the rest as rows."""
        rows = self._con.execute("PRAGMA quick_check(1)").fetchall()
        if rows != [("ok",)]:
            logger.debug("%s: PRAGMA quick_check: %s", self.path, rows)
            self._con.execute("ROLLBACK")
            raise damaged_error(self.path, "database disk image is malformed")
        self._checked = True

    def _rollback(self) -> None:
        """Roll back an open transaction (SQLite may have rolled it back itself)."""
        if self._con is not None and self._con.in_transaction:
            with contextlib.suppress(sqlite3.Error):
                self._con.execute("ROLLBACK")

    # ------------------------------------------------------------------ tables

    def tables(self) -> list[str]:
        """Names of the tables and views, in schema order.

        Returns
        -------
        list of str
        """
        rows = self.fetch("SELECT name FROM sqlite_master WHERE type IN ('table', 'view') "
                           "AND name NOT LIKE 'sqlite_%' ORDER BY rowid")
        return [r[0] for r in rows]

    def table(self, name: str) -> pd.DataFrame:
        """One table (or view) as a DataFrame.

        Parameters
        ----------
        name : str
            The table (:meth:`tables`).

        Returns
        -------
        DataFrame
            Every row, with the table's columns.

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
            err = sqlite_error(self.path, exc)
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
        sql, rows = sch.count_rows(table, frame)
        if not rows:
            return
        with self.transaction():
            self._con.executemany(sql, rows)
            sch.fill_object_states(self._con, table, frame)

    def set_meta(self, key: str, value: Any) -> None:
        """Store a JSON-serialisable value under ``key`` (replaces), in a write transaction.

        Parameters
        ----------
        key : str
            The ``meta`` key.
        value : object
            Anything :func:`json.dumps` takes.
        """
        with self.transaction():
            self._con.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                              (key, json.dumps(value)))

    def meta(self, key: str, default: Any = None) -> Any:
        """A value stored by :meth:`set_meta`.

        Parameters
        ----------
        key : str
            The ``meta`` key.
        default : object
            Returned when nothing is stored under ``key``.

        Returns
        -------
        object
            The decoded JSON value, or ``default``.
        """
        rows = self.fetch("SELECT value FROM meta WHERE key = ?", (key,))
        return json.loads(rows[0][0]) if rows else default

    # ------------------------------------------------------------------ provenance

    def has_log(self, sha256: str, kind: str | None = None) -> bool:
        """Whether a file with this SHA-256 was learned (of ``kind``, when given) already.

        Parameters
        ----------
        sha256 : str
            The file's SHA-256, hex.
        kind : str, optional
            ``log``, ``questionnaire``, ``practice``, ``feedback``, …; None for any.

        Returns
        -------
        bool
        """
        return self.provenance_of(sha256, kind) is not None

    def provenance_of(self, sha256: str, kind: str | None = None) -> dict[str, Any] | None:
        """The first provenance row of the file with this SHA-256.

        Parameters
        ----------
        sha256 : str
            The file's SHA-256, hex.
        kind : str, optional
            Only rows of this kind; None for any.

        Returns
        -------
        dict or None
            ``kind, file, sha256, rows, trials, trials_used, learned_at``; None if never
            learned.
        """
        cols = ("kind", "file", "sha256", "rows", "trials", "trials_used", "learned_at")
        where, params = "sha256 = ?", [sha256]
        if kind is not None:
            where, params = where + " AND kind = ?", [*params, kind]
        rows = self.fetch(f"SELECT {', '.join(cols)} FROM provenance WHERE {where} "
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

    # ------------------------------------------------------------------ Section 4.7

    def replace_inference_results(self, rows: Sequence[tuple[str, str, str, float]]) -> None:
        """Replace the stored precomputed posteriors (``inference_results``).

        Parameters
        ----------
        rows : sequence of (str, str, str, float)
            ``query, evidence, state, probability`` rows
            (:meth:`kb.queries.KnowledgeQueries.rebuild_inference`).
        """
        with self.transaction():
            self._con.execute("DELETE FROM inference_results")
            self._con.executemany("INSERT OR REPLACE INTO inference_results VALUES "
                                  "(?, ?, ?, ?)", [(a, b, c, float(p)) for a, b, c, p in rows])
