"""Bayesian inference over a knowledge base's stored counts (core paper Section 4).

:class:`KnowledgeQueries` is the query half of :class:`kb.store.KnowledgeBase`: the graspable
part (Eqs. 23, 28), the grasp types (Eq. 30), the primitives (Eq. 31) and the object
(Eq. 32) given the parts, every posterior of one object at once (:meth:`~KnowledgeQueries.
infer`), the grasp classifier's learned statistics, and the precomputed results of Section
4.7. It reads the store only through its public reading interface (``path``,
``allow_empty``, ``fetch``, ``transaction``, ``replace_inference_results``) and keeps the
derived arrays (:class:`kb.tables.Derived`) cached until the store's next write
(:meth:`~KnowledgeQueries.forget_derived`). The arithmetic is :mod:`kb.inference`'s.
"""

from __future__ import annotations

import contextlib
import logging
import sqlite3
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from . import inference as inf
from .database import KnowledgeBaseError, checked_numbers, key_index
from .tables import Derived, derived_arrays
from .vocabulary import (
    GRASP_IDS,
    PRIMITIVE_IDS,
    REGIONS,
    TASKS,
    check_region,
    check_task,
    grasp,
    primitive,
)

__all__ = ["KnowledgeQueries"]

logger = logging.getLogger(__name__)

_PRIMITIVE_SET = frozenset(PRIMITIVE_IDS)
_REGION_SET = frozenset(REGIONS)


def _primitive_ids(primitives: str | Sequence[str]) -> list[str]:
    """Canonical primitive ids of the parts (a comma-separated string or a sequence)."""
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


def _regions(regions: Sequence[str] | None, n: int) -> tuple[str, ...]:
    """The regions of ``n`` parts: the defaults, or the given ones checked."""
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


def _grasp_prior(derived: Derived | None, task: str | None) -> np.ndarray:
    """``P(G)`` of Eq. 30: ``P(G | task)`` for a task, else uniform (``derived`` unread)."""
    if task is None:
        return np.full(len(GRASP_IDS), 1.0 / len(GRASP_IDS))
    assert derived is not None  # a task prior needs the derived arrays
    return derived.grasp_given_task[TASKS.index(task if task in TASKS else check_task(task))]


class KnowledgeQueries:
    """The inference queries of a knowledge base, mixed into :class:`kb.store.KnowledgeBase`.

    The host provides ``path`` (Path), ``allow_empty`` (bool), ``fetch(sql, params)`` (the
    rows of a read, SQLite errors as one line), ``transaction()`` and
    ``replace_inference_results(rows)``, and calls :meth:`forget_derived` after each write.
    """

    path: Path
    allow_empty: bool
    _derived: Derived | None = None  # cached by ``derived``, dropped by ``forget_derived``

    if TYPE_CHECKING:  # pragma: no cover - provided by kb.store.KnowledgeBase
        def fetch(self, sql: str, params: Sequence[object] = ()) -> list[tuple]: ...
        def transaction(self) -> contextlib.AbstractContextManager[sqlite3.Connection]: ...
        def replace_inference_results(self, rows: Sequence[tuple[str, str, str, float]]
                                      ) -> None: ...

    @property
    def derived(self) -> Derived:
        """The probability arrays inference uses, built once and cached until a write.

        Raises
        ------
        KnowledgeBaseError
            The file holds no learned count at all (an empty or unfinished knowledge
            base: its posteriors would be flat; unless :attr:`allow_empty`), or a count
            that is not a number.
        """
        if self._derived is None:
            derived = derived_arrays(self.fetch, self.path)
            if not (derived.learned or self.allow_empty):
                raise KnowledgeBaseError(
                    f"knowledge base {self.path} holds no learned counts (empty, or a learn "
                    f"that never finished); run `graspkb learn LOG --models DIR --kb "
                    f"{self.path}` first")
            self._derived = derived
        return self._derived

    def forget_derived(self) -> None:
        """Drop the cached :attr:`derived` arrays (the store calls it after every write)."""
        self._derived = None

    def part_posterior(self, primitives: str | Sequence[str],
                       regions: Sequence[str] | None = None,
                       vertical: bool = False) -> dict[str, float]:
        """Graspable part from the pair table (Eq. 23, Section 4.3).

        Parameters
        ----------
        primitives : str or sequence of str, length n
            Primitive id of each part, top → bottom (comma-separated or a sequence).
        regions : sequence of str, length n, optional
            Region of each part; by default ``whole`` / ``top, bottom`` /
            ``top, middle, bottom``.
        vertical : bool
            The object stands upright: the vertical-bottom bias applies.

        Returns
        -------
        dict of str to float
            region -> posterior, the sequential update over every pair of parts (the
            dual-combination winner is :meth:`dual_combination`).
        """
        ids = _primitive_ids(primitives)
        regions = _regions(regions, len(ids))
        idx = [PRIMITIVE_IDS.index(q) for q in ids]
        prior = inf.part_prior(regions, vertical)
        post = inf.part_posterior_pairs(self.derived.preference, idx, prior)
        return dict(zip(regions, post.tolist(), strict=True))

    def dual_combination(self, primitives: str | Sequence[str],
                         regions: Sequence[str] | None = None,
                         vertical: bool = False) -> tuple[str, list[dict[str, float]]]:
        """The paper's dual-combination decision (Section 4.3).

        Parameters
        ----------
        primitives : str or sequence of str, length n
            Primitive id of each part, top → bottom.
        regions : sequence of str, length n, optional
            Region of each part (defaults as :meth:`part_posterior`).
        vertical : bool
            The object stands upright: the vertical-bottom bias applies.

        Returns
        -------
        winner : str
            The winning region.
        stages : list of dict of str to float, length n - 1
            Each comparison's posterior over its two regions.
        """
        ids = _primitive_ids(primitives)
        regions = _regions(regions, len(ids))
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
        primitives : str or sequence of str, length n
            Primitive id of each part, top → bottom.
        regions : sequence of str, length n, or None
            Region of each part (None: the defaults of :meth:`part_posterior`).
        task : str
            The task (:data:`kb.vocabulary.TASKS`).
        object_name : str, optional
            The object, when known.
        prior : sequence of float, length n, optional
            ``P(q_i)`` per part (e.g. :meth:`part_posterior`); default the learned
            frequency of each part (or primitive) being chosen.

        Returns
        -------
        dict of str to float
            region -> posterior.
        """
        ids = _primitive_ids(primitives)
        regions = _regions(regions, len(ids))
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
        """Prior ``P(G)`` of Eq. 30.

        Parameters
        ----------
        task : str, optional
            The task; None for the uniform prior.

        Returns
        -------
        ndarray, shape (33,)
            ``P(G | task)`` (Eq. 27) for a task, else uniform; in the order of
            :data:`kb.vocabulary.GRASP_IDS`.
        """
        return _grasp_prior(None if task is None else self.derived, task)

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

        Returns
        -------
        dict of str to float
            grasp id -> posterior, all 33 in :data:`kb.vocabulary.GRASP_IDS` order.
        """
        ids = _primitive_ids(primitives)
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
        """Primitives given one or a sequence of grasp types, uniform prior (Eq. 31).

        Parameters
        ----------
        grasps : str or sequence of str
            Grasp ids or names (comma-separated or a sequence).

        Returns
        -------
        dict of str to float
            primitive id -> posterior, all 13.
        """
        if isinstance(grasps, str):
            grasps = [g for g in grasps.split(",") if g.strip()]
        idx = [grasp(g).index for g in grasps]
        post = inf.primitive_posterior(self.derived.grasp_given_primitive, idx)
        return dict(zip(PRIMITIVE_IDS, post.tolist(), strict=True))

    def object_posterior(self, primitives: str | Sequence[str],
                         regions: Sequence[str] | None = None) -> dict[str, float]:
        """Object identity from its ordered parts (Eq. 32), uniform ``P(O)``.

        Parameters
        ----------
        primitives : str or sequence of str, length n
            Primitive id of each part, top → bottom.
        regions : sequence of str, length n, optional
            Region of each part (defaults as :meth:`part_posterior`).

        Returns
        -------
        dict of str to float
            object -> posterior, every known object.

        Raises
        ------
        KnowledgeBaseError
            The knowledge base holds no object component counts.
        """
        ids = _primitive_ids(primitives)
        regions = _regions(regions, len(ids))
        d = self.derived
        if not d.objects:
            raise KnowledgeBaseError(
                f"knowledge base {self.path} has no object component counts; learn "
                "demonstrations of objects with `graspkb learn`")
        post = inf.object_posterior(d.components, [REGIONS.index(r) for r in regions],
                                    [PRIMITIVE_IDS.index(q) for q in ids])
        return dict(zip(d.objects, post.tolist(), strict=True))

    def infer(self, primitives: str | Sequence[str], task: str | None = None,
              vertical: bool = False, object_name: str | None = None,
              regions: Sequence[str] | None = None, top: int | None = None,
              ) -> dict[str, dict[str, float]]:
        """Every posterior for one object: the parts, the grasp types, the object identity.

        Parameters
        ----------
        primitives : str or sequence of str, length n
            Primitive id of each part, top → bottom.
        task : str, optional
            The task (Eq. 28 for the part, ``P(G | T)`` prior for the grasps).
        vertical : bool
            The object stands upright: the vertical-bottom bias applies.
        object_name : str, optional
            The object, when known (its own region table, Eq. 28).
        regions : sequence of str, length n, optional
            Region of each part (defaults as :meth:`part_posterior`).
        top : int, optional
            Keep only the ``top`` most probable grasp types.

        Returns
        -------
        dict
            ``"part"`` (Eq. 23, or Eq. 28 with the Eq. 23 posterior as prior when a task
            is given), ``"grasp"`` (Eq. 30 over all the parts, ``top`` best only when
            given), ``"grasp_by_part"`` is not included (call :meth:`grasp_posterior`), and
            ``"object"`` (Eq. 32; empty when the KB knows no objects).
        """
        ids = _primitive_ids(primitives)
        regions = _regions(regions, len(ids))
        part = self.part_posterior(ids, regions, vertical)
        if task is not None:
            part = self.part_posterior_task(ids, regions, task, object_name,
                                            prior=list(part.values()))
        grasps = self.grasp_posterior(ids, task=task)
        if top is not None:
            grasps = dict(sorted(grasps.items(), key=lambda kv: -kv[1])[:top])
        objects = self.object_posterior(ids, regions) if self.derived.objects else {}
        return {"part": part, "grasp": grasps, "object": objects}

    # ------------------------------------------------------------------ grasp classifier

    def psi_thresholds(self) -> dict[str, float]:
        """The learned ψ of Eq. 26 per grasp type.

        Returns
        -------
        dict of str to float
            grasp id -> mean Eq. 25 ``D_v`` (m^2), for grasp types with examples.
        """
        rows = self.fetch("SELECT grasp, psi FROM psi_thresholds")
        psi = checked_numbers(self.path, "grasp_feature_counts", "dv_sum / n",
                              [r[1] for r in rows], False)
        return {r[0]: p for r, p in zip(rows, psi.tolist(), strict=True)}

    def grasp_feature_moments(self) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray,
                                            np.ndarray]:
        """Sufficient statistics of the stored grasp classifier.

        Returns
        -------
        classes : list of str, length k
            Grasp ids with at least one labelled example.
        n : ndarray, shape (k,)
            Labelled examples per class.
        dv_sum : ndarray, shape (k,)
            Sum of their Eq. 25 ``D_v`` (m^2).
        sums : ndarray, shape (k, f)
            ``sum x`` of the feature vectors.
        products : ndarray, shape (k, f, f)
            ``sum x x^T``.

        Raises
        ------
        KnowledgeBaseError
            A value that is not a number, or products over more features than the sums.
        """
        path = self.path
        rows = self.fetch("SELECT grasp, n, dv_sum FROM grasp_feature_counts")
        n_all = checked_numbers(path, "grasp_feature_counts", "n", [r[1] for r in rows])
        dv_all = checked_numbers(path, "grasp_feature_counts", "dv_sum", [r[2] for r in rows],
                                 False)
        by = {r[0]: (nv, dvv) for r, nv, dvv in zip(rows, n_all.tolist(), dv_all.tolist(),
                                                    strict=True) if nv > 0}
        gidx = {g: i for i, g in enumerate(GRASP_IDS)}
        classes = sorted(by, key=lambda g: key_index(path, "grasp_feature_counts", "grasp",
                                                     gidx, g))
        n = np.array([by[g][0] for g in classes], dtype=np.float64)
        dv = np.array([by[g][1] for g in classes], dtype=np.float64)
        found = self.fetch("SELECT grasp, feature, value FROM grasp_feature_sums")
        feat = checked_numbers(path, "grasp_feature_sums", "feature", [r[1] for r in found])
        vals = checked_numbers(path, "grasp_feature_sums", "value", [r[2] for r in found],
                               False)
        n_feat = int(feat.max()) + 1 if feat.size else 0
        ci = {g: i for i, g in enumerate(classes)}
        sums = np.zeros((len(classes), n_feat))
        for r, f, v in zip(found, feat.astype(int).tolist(), vals.tolist(), strict=True):
            if r[0] in ci:
                sums[ci[r[0]], f] = v
        found = self.fetch("SELECT grasp, i, j, value FROM grasp_feature_products")
        table = "grasp_feature_products"
        ii = checked_numbers(path, table, "i", [r[1] for r in found]).astype(int)
        jj = checked_numbers(path, table, "j", [r[2] for r in found]).astype(int)
        vals = checked_numbers(path, table, "value", [r[3] for r in found], False)
        if found and max(ii.max(), jj.max()) >= n_feat:
            raise KnowledgeBaseError(
                f"knowledge base {path}: table grasp_feature_products has feature "
                f"index {max(ii.max(), jj.max())} but grasp_feature_sums only {n_feat} "
                "features; rebuild it with `graspkb learn` or restore a copy")
        prods = np.zeros((len(classes), n_feat, n_feat))
        for r, i, j, v in zip(found, ii.tolist(), jj.tolist(), vals.tolist(), strict=True):
            if r[0] in ci:
                prods[ci[r[0]], i, j] = v
        return classes, n, dv, sums, prods

    # ------------------------------------------------------------------ Section 4.7

    def rebuild_inference(self) -> int:
        """Recompute the precomputed posteriors over the fixed vocabulary (Section 4.7).

        Stored queries: ``grasp|primitive`` (evidence ``q`` and ``q;task``, Eq. 30),
        ``primitive|grasp`` (``g``, Eq. 31), ``primitive|task`` (``task``, Eq. 28 over
        the 13 primitives), ``region|task,object`` (``task;object``, Eq. 28) and
        ``object|primitives`` (each known object's most frequent primitives, Eq. 32).
        An empty knowledge base stores its (flat) results too. One write transaction.

        Returns
        -------
        int
            Number of rows written.
        """
        with self.transaction():
            # read under the write lock, built directly: an empty knowledge base stores its
            # (flat) results too
            self._derived = d = derived_arrays(self.fetch, self.path)
            rows = _vocabulary_results(d)
            for obj in d.objects:
                raw = self.fetch("SELECT region, primitive, count FROM component_counts "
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
            self.replace_inference_results(rows)
        return len(rows)

    def precomputed(self, query: str, evidence: str) -> dict[str, float]:
        """A stored Section 4.7 result, e.g. ``precomputed("grasp|primitive", "cylinder")``.

        Parameters
        ----------
        query : str
            ``grasp|primitive``, ``primitive|grasp``, ``primitive|task``,
            ``region|task,object`` or ``object|primitives`` (:meth:`rebuild_inference`).
        evidence : str
            Its evidence, e.g. ``cylinder;pick_pour``.

        Returns
        -------
        dict of str to float
            state -> probability.

        Raises
        ------
        KnowledgeBaseError
            Nothing stored for that query and evidence (rebuilt by every learn).
        """
        rows = self.fetch("SELECT state, probability FROM inference_results WHERE query = ? "
                          "AND evidence = ?", (query, evidence))
        if not rows:
            raise KnowledgeBaseError(
                f"no precomputed result for {query!r} given {evidence!r} in {self.path}; "
                "run `graspkb learn` to rebuild them")
        probs = checked_numbers(self.path, "inference_results", "probability",
                                [r[1] for r in rows])
        return {r[0]: p for r, p in zip(rows, probs.tolist(), strict=True)}


def _vocabulary_results(d: Derived) -> list[tuple[str, str, str, float]]:
    """The Section 4.7 rows over the fixed vocabulary (all but ``object|primitives``)."""
    rows: list[tuple[str, str, str, float]] = []
    for qi, q in enumerate(PRIMITIVE_IDS):
        for task in (None, *TASKS):
            post = inf.grasp_posterior(d.grasp_given_primitive, [qi], _grasp_prior(d, task))
            ev = q if task is None else f"{q};{task}"
            rows += [("grasp|primitive", ev, g, p) for g, p in zip(GRASP_IDS, post, strict=True)]
    for gi, g in enumerate(GRASP_IDS):
        post = inf.primitive_posterior(d.grasp_given_primitive, [gi])
        rows += [("primitive|grasp", g, q, p) for q, p in zip(PRIMITIVE_IDS, post, strict=True)]
    for ti, task in enumerate(TASKS):
        lik, pri = inf.task_likelihood(d.task_primitive, ti)
        post = inf.part_posterior_task(lik, pri)
        rows += [("primitive|task", task, q, p) for q, p in zip(PRIMITIVE_IDS, post, strict=True)]
        for obj, counts in d.region_counts.items():
            seen = [i for i in range(len(REGIONS)) if counts[:, i].sum() > 0]
            if not seen:
                continue
            lik, pri = inf.task_likelihood(counts[:, seen], ti)
            post = inf.part_posterior_task(lik, pri)
            rows += [("region|task,object", f"{task};{obj}", REGIONS[i], p)
                     for i, p in zip(seen, post, strict=True)]
    return rows
