"""The SQLite side of a knowledge-base file: its one-line errors, connecting, hot journals.

What every other knowledge-base module needs from SQLite and nothing of graspkb's tables:
:class:`KnowledgeBaseError` (and :class:`AlreadyCountedError`), the translation of the
SQLite errors a user can cause (a locked, read-only or damaged file) into one line naming
the file and the fix (:func:`sqlite_error`), opening a connection (:func:`connect`), the
in-memory copy a read-only open rolls a hot journal back in (:func:`rolled_back_copy`; the
states of a file are told in :mod:`kb.store`), and the type checks of values read for
inference (:func:`checked_numbers`, :func:`key_index`), done while the arrays are built at
no extra query.
"""

from __future__ import annotations

import logging
import sqlite3
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import constants

logger = logging.getLogger(__name__)

__all__ = ["KnowledgeBaseError", "AlreadyCountedError", "HotJournal", "SQLITE_MAGIC",
           "check_kb_file", "connect", "recovered_connection", "is_damage", "journal_path",
           "is_hot_journal_error", "rolled_back_copy",
           "locked_error", "unwritable_error", "damaged_error", "sqlite_error",
           "checked_numbers", "key_index", "Query"]

# a read on a knowledge base: (sql, params=()) -> its rows (e.g. KnowledgeBase.fetch)
Query = Callable[..., list[tuple]]

SQLITE_MAGIC = b"SQLite format 3\x00"  # the first 16 bytes of every SQLite file
_SQLITE_READONLY_ROLLBACK = 776  # sqlite3.SQLITE_READONLY_ROLLBACK (Python >= 3.11)
_NUMBERS_OK = object()  # checked_numbers: no value that is not a number


class KnowledgeBaseError(ValueError):
    """A knowledge-base file that cannot be used (not SQLite, newer schema, locked, …)."""


class AlreadyCountedError(KnowledgeBaseError):
    """The file was already counted into this knowledge base (and no re-count was asked)."""


class HotJournal(Exception):
    """A read-only open met a hot journal (recovered by ``KnowledgeBase.open``)."""


def connect(path: Path, mode: str, exists: bool = True) -> sqlite3.Connection:
    """A connection to the knowledge base ``path`` in autocommit mode.

    Parameters
    ----------
    path : Path
        The SQLite file.
    mode : str
        SQLite's URI ``mode``: ``"ro"``, ``"rw"`` or ``"rwc"`` (create).
    exists : bool
        Whether the file exists (names the failed action ``open`` or ``create``).

    Returns
    -------
    sqlite3.Connection
        Waiting :data:`kb.constants.KB_BUSY_TIMEOUT` seconds for a lock.

    Raises
    ------
    KnowledgeBaseError
        SQLite cannot open (or create) the file, e.g. ``/proc/kb.sqlite``.
    """
    uri = f"{path.resolve().as_uri()}?mode={mode}"
    try:
        return sqlite3.connect(uri, uri=True, timeout=constants.KB_BUSY_TIMEOUT,
                               isolation_level=None, check_same_thread=False)
    except sqlite3.Error as exc:  # e.g. /proc/kb.sqlite: "unable to open database file"
        verb = "open" if exists else "create"
        raise KnowledgeBaseError(f"cannot {verb} knowledge base {path} ({exc}); pick a "
                                 "file in a writable folder") from None


def is_damage(exc: sqlite3.Error) -> bool:
    """Whether an SQLite error says the file's content is damaged.

    Parameters
    ----------
    exc : sqlite3.Error
        The error SQLite raised.

    Returns
    -------
    bool
        SQLITE_CORRUPT or SQLITE_NOTADB: a plain ``DatabaseError``, not one of its
        subclasses (a constraint, a bad statement, …).
    """
    msg = str(exc)
    return (type(exc) is sqlite3.DatabaseError or "malformed" in msg
            or "file is not a database" in msg)


def journal_path(path: Path) -> Path:
    """The rollback journal SQLite keeps beside ``path`` during a write.

    Parameters
    ----------
    path : Path
        The SQLite file.

    Returns
    -------
    Path
        ``path`` with ``-journal`` appended to its name.
    """
    return path.with_name(path.name + "-journal")


def is_hot_journal_error(exc: sqlite3.Error) -> bool:
    """Whether a read-only connection met a hot journal it may not roll back.

    Parameters
    ----------
    exc : sqlite3.Error
        The error of the connection's first read.

    Returns
    -------
    bool
        SQLITE_READONLY_ROLLBACK (or its message on an older SQLite).
    """
    return (getattr(exc, "sqlite_errorcode", None) == _SQLITE_READONLY_ROLLBACK
            or "attempt to write a readonly database" in str(exc))


def rolled_back_copy(path: Path) -> sqlite3.Connection:
    """An in-memory copy of ``path`` with its hot journal rolled back.

    For a file the user may not write: the file and journal are copied to a temporary
    folder, a read-write connection there rolls the journal back, and the result is copied
    into memory; ``path`` is left untouched.

    Parameters
    ----------
    path : Path
        The SQLite file, with its hot journal (:func:`journal_path`) beside it.

    Returns
    -------
    sqlite3.Connection
        An in-memory database holding the last committed state.

    Raises
    ------
    OSError, sqlite3.Error
        The copy or the rollback failed (the caller says so in one line).
    """
    import shutil
    import tempfile

    with tempfile.TemporaryDirectory(prefix="graspkb-kb-") as tmp:
        copy = Path(tmp) / path.name
        shutil.copyfile(path, copy)
        shutil.copyfile(journal_path(path), journal_path(copy))
        disk = sqlite3.connect(copy, isolation_level=None)
        try:
            disk.execute("SELECT COUNT(*) FROM sqlite_master").fetchall()  # rolls back
            mem = sqlite3.connect(":memory:", isolation_level=None, check_same_thread=False)
            disk.backup(mem)
        finally:
            disk.close()
    return mem


def locked_error(path: Path, waited: float | None = None) -> KnowledgeBaseError:
    """The error of a knowledge base another process holds locked.

    Parameters
    ----------
    path : Path
        The knowledge base.
    waited : float, optional
        Seconds waited for the lock; default :data:`kb.constants.KB_BUSY_TIMEOUT`.

    Returns
    -------
    KnowledgeBaseError
        One line saying to wait and retry.
    """
    waited = constants.KB_BUSY_TIMEOUT if waited is None else waited
    return KnowledgeBaseError(
        f"knowledge base {path} is locked by another process (waited "
        f"{waited:g} s); wait for it to finish and retry")


def unwritable_error(path: Path) -> KnowledgeBaseError:
    """The error of a write into a file or folder the user may not write.

    Parameters
    ----------
    path : Path
        The knowledge base.

    Returns
    -------
    KnowledgeBaseError
        One line saying to copy it somewhere writable.
    """
    return KnowledgeBaseError(
        f"knowledge base {path} cannot be written (read-only file or folder); copy "
        "it somewhere writable")


def damaged_error(path: Path, detail: object) -> KnowledgeBaseError:
    """The error of a damaged knowledge-base file.

    Parameters
    ----------
    path : Path
        The knowledge base.
    detail : object
        What SQLite said (shown in parentheses).

    Returns
    -------
    KnowledgeBaseError
        One line saying to rebuild or restore it.
    """
    return KnowledgeBaseError(
        f"knowledge base {path} is damaged ({detail}); rebuild it with `graspkb "
        "learn` or restore a copy")


def sqlite_error(path: Path, exc: sqlite3.Error, writing: bool = False) -> Exception:
    """The one-line :class:`KnowledgeBaseError` of an SQLite error a user can cause.

    Parameters
    ----------
    path : Path
        The knowledge base.
    exc : sqlite3.Error
        The error SQLite raised.
    writing : bool
        Raised inside a write (a folder that refuses the journal is then unwritable).

    Returns
    -------
    Exception
        The one-line error of a missing table, a locked, read-only or damaged file or a
        failed disk; ``exc`` itself for anything else (a bug, to be raised as it is).
    """
    msg = str(exc)
    if "no such table" in msg:
        table = msg.split(":")[-1].strip()
        return KnowledgeBaseError(
            f"knowledge base {path} has no table {table!r} (damaged or not made by "
            "graspkb); rebuild it with `graspkb learn`")
    if "locked" in msg or "busy" in msg:
        return locked_error(path)
    # a read-only file, or (the journal cannot be made) a read-only folder
    if "readonly" in msg or (writing and "unable to open database file" in msg):
        return unwritable_error(path)
    if is_damage(exc):
        return damaged_error(path, msg)
    if "disk I/O error" in msg or "disk is full" in msg:
        return KnowledgeBaseError(f"knowledge base {path} could not be "
                                  f"{'written' if writing else 'read'} ({msg})")
    return exc


def checked_numbers(path: Path, table: str, column: str, values: Sequence[Any],
                    count: bool = True) -> np.ndarray:
    """Values read from ``table.column`` as floats, checked in one pass (no query).

    Parameters
    ----------
    path : Path
        The knowledge base (named by the error).
    table, column : str
        Where the values were read (named by the error).
    values : sequence
        The fetched values, shape (n,).
    count : bool
        The column holds counts: a negative value is refused too.

    Returns
    -------
    ndarray, shape (n,)
        The values as float64.

    Raises
    ------
    KnowledgeBaseError
        Text, NULL, a non-finite number or (``count``) a negative count; one line naming
        the table and the file.
    """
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
        f"knowledge base {path}: table {table} column {column} holds {bad!r}, not "
        f"{what}; rebuild it with `graspkb learn` or restore a copy")


def key_index(path: Path, table: str, column: str, index: Mapping[str, int], key: Any) -> int:
    """The position of a key read from ``table.column`` in ``index``.

    Parameters
    ----------
    path : Path
        The knowledge base (named by the error).
    table, column : str
        Where the key was read (named by the error).
    index : mapping of str to int
        Name -> position (e.g. of :data:`kb.vocabulary.REGIONS`).
    key : object
        The value read.

    Returns
    -------
    int
        ``index[key]``.

    Raises
    ------
    KnowledgeBaseError
        ``key`` is not a graspkb name of that column; one line naming table and file.
    """
    try:
        return index[key]
    except (KeyError, TypeError):
        raise KnowledgeBaseError(
            f"knowledge base {path}: table {table} column {column} holds {key!r}, "
            "not a graspkb name; rebuild it with `graspkb learn` or restore a copy"
        ) from None


def check_kb_file(path: Path, create: bool, write: bool) -> bool:
    """Check that ``path`` can be a knowledge-base file before SQLite opens it.

    Parameters
    ----------
    path : Path
        The file.
    create : bool
        A missing (or empty) file is to be created: its folder is made.
    write : bool
        The caller is going to write (the not-found message then offers no bundled KB).

    Returns
    -------
    bool
        Whether the file exists with content.

    Raises
    ------
    FileNotFoundError
        The file is missing and ``create`` is false.
    KnowledgeBaseError
        A folder, an empty file (without ``create``), not an SQLite file, or a folder that
        cannot be made.
    """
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
            magic = fh.read(len(SQLITE_MAGIC))
        if magic != SQLITE_MAGIC:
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
    return exists


def recovered_connection(path: Path, writable: bool) -> sqlite3.Connection:
    """A read-only connection to ``path`` after a crash left a hot journal beside it.

    Rolled back in place when the user may write the file (a short read-write
    connection), else in an in-memory copy (:func:`rolled_back_copy`); see
    :mod:`kb.store` for the states of a file.

    Parameters
    ----------
    path : Path
        The file, its hot journal beside it.
    writable : bool
        Whether the user may write the file and its folder.

    Returns
    -------
    sqlite3.Connection

    Raises
    ------
    KnowledgeBaseError
        The journal cannot be rolled back, or the copy cannot be made.
    """
    if writable:
        logger.info("%s: rolling back the journal an interrupted write left", path)
        fix = connect(path, "rw")
        try:
            fix.execute("SELECT COUNT(*) FROM sqlite_master").fetchall()  # rolls back
        except sqlite3.Error as exc:
            raise KnowledgeBaseError(
                f"knowledge base {path} has the journal of an interrupted write that "
                f"cannot be rolled back ({exc}); run a writing command on it, or "
                "restore a copy") from None
        finally:
            fix.close()
        return connect(path, "ro")
    logger.info("%s: reading a rolled-back copy (the journal of an interrupted write "
                "is beside it and the folder is read-only)", path)
    try:
        return rolled_back_copy(path)
    except (OSError, sqlite3.Error) as exc:
        raise KnowledgeBaseError(
            f"knowledge base {path} has the journal of an interrupted write and cannot "
            f"be read read-only ({exc}); copy it with its -journal file somewhere "
            "writable") from None
