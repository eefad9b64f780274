"""The rank pool's trials: one executed grasp with its context features and outcome.

A trial is a mapping with the ``rank_pool_trials`` columns (:mod:`kb.schema`): the grasp
context ``primitive, grasp, approach`` (and optionally ``task``, ``object``, ``source``,
``hand``), every feature of :data:`kb.constants.RANK_POOL_FEATURES` (metres) and
``success``. This module checks trials before they are stored (:func:`trial_rows`) and
gives stored ones the array form the rank pool's kernel takes (:func:`trial_arrays`).
"""

from __future__ import annotations

import contextlib
import sqlite3
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import constants
from . import schema as sch
from . import vocabulary as voc
from .database import checked_numbers
from .schema import TRIAL_KEYS, TRIAL_TEXT
from .vocabulary import check_approach, check_hand, check_task

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["NONNEGATIVE_FEATURES", "check_trial_features", "check_success", "trial_arrays",
           "trial_rows", "RankPoolRecords"]

# Context features that are lengths or distances (>= 0); ``height``, the part centre's
# height above the table, may be slightly negative in a cloud reaching below the table.
NONNEGATIVE_FEATURES = frozenset({"width", "part_height", "length", "lever"})


def check_trial_features(features: Mapping[str, Any], what: str = "trial") -> list[float]:
    """The :data:`kb.constants.RANK_POOL_FEATURES` of a trial as floats.

    Parameters
    ----------
    features : mapping of str to float
        The trial (or its features), metres.
    what : str
        The trial's name in the error (``"trial 3"``, a file and row, …).

    Returns
    -------
    list of float, length d
        The features in the order of :data:`kb.constants.RANK_POOL_FEATURES`, metres.

    Raises
    ------
    ValueError
        Naming ``what``: a missing, non-numeric or non-finite feature, or a negative
        length (:data:`NONNEGATIVE_FEATURES`).
    """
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
        if not np.isfinite(v) or (f in NONNEGATIVE_FEATURES and v < 0.0):
            kind = "a finite length >= 0" if f in NONNEGATIVE_FEATURES else "finite"
            raise ValueError(f"{what}: feature {f} must be {kind} (metres), got {v}")
        out.append(v)
    return out


def check_success(value: Any, what: str = "trial") -> bool:
    """An outcome as a bool.

    Parameters
    ----------
    value : bool or int
        ``true``/``false`` (or 1/0); a string ``"false"`` is no outcome
        (``bool("false")`` is True).
    what : str
        The trial's name in the error.

    Returns
    -------
    bool

    Raises
    ------
    ValueError
        Naming ``what``, for anything else.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise ValueError(f"{what}: success must be true or false, got {value!r}")


def trial_arrays(trials: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """Rank-pool trials as arrays, one row per trial.

    Parameters
    ----------
    trials : sequence of mapping, length n
        Dicts with the ``rank_pool_trials`` columns.

    Returns
    -------
    dict of str to ndarray
        ``grasp, approach, primitive, task, object, source, hand`` shape (n,) str (None
        as ``""``, a missing hand as ``"right"``, the only hand before trials recorded
        it), ``features`` shape (n, d) in the order of
        :data:`kb.constants.RANK_POOL_FEATURES` (metres), ``success`` shape (n,) bool.
    """
    out = {c: np.array([t.get(c) or ("right" if c == "hand" else "") for t in trials],
                       dtype=object).astype(str)
           for c in TRIAL_TEXT}
    out["features"] = np.array([[t[f] for f in constants.RANK_POOL_FEATURES] for t in trials],
                               dtype=np.float64).reshape(len(trials),
                                                         len(constants.RANK_POOL_FEATURES))
    out["success"] = np.array([bool(t["success"]) for t in trials], dtype=bool)
    return out


def trial_rows(trials: Sequence[Mapping[str, Any]]) -> list[tuple]:
    """Executed grasps checked and made canonical, as ``rank_pool_trials`` rows.

    Parameters
    ----------
    trials : sequence of mapping, length n
        Each with ``primitive``, ``grasp``, ``approach``, ``success``, every feature of
        :data:`kb.constants.RANK_POOL_FEATURES` (metres), and optionally ``task``,
        ``object``, ``source`` (default ``"feedback"``) and ``hand`` (default
        ``"right"``).

    Returns
    -------
    list of tuple, length n
        The values of :data:`kb.schema.TRIAL_KEYS`, the features, then ``success`` (0/1).

    Raises
    ------
    ValueError
        Naming the trial by its index: a missing field, an unknown name, a bad feature
        or outcome.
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
                     voc.primitive(t["primitive"]).id,
                     voc.grasp(t["grasp"]).id, check_approach(t["approach"]),
                     "" if task in (None, "") else check_task(task), hand, *feats,
                     int(success)))
    return rows


class RankPoolRecords:
    """The rank pool's records of a knowledge base, mixed into :class:`kb.store.KnowledgeBase`:
    counted outcomes per grasp context (``rank_pool``, core Section 5.2.1) and executed
    trials with their context features (``rank_pool_trials``).

    The host provides ``path`` (Path), ``fetch(sql, params)`` (the rows of a read),
    ``transaction()`` (a write transaction yielding its connection) and ``add_counts``,
    and calls :meth:`forget_trials` after each write.
    """

    path: Path
    _trials: dict[str, np.ndarray] | None = None  # cached by rank_pool_trials

    if TYPE_CHECKING:  # pragma: no cover - provided by kb.store.KnowledgeBase
        def fetch(self, sql: str, params: Sequence[object] = ()) -> list[tuple]: ...
        def transaction(self) -> contextlib.AbstractContextManager[sqlite3.Connection]: ...
        def add_counts(self, table: str, frame: pd.DataFrame) -> None: ...

    def forget_trials(self) -> None:
        """Drop the cached :meth:`rank_pool_trials` (the store calls it after every write)."""
        self._trials = None

    def record_outcome(self, primitive: str, grasp: str, approach: str, task: str | None,
                       success: bool, count: int = 1, hand: str = "right") -> None:
        """Add ``count`` successes (or failures) of ``hand`` to the rank pool (core
        Section 5.2.1).

        Parameters
        ----------
        primitive, grasp, approach : str
            The grasp context (vocabulary names or ids).
        task : str or None
            The task; None for the task-free context.
        success : bool
            Whether the grasps succeeded.
        count : int
            How many grasps (>= 0).
        hand : str
            The hand that executed (``right`` or ``left``).

        Raises
        ------
        ValueError
            A negative ``count``; ``KnowledgeBaseError`` for an unknown name.
        """
        import pandas as pd

        if count < 0:
            raise ValueError(f"count must be non-negative, got {count}")
        row = {"primitive": primitive, "grasp": grasp, "approach": approach,
               "task": "" if task is None else task, "hand": hand,
               "successes": count if success else 0, "failures": 0 if success else count}
        self.add_counts("rank_pool", pd.DataFrame([row]))

    def _rank_pool_hand_sql(self) -> str:
        """The rank pool's hand column, or the right hand for a read-only version-1 file."""
        return "hand" if sch.has_column(self.fetch, "rank_pool", "hand") else "'right'"

    def outcome_counts(self, primitive: str, grasp: str, approach: str,
                       task: str | None = None, hand: str = "right") -> tuple[int, int]:
        """The counted outcomes of ``hand`` in one grasp context.

        Parameters
        ----------
        primitive, grasp, approach : str
            The grasp context (vocabulary names or ids).
        task : str, optional
            The task; None for the task-free context.
        hand : str
            The hand (``right`` or ``left``).

        Returns
        -------
        successes, failures : int
            (0, 0) when never tried.
        """
        key = (voc.primitive(primitive).id, voc.grasp(grasp).id,
               check_approach(approach), "" if task is None else check_task(task),
               check_hand(hand))
        rows = self.fetch("SELECT successes, failures FROM rank_pool WHERE primitive = ? "
                           "AND grasp = ? AND approach = ? AND task = ? AND "
                           f"{self._rank_pool_hand_sql()} = ?", key)
        if not rows:
            return (0, 0)
        s = checked_numbers(self.path, "rank_pool", "successes", [rows[0][0]])
        f = checked_numbers(self.path, "rank_pool", "failures", [rows[0][1]])
        return int(s[0]), int(f[0])

    def record_trials(self, trials: Sequence[Mapping[str, Any]]) -> int:
        """Store executed grasps with their context features (the rank pool's evidence).

        Parameters
        ----------
        trials : sequence of dict, length n
            Each with ``primitive``, ``grasp``, ``approach``, ``success``, every feature of
            :data:`kb.constants.RANK_POOL_FEATURES` (metres), and optionally ``task``,
            ``object`` (the object's name when known), ``source`` (default
            ``"feedback"``) and ``hand`` (the hand that executed, default ``"right"``).

        Returns
        -------
        int
            Rows written (all or none: one transaction).
        """
        rows = trial_rows(trials)
        if not rows:
            return 0
        cols = (*TRIAL_KEYS, *constants.RANK_POOL_FEATURES, "success")
        with self.transaction() as con:
            con.executemany(
                f"INSERT INTO rank_pool_trials ({', '.join(cols)}) "
                f"VALUES ({', '.join('?' * len(cols))})", rows)
        self.forget_trials()
        return len(rows)

    def outcome_table(self, task: str | None = None, hand: str | None = None
                      ) -> dict[tuple[str, str, str], tuple[int, int]]:
        """Every counted outcome of one task's contexts and one hand, in one read.

        Parameters
        ----------
        task : str, optional
            The task; None for the task-free contexts.
        hand : str, optional
            The hand; None for both hands' outcomes summed.

        Returns
        -------
        dict of (str, str, str) to (int, int)
            ``(primitive, grasp, approach) -> (successes, failures)``.
        """
        key = "" if task is None else check_task(task)
        where, params = "task = ?", [key]
        if hand is not None:
            where += f" AND {self._rank_pool_hand_sql()} = ?"
            params.append(check_hand(hand))
        # summed here, not by SQL SUM(), which reads text as 0 and would hide a bad row
        rows = self.fetch("SELECT primitive, grasp, approach, successes, failures FROM "
                           f"rank_pool WHERE {where}", params)
        wins = checked_numbers(self.path, "rank_pool", "successes", [r[3] for r in rows]).tolist()
        losses = checked_numbers(self.path, "rank_pool", "failures", [r[4] for r in rows]).tolist()
        out: dict[tuple[str, str, str], tuple[int, int]] = {}
        for r, w, f in zip(rows, wins, losses, strict=True):
            s0, f0 = out.get((r[0], r[1], r[2]), (0, 0))
            out[(r[0], r[1], r[2])] = (s0 + int(w), f0 + int(f))
        return out

    def delete_practice(self) -> int:
        """Remove the simulated practice's trials and provenance (``datasets.practice``
        replaces them); feedback trials stay. One write transaction.

        Returns
        -------
        int
            The trials removed.
        """
        if not sch.has_table(self.fetch, "rank_pool_trials"):
            return 0
        with self.transaction() as con:
            n = con.execute("DELETE FROM rank_pool_trials WHERE source = 'practice'").rowcount
            con.execute("DELETE FROM provenance WHERE kind = 'practice'")
            con.execute("DELETE FROM meta WHERE key = 'practice'")
        self.forget_trials()
        return int(n)

    def rank_pool_trials(self, exclude_object: str | None = None,
                         exclude_source: str | None = None) -> dict[str, np.ndarray]:
        """The stored trials, cached until the next write.

        Parameters
        ----------
        exclude_object : str, optional
            Drop that object's rows (leave-one-object-out evaluation).
        exclude_source : str, optional
            Drop the rows of that source (a practice being replaced).

        Returns
        -------
        dict of str to ndarray
            The array form of :func:`trial_arrays`, n rows (none for a file without the
            table).

        Raises
        ------
        KnowledgeBaseError
            A stored feature or outcome that is not a number.
        """
        if self._trials is None:
            cols = (*TRIAL_TEXT, *constants.RANK_POOL_FEATURES, "success")
            if not sch.has_table(self.fetch, "rank_pool_trials"):
                rows = []
            else:  # a read-only file from before the hand column: the right hand's trials
                select = [c if c != "hand" or sch.has_column(self.fetch, "rank_pool_trials",
                                                             "hand") else "'right'"
                          for c in cols]
                rows = self.fetch(f"SELECT {', '.join(select)} FROM rank_pool_trials "
                                   "ORDER BY id")
            first = len(TRIAL_TEXT)
            for j, col in enumerate(cols[first:], start=first):
                checked_numbers(self.path, "rank_pool_trials", col, [r[j] for r in rows],
                              count=col == "success")
            self._trials = trial_arrays([dict(zip(cols, r, strict=True)) for r in rows])
        out = self._trials
        keep = np.ones(len(out["success"]), dtype=bool)
        if exclude_object:
            keep &= out["object"] != exclude_object
        if exclude_source:
            keep &= out["source"] != exclude_source
        return out if keep.all() else {k: v[keep] for k, v in out.items()}
