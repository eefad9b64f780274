"""Histograms with every state present (core Eqs. 21-22, 27) and their smoothing (Eq. 29).

The learner counts observations per combination of states; every state of the fixed
vocabulary (13 primitives, 33 grasp types, the tasks, the regions) appears in the table
even when it was never observed, so a later normalisation never silently drops one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["count_table", "succession_table", "pair_counts"]


def count_table(frame: pd.DataFrame, states: Mapping[str, Sequence[str]],
                weights: str | None = None) -> pd.DataFrame:
    """Eq. 21: count the rows of ``frame`` per combination of ``states``' columns.

    Parameters
    ----------
    frame : DataFrame
        One row per observation; must have every column named in ``states``.
    states : mapping of column -> sequence of states
        The full set of states of each column, in order. Rows with a value outside its
        states raise ``ValueError``.
    weights : str, optional
        Column to sum instead of counting rows.

    Returns
    -------
    DataFrame
        Columns ``[*states, "count"]``, one row per combination (the Cartesian product),
        zero where nothing was observed.

    Raises
    ------
    ValueError
        A column holds a value outside its states; the message names the column and the
        values.
    """
    import pandas as pd

    keys = list(states)
    for key in keys:
        unknown = set(frame[key].unique()) - set(states[key])
        if unknown:
            raise ValueError(f"column {key} has values outside its states: "
                             f"{', '.join(map(str, sorted(unknown, key=str)))}")
    index = pd.MultiIndex.from_product([list(states[k]) for k in keys], names=keys)
    if weights is None:
        counts = frame.groupby(keys, sort=False).size()
    else:
        counts = frame.groupby(keys, sort=False)[weights].sum()
    counts = counts.reindex(index, fill_value=0)
    return counts.rename("count").reset_index()


def succession_table(counts: pd.DataFrame, over: str,
                     chi: int | None = None) -> pd.DataFrame:
    """Eq. 29 probabilities of ``counts`` (a :func:`count_table`) along column ``over``.

    Each combination of the other columns is one distribution over the states of ``over``:
    ``P = (n + 1) / (N + chi)``, chi defaulting to the number of states of ``over``
    (pass :data:`kb.constants.SUCCESSION_CHI_GRASPS` = 33 for grasp types). The same
    formula as :func:`kb.inference.rule_of_succession`, on a long table.

    Parameters
    ----------
    counts : DataFrame
        A :func:`count_table`: the state columns and ``count``.
    over : str
        The state column each distribution runs over; the other state columns are the
        conditions.
    chi : int, optional
        Number of possible states of ``over`` (Eq. 29's chi); by default the number of
        distinct values of ``over`` in ``counts`` (all of them, as :func:`count_table`
        keeps every state).

    Returns
    -------
    DataFrame
        A copy of ``counts`` with a column ``probability``; for each combination of the
        other columns it sums to 1 over ``over`` when ``chi`` is the number of states.
    """
    given = [c for c in counts.columns if c not in (over, "count")]
    if given:
        totals = counts.groupby(given, sort=False)["count"].transform("sum")
    else:
        totals = counts["count"].sum()
    if chi is None:
        chi = counts[over].nunique()
    out = counts.copy()
    out["probability"] = (counts["count"] + 1.0) / (totals + chi)  # Eq. 29
    return out


def pair_counts(answers: pd.DataFrame, primitives: Sequence[str]) -> pd.DataFrame:
    """Eq. 21 over the questionnaire: how often ``primitive`` was chosen over ``other``.

    Parameters
    ----------
    answers : DataFrame
        Columns ``choice`` and ``other`` (from :func:`learning.logs.read_questionnaire`).
    primitives : sequence of str
        All primitive ids (every pair present in the output).

    Returns
    -------
    DataFrame
        Columns ``primitive``, ``other`` and ``count``: one row per ordered pair of
        ``primitives`` (the diagonal included, zero when never asked).

    Raises
    ------
    ValueError
        A ``choice`` or ``other`` is not in ``primitives``.
    """
    return count_table(answers.rename(columns={"choice": "primitive"}),
                       {"primitive": primitives, "other": primitives})
