"""Practice in simulation: the rank pool's executed trials (core Section 5.2.1).

Core Section 5.2.1: "Simulations were done a priori to test specific grasps in different
hand poses and different contexts to assist the grasp rank pool to update the weights of
each grasp in specific situations and with specific objects." :func:`practice` does that
for the bundled everyday objects: for each kind, ``instances`` seeded instances (shape, yaw
on the table, camera azimuth; master seed :data:`PRACTICE_SEED`, never the seed 0 that
``graspkb evaluate`` uses, so practice and evaluation share no instance), each seen as a
partial cloud, queried and its ``top_k`` best candidates executed in pybullet — all of
them, not only up to the first success. The candidates of an instance are ranked with the
trials of the kind's earlier instances already in the pool, so later instances try what
the earlier ones have not ruled out. Every attempt becomes a ``rank_pool_trials`` row
(grasp type, approach, primitive, task, hand, the context features of
:data:`kb.constants.RANK_POOL_FEATURES`, the object's name, ``source = "practice"``).

Object kinds run in parallel processes; each kind's practice sees only its own trials (and
those already in the KB), so the result does not depend on the number of workers.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from graspkb.kb import constants as C

__all__ = ["PRACTICE_SEED", "practice", "practice_object", "tables_digest"]

log = logging.getLogger(__name__)

PRACTICE_SEED = 1  # master seed of the practice instances (evaluate uses 0)

# learned tables whose digest the practice records (it ranked with them)
_LEARNED_TABLES = ("pair_counts", "region_counts", "task_primitive_counts",
                   "grasp_primitive_counts", "grasp_task_counts", "component_counts")


class _WithTrials:
    """A knowledge base plus trials not yet stored (everything else delegated)."""

    def __init__(self, kb: Any, rows: list[dict[str, Any]], drop_practice: bool):
        self._kb, self._rows, self._drop = kb, rows, drop_practice

    def __getattr__(self, attr: str) -> Any:
        return getattr(self._kb, attr)

    def rank_pool_trials(self, exclude_object: str | None = None,
                         exclude_source: str | None = None) -> dict[str, np.ndarray]:
        from graspkb.kb.store import trial_arrays

        # the practice being replaced does not rank the new one
        base = self._kb.rank_pool_trials(exclude_object,
                                         "practice" if self._drop else exclude_source)
        rows = [r for r in self._rows
                if r["object"] != exclude_object and r["source"] != exclude_source]
        if not rows:
            return base
        extra = trial_arrays(rows)
        return {k: np.concatenate([base[k], extra[k]]) for k in base}


def practice_object(kb_path: str | Path, name: str, instances: int, *,
                    top_k: int = C.PRACTICE_TOP_K, seed: int = PRACTICE_SEED,
                    task: str | None = "pick_lift", hand: str = "right",
                    replace: bool = True) -> list[dict[str, Any]]:
    """The practice trials of one object kind (see the module docstring); nothing is written.

    Parameters
    ----------
    kb_path : str or Path
        The knowledge base whose posteriors rank the candidates (opened read-only).
    name : str
        The object kind (:data:`datasets.OBJECTS`).
    instances : int
        Seeded instances of the kind to practise on (instance ``i`` is ``scene(name, i,
        seed)``).
    top_k : int
        Candidates executed per instance (every one, not only up to the first success).
    seed : int
        Master seed of the instances.
    task : str or None
        Task of the queries and of the rows.
    hand : {"right", "left"}
        The simulated hand.
    replace : bool
        Earlier practice trials in the KB do not rank the candidates (they are about to
        be replaced); the rows of this call's earlier instances always do.

    Returns
    -------
    list of dict
        The ``rank_pool_trials`` rows, one per executed candidate: ``object``, ``source``
        (``"practice"``), ``primitive``, ``grasp``, ``approach``, ``task``, ``hand``,
        ``success`` and the context features of :data:`kb.constants.RANK_POOL_FEATURES`.
    """
    from graspkb.decomposition import decompose
    from graspkb.kb import KnowledgeBase
    from graspkb.synthesis.evaluation import scene
    from graspkb.synthesis.execution import execute, load_object
    from graspkb.synthesis.planning.query import synthesize

    rows: list[dict[str, Any]] = []
    with KnowledgeBase.open(kb_path, readonly=True) as kb:
        kb.allow_empty = True  # practice may start from an empty KB's flat posteriors
        view = _WithTrials(kb, rows, replace)
        for i in range(int(instances)):
            sc = scene(name, i, seed)
            model = decompose(sc.points, random_state=0)
            candidates = synthesize(model, view, task=task, hand=hand, top_k=top_k)
            if not candidates:
                log.info("practice %s #%d: no feasible grasp", name, i)
                continue
            sim_obj = load_object(sc.obj, world_T_body=sc.world_T_body)
            attempts = execute(candidates, sim_obj, model=model, hand=hand, seed=sc.seed,
                               stop_on_success=False)
            for c, a in zip(candidates, attempts, strict=True):
                rows.append({"object": name, "source": "practice", "primitive": c.primitive,
                             "grasp": c.grasp, "approach": c.approach, "task": task,
                             "hand": hand, "success": bool(a.success), **c.features})
            log.info("practice %s #%d: %d of %d lifted", name, i,
                     sum(a.success for a in attempts), len(attempts))
    return rows


def tables_digest(kb: Any) -> str:
    """SHA-256 of the learned count tables (what a practice ranked its candidates with).

    Parameters
    ----------
    kb : KnowledgeBase
        An open knowledge base (anything with ``table(name) -> DataFrame``).

    Returns
    -------
    str
        64 hex characters over the six learned count tables, each sorted by all its
        columns first, so the row order in the file does not matter.
    """
    h = hashlib.sha256()
    for table in _LEARNED_TABLES:
        frame = kb.table(table)
        frame = frame.sort_values(list(frame.columns)).reset_index(drop=True)
        h.update(table.encode())
        h.update(frame.to_csv(index=False).encode())
    return h.hexdigest()


def practice(kb_path: str | Path, objects: str | Sequence[str] = "all", instances: int = 3,
             *, top_k: int = C.PRACTICE_TOP_K, seed: int = PRACTICE_SEED,
             task: str | None = "pick_lift", hand: str = "right", workers: int = 2,
             replace: bool = True) -> dict[str, Any]:
    """Run the practice and store its trials in the knowledge base ``kb_path``.

    Parameters
    ----------
    kb_path : str or Path
        A writable knowledge base (its posteriors rank the candidates).
    objects : "all" or sequence of str
        Object kinds (:data:`datasets.OBJECTS`).
    instances : int
        Practice instances per kind.
    top_k : int
        Candidates executed per instance.
    seed : int
        Master seed of the instances (must not be evaluate's 0).
    task : str or None
        Task of the queries and of the stored trials.
    hand : {"right", "left"}
        The simulated hand.
    workers : int
        Processes (object kinds run in parallel; the result does not depend on it).
    replace : bool
        Drop earlier practice trials first (default); False adds to them.

    Returns
    -------
    dict
        ``trials``, ``successes``, ``per_object`` ``{name: (successes, trials)}``,
        ``seconds`` (wall clock), ``settings`` (as stored in ``meta["practice"]``) and
        ``digest`` (the provenance row's ``sha256``).

    Raises
    ------
    ValueError
        An unknown object kind, ``instances``, ``top_k`` or ``workers`` below 1, seed 0,
        or a knowledge base that is read-only or not one (``KnowledgeBaseError``).
    FileNotFoundError
        No knowledge base at ``kb_path``.

    Notes
    -----
    The KB records the practice as a ``provenance`` row (kind ``practice``, its attempts as
    ``rows``, its instances as ``trials``) whose ``sha256`` digests the settings (kept in
    ``meta["practice"]``) with the learned tables it ranked with (:func:`tables_digest`).
    """
    from graspkb.datasets.objects import object_names
    from graspkb.kb import KnowledgeBase

    names = object_names(objects)
    if int(instances) < 1:
        raise ValueError(f"instances must be >= 1, got {instances}")
    if int(top_k) < 1:
        raise ValueError(f"top_k must be >= 1, got {top_k}")
    if int(workers) < 1:
        raise ValueError(f"workers must be >= 1 (processes), got {workers}")
    if seed == 0:
        raise ValueError("seed 0 is the evaluation's; practise on another seed (default 1)")
    kb_path = Path(kb_path)
    # fail early: missing, read-only, not a KB, `--kb default` (the bundled one)
    KnowledgeBase.open(kb_path, write=True).close()
    t0 = time.perf_counter()
    kwargs = {"top_k": int(top_k), "seed": int(seed), "task": task, "hand": hand,
              "replace": bool(replace)}
    if workers > 1 and len(names) > 1:
        with ProcessPoolExecutor(max_workers=int(workers)) as pool:
            futures = [pool.submit(practice_object, kb_path, n, int(instances), **kwargs)
                       for n in names]
            per_object = [f.result() for f in futures]
    else:
        per_object = [practice_object(kb_path, n, int(instances), **kwargs) for n in names]
    rows = [r for block in per_object for r in block]
    settings = {"objects": names, "instances": int(instances),
                **{k: v for k, v in kwargs.items() if k != "replace"}}
    with KnowledgeBase.open(kb_path, write=True) as kb:
        with kb.transaction():  # one transaction: a failure leaves the KB as it was
            if replace:
                kb.delete_practice()
            kb.record_trials(rows)
            digest = hashlib.sha256(json.dumps(
                {"settings": settings, "learned_tables": tables_digest(kb)},
                sort_keys=True).encode()).hexdigest()
            n_inst = len(names) * int(instances)
            kb.add_provenance(
                "practice", f"simulated practice: {len(names)} objects x {int(instances)} "
                f"instances, top {int(top_k)}, seed {int(seed)}, {hand} hand", digest,
                rows=len(rows), trials=n_inst, trials_used=n_inst,
                recount=True)  # --keep of an equal practice: recorded as a re-count
            kb.set_meta("practice", settings)  # what the digest covers, with the tables
    summary = {name: (sum(r["success"] for r in block), len(block))
               for name, block in zip(names, per_object, strict=True)}
    return {"trials": len(rows), "successes": sum(r["success"] for r in rows),
            "per_object": summary, "seconds": time.perf_counter() - t0,
            "settings": settings, "digest": digest}
