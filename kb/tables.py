"""The probability tables inference uses, derived from a knowledge base's stored counts.

:func:`derived_arrays` reads the count tables of :mod:`kb.schema` once and turns them into
the arrays :mod:`kb.inference` takes (rows and columns in the order of
:mod:`kb.vocabulary`): the pair preference ``W`` (Fig. 13), ``P(G | Q)`` and ``P(G | T)``
smoothed by the rule of succession (Eq. 29), the task and region counts (Eqs. 27-28) and
the object components ``P(Q | O, region)`` (Eq. 32). Every value read is checked for type
as the arrays are built (:func:`kb.database.checked_numbers`), at no extra query.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import constants
from . import inference as inf
from .database import Query, checked_numbers, key_index
from .vocabulary import GRASP_IDS, PRIMITIVE_IDS, REGIONS, TASKS

__all__ = ["Derived", "derived_arrays"]


@dataclass(frozen=True)
class Derived:
    """Probability arrays derived from the counts (the input of :mod:`kb.inference`).

    Attributes
    ----------
    preference : ndarray, shape (13, 13)
        ``W`` of Fig. 13: primitive ``i`` chosen over ``j`` (Eqs. 21-22).
    grasp_given_primitive : ndarray, shape (13, 33)
        ``P(G | Q)``, Eq. 29 rows (Fig. 19).
    grasp_given_task : ndarray, shape (3, 33)
        ``P(G | T)``, Eq. 27 smoothed by Eq. 29.
    task_primitive : ndarray, shape (3, 13)
        Counts of the primitive chosen per task.
    region_counts : dict of str to ndarray, shape (3, 4)
        Object -> counts of the region chosen per task.
    objects : tuple of str, length n_objects
        The known objects, in name order.
    components : ndarray, shape (n_objects, 4, 13)
        ``P(Q | O, region)``, Eq. 29 over the primitives.
    component_counts : ndarray, shape (n_objects, 4, 13)
        The raw counts behind ``components``.
    preference_counts : ndarray, shape (13, 13)
        The pair counts behind ``preference``.
    grasp_counts : ndarray, shape (13 + 3, 33)
        Grasp-type counts per primitive, then per task.
    """

    preference: np.ndarray
    grasp_given_primitive: np.ndarray
    grasp_given_task: np.ndarray
    task_primitive: np.ndarray
    region_counts: dict[str, np.ndarray]
    objects: tuple[str, ...]
    components: np.ndarray
    component_counts: np.ndarray
    preference_counts: np.ndarray
    grasp_counts: np.ndarray

    @property
    def learned(self) -> bool:
        """Whether any count was learned (else every posterior would be flat)."""
        return bool(self.preference_counts.any() or self.grasp_counts.any()
                    or self.task_primitive.any() or self.component_counts.any()
                    or any(c.any() for c in self.region_counts.values()))


def _counts_array(query: Query, path: Path, table: str, row_col: str, rows: Sequence[str],
                  col_col: str, cols: Sequence[str]) -> np.ndarray:
    """The ``count`` column of a two-key table as a dense array, shape (len(rows),
    len(cols)); keys outside ``rows``/``cols`` are skipped."""
    out = np.zeros((len(rows), len(cols)))
    ri = {r: i for i, r in enumerate(rows)}
    ci = {c: i for i, c in enumerate(cols)}
    found = query(f"SELECT {row_col}, {col_col}, count FROM {table} ")
    values = checked_numbers(path, table, "count", [f[2] for f in found])
    for (r, c, _), v in zip(found, values.tolist(), strict=True):
        if r in ri and c in ci:
            out[ri[r], ci[c]] += v
    return out


def derived_arrays(query: Query, path: Path) -> Derived:
    """Read the count tables and derive the probability arrays inference uses.

    Parameters
    ----------
    query : callable
        ``(sql, params) -> rows`` on the file (e.g. ``KnowledgeBase.fetch``).
    path : Path
        The file (named by the errors).

    Returns
    -------
    Derived
        Flat where nothing was learned (:attr:`Derived.learned` says so).

    Raises
    ------
    KnowledgeBaseError
        A count that is not a number, or a key that is not a graspkb name.
    """
    pair = _counts_array(query, path, "pair_counts", "primitive", PRIMITIVE_IDS, "other",
                        PRIMITIVE_IDS)
    gq = _counts_array(query, path, "grasp_primitive_counts", "primitive", PRIMITIVE_IDS,
                      "grasp", GRASP_IDS)
    gt = _counts_array(query, path, "grasp_task_counts", "task", TASKS, "grasp", GRASP_IDS)
    tq = _counts_array(query, path, "task_primitive_counts", "task", TASKS, "primitive",
                      PRIMITIVE_IDS)
    region_counts: dict[str, np.ndarray] = {}
    t_idx = {t: i for i, t in enumerate(TASKS)}
    r_idx = {r: i for i, r in enumerate(REGIONS)}
    found = query("SELECT task, object, region, count FROM region_counts")
    values = checked_numbers(path, "region_counts", "count", [f[3] for f in found])
    for (task, obj, region, _), count in zip(found, values.tolist(), strict=True):
        arr = region_counts.setdefault(obj, np.zeros((len(TASKS), len(REGIONS))))
        arr[key_index(path, "region_counts", "task", t_idx, task),
            key_index(path, "region_counts", "region", r_idx, region)] += count
    comp_rows = query("SELECT object, region, primitive, count FROM "
                      "component_counts ORDER BY object")
    values = checked_numbers(path, "component_counts", "count", [r[3] for r in comp_rows])
    objects = tuple(dict.fromkeys(r[0] for r in comp_rows))
    o_idx = {o: i for i, o in enumerate(objects)}
    q_idx = {q: i for i, q in enumerate(PRIMITIVE_IDS)}
    comp = np.zeros((len(objects), len(REGIONS), len(PRIMITIVE_IDS)))
    for (obj, region, prim, _), count in zip(comp_rows, values.tolist(), strict=True):
        comp[o_idx[obj], key_index(path, "component_counts", "region", r_idx, region),
             key_index(path, "component_counts", "primitive", q_idx, prim)] += count
    return Derived(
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
