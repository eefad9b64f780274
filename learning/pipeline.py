"""Learning every knowledge-base table from demonstration logs (core Section 4).

:func:`learn` reads the logs, finds each trial's stable grasp (:mod:`learning.stable`),
expresses the fingertips in the wrist frame (Eq. 24, :mod:`learning.wrist`), learns or
applies the grasp-type detectors (Eqs. 25-26, :mod:`learning.grasp_detection`), finds the
part the hand touched (:mod:`learning.contacts`), counts the histograms and writes them,
the classifier's statistics, the provenance and the Section 4.7 precomputed results into
the knowledge base in ONE transaction. Everything is vectorised over frames (group-by and
``bincount``); each object model is decomposed once (and cached between calls).

What each used trial adds: region chosen per task × object × region and its primitive per
task × primitive (Eq. 27-28), grasp type per primitive (Section 4.5) and per task (Eq. 27),
one observation of the object's components (Section 4.6); labelled trials also add their
grasp-feature statistics (ψ and the Gaussian classifier). Unlabelled trials are typed by
the Gaussian classifier of the stored plus the new labelled statistics. Trials on a
single-primitive object (named by its primitive id, the shape study of Section 4.5) add
grasp types only: such an object offers no choice of part and is no everyday object.
"""

from __future__ import annotations

import logging
import os
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from graspkb.kb.files import file_sha256
from graspkb.kb.vocabulary import FINGERS, GRASP_IDS, PRIMITIVE_IDS, TASKS

from .contacts import ObjectParts, assign_contacts, load_object_parts, majority_part
from .grasp_detection import (
    FEATURE_NAMES,
    DetectorAccuracy,
    GaussianGraspClassifier,
    evaluate_detectors,
)
from .histograms import count_table, pair_counts
from .logs import FORCE_COLUMNS, pose_columns, read_log, read_questionnaire
from .stable import stable_grasp_runs
from .wrist import points_in_frame, poses_from_array

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from graspkb.kb.store import KnowledgeBase

__all__ = ["LearnSummary", "learn", "clear_model_cache"]

logger = logging.getLogger(__name__)

_MODEL_CACHE: dict[tuple, ObjectParts] = {}


def clear_model_cache() -> None:
    """Forget the decomposed object models kept between :func:`learn` calls."""
    _MODEL_CACHE.clear()


@dataclass(frozen=True)
class LearnSummary:
    """What one :func:`learn` did.

    Attributes
    ----------
    kb_path : Path
    logs : tuple of str
    rows, trials, trials_used : int
        Frames and trials read; trials whose counts went into the knowledge base.
    skipped : dict of str to int
        Trials skipped, by reason.
    labelled : int
        Used trials with a grasp label (they train ψ and the classifier).
    detected : int
        Used trials without a label, typed by the stored/learned classifier.
    accuracy : DetectorAccuracy or None
        ψ and strong-classifier accuracy on held-out subjects of the labelled trials.
    region_agreement : float or None
        Fraction of trials with a logged ``region`` where the contact vote agrees.
    questionnaire_answers, questionnaire_skipped : int
    questionnaire : str or None
        The questionnaire file read, if any.
    objects : dict of str to tuple of str
        Each object learned with the primitives of its parts (top → bottom).
    seconds : float
    """

    kb_path: Path
    logs: tuple[str, ...]
    rows: int
    trials: int
    trials_used: int
    skipped: dict[str, int]
    labelled: int
    detected: int
    accuracy: DetectorAccuracy | None
    region_agreement: float | None
    questionnaire_answers: int = 0
    questionnaire_skipped: int = 0
    objects: dict[str, tuple[str | None, ...]] = field(default_factory=dict)
    seconds: float = 0.0
    questionnaire: str | None = None

    def format(self) -> str:
        """Human-readable multi-line summary (printed by ``graspkb learn``)."""
        has_q = self.questionnaire is not None or bool(self.questionnaire_answers
                                                         or self.questionnaire_skipped)
        learned = []
        if self.trials_used:
            learned.append(f"{len(self.logs)} log(s)")
        if self.questionnaire_answers:
            learned.append(f"the questionnaire ({self.questionnaire_answers} answers)")
        if learned:
            head = f"learned {' and '.join(learned)} into {self.kb_path}"
        else:
            empty = [w for w, given in (("every trial", bool(self.logs)),
                                        ("every questionnaire row", has_q)) if given]
            head = (f"nothing learned ({' and '.join(empty) or 'nothing given'} skipped); "
                    f"{self.kb_path} left unchanged")
        lines = [f"{head} in {self.seconds:.2f} s"]
        if self.logs:
            lines.append(f"  frames {self.rows}, trials {self.trials}, used "
                         f"{self.trials_used}, skipped {sum(self.skipped.values())}")
            for reason, n in sorted(self.skipped.items(), key=lambda kv: -kv[1]):
                lines.append(f"    {n:6d}  {reason}")
            lines.append(f"  grasp types: {self.labelled} labelled, {self.detected} detected "
                         "by the classifier")
        acc = self.accuracy
        if acc is not None and acc.psi is not None:
            lines.append(f"  held-out subjects {', '.join(acc.test_subjects)} "
                         f"({acc.n_test} trials): psi (Eq. 26) accuracy {acc.psi:.3f}, "
                         f"Gaussian classifier accuracy {acc.strong:.3f}")
        elif self.labelled:
            lines.append("  detector accuracy: needs labelled trials of two or more subjects")
        if self.region_agreement is not None:
            lines.append(f"  contact-vote region agrees with the logged region on "
                         f"{self.region_agreement:.3f} of the trials")
        if has_q:
            name = f" {Path(self.questionnaire).name}" if self.questionnaire else ""
            lines.append(f"  questionnaire{name}: {self.questionnaire_answers} answers, "
                         f"{self.questionnaire_skipped} skipped")
        for name, prims in sorted(self.objects.items()):
            lines.append(f"  object {name}: {', '.join(str(p) for p in prims)}")
        return "\n".join(lines)


def _object_parts(models_dir: Path, name: str, random_state: int | None) -> ObjectParts:
    from .contacts import find_model

    path = find_model(models_dir, name)
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size, random_state)
    if key not in _MODEL_CACHE:
        _MODEL_CACHE[key] = load_object_parts(models_dir, name, random_state=random_state)
    return _MODEL_CACHE[key]


def learn(log_paths: Sequence[str | Path], models_dir: str | Path | None,
          kb_path: str | Path, questionnaire: str | Path | None = None,
          force: bool = False, strict: bool = False,
          random_state: int | None = 0) -> LearnSummary:
    """Learn every knowledge-base table from demonstration logs into ``kb_path``.

    Parameters
    ----------
    log_paths : sequence of path
        Demonstration logs (CSV or Parquet).
    models_dir : path or None
        Folder with ``<object>.<ext>`` models; None looks beside the first log
        (``models/`` in its folder or the folder above).
    kb_path : path
        The knowledge base; counts add to what it holds. A missing one is learned under a
        temporary name in its folder and linked into place only when complete, so an
        interrupted learn leaves none. ``"default"`` (the bundled one) is refused.
    questionnaire : path, optional
        Pairwise primitive-preference answers (Eqs. 21-22).
    force : bool
        Learn a file again even though its SHA-256 is in the provenance (recorded as a
        re-count, :meth:`kb.KnowledgeBase.add_provenance`). Without it each file counts
        once, also when several processes learn it at the same time.
    strict : bool
        Fail on the first bad trial instead of skipping it.
    random_state : int or None
        Seed of the decomposition and of the held-out subject split.

    Returns
    -------
    LearnSummary

    Raises
    ------
    ValueError
        Nothing to learn, a log already learned (without ``force``), a bad file, or
        (``strict``) a bad trial. The knowledge base is left as it was.
    """

    from graspkb.kb.store import resolve_kb_path

    start = time.perf_counter()
    kb_path, _ = resolve_kb_path(kb_path, write=True)  # `--kb default`: refused at once
    log_paths = [Path(p) for p in log_paths]
    if not log_paths and questionnaire is None:
        raise ValueError("nothing to learn: give demonstration logs and/or --questionnaire")
    for p in log_paths:
        if p.is_dir():
            raise ValueError(f"{p} is a folder, not a demonstration log; give the log files "
                             f"in it (e.g. {p / '*.parquet'})")
        if not p.is_file():
            raise FileNotFoundError(f"log {p} not found")
    if questionnaire is not None:
        q = Path(questionnaire)
        if q.is_dir():
            raise ValueError(f"questionnaire {q} is a folder; give its CSV file")
        if not q.is_file():
            raise FileNotFoundError(f"questionnaire {q} not found")
    if models_dir is not None:
        models_dir = Path(models_dir)
        if models_dir.is_file():
            raise ValueError(f"models folder {models_dir} is a file; pass the folder holding "
                             f"<object>.obj (or .ply, .stl, …), e.g. --models "
                             f"{models_dir.parent}")
        if not models_dir.is_dir():
            raise FileNotFoundError(f"models folder {models_dir} not found; pass --models "
                                    "DIR holding <object>.obj (or .ply, .stl, …)")
    elif log_paths:  # after the check: a missing log has no folder
        models_dir = _models_beside(log_paths[0])
    hashes = [file_sha256(p) for p in log_paths]
    q_hash = file_sha256(questionnaire) if questionnaire else None
    seen: dict[str, Path] = {}
    for p, h in zip([*log_paths, *([Path(questionnaire)] if questionnaire else [])],
                    [*hashes, *([q_hash] if q_hash else [])], strict=True):
        if h in seen:
            raise ValueError(f"{p} has the same content as {seen[h]}; give each file once")
        seen[h] = p

    if kb_path.is_file() and kb_path.stat().st_size > 0:
        summary = _learn_into(kb_path, kb_path, log_paths, models_dir, questionnaire, seen,
                              hashes, q_hash, force, strict, random_state)
    else:
        summary = _learn_new(kb_path, log_paths, models_dir, questionnaire, seen, hashes,
                             q_hash, force, strict, random_state)
    return replace(summary, seconds=time.perf_counter() - start)


def _learn_new(kb_path: Path, log_paths: list[Path], models_dir, questionnaire, seen, hashes,
               q_hash, force: bool, strict: bool, random_state) -> LearnSummary:
    """Learn into a knowledge base that does not exist yet: under a temporary name in its
    folder, linked into place only once the learn committed, so a killed learn leaves no
    (empty, half-learned) knowledge base at ``kb_path``; at worst a hidden
    ``.NAME.learning-*`` file. The link never replaces a file: when another process made
    ``kb_path`` meanwhile, this learn is done again into that file (adding to its counts,
    or refused when it already holds the same logs)."""
    import tempfile

    from graspkb.kb.store import KnowledgeBaseError

    try:
        kb_path.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{kb_path.name}.learning-", suffix=".sqlite",
                                    dir=kb_path.parent)
    except OSError as exc:
        raise KnowledgeBaseError(f"cannot create knowledge base {kb_path} ({exc.strerror or exc}"
                                 "); pick a file in a writable folder") from None
    os.close(fd)
    staging = Path(name)
    try:
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(staging, 0o666 & ~mask)  # mkstemp makes 0600; a KB is like any new file
        summary = _learn_into(staging, kb_path, log_paths, models_dir, questionnaire, seen,
                              hashes, q_hash, force, strict, random_state)
        if not (summary.trials_used or summary.questionnaire_answers):
            return summary  # nothing learned: no knowledge base made
        try:
            os.link(staging, kb_path)  # fails if kb_path exists: never replaces a KB
        except FileExistsError:
            logger.info("%s was created by another process meanwhile; learning into it",
                        kb_path)
            return _learn_into(kb_path, kb_path, log_paths, models_dir, questionnaire,
                               seen, hashes, q_hash, force, strict, random_state)
        except OSError:  # a file system without hard links: rename, unless it exists now
            if kb_path.exists():
                return _learn_into(kb_path, kb_path, log_paths, models_dir, questionnaire,
                                   seen, hashes, q_hash, force, strict, random_state)
            os.replace(staging, kb_path)
        return summary
    finally:
        for leftover in (staging, staging.with_name(staging.name + "-journal")):
            leftover.unlink(missing_ok=True)


def _learn_into(path: Path, kb_path: Path, log_paths: list[Path], models_dir, questionnaire,
                seen: dict[str, Path], hashes: list[str], q_hash: str | None, force: bool,
                strict: bool, random_state) -> LearnSummary:
    """Learn into the file ``path`` (``kb_path`` itself, or its staging copy): read,
    count, and write everything in one transaction whose provenance check makes each
    file count once."""
    from graspkb.kb.store import KnowledgeBase

    with KnowledgeBase.open(path, create=True) as kb:
        kb.path = kb_path  # messages name the knowledge base, not its staging file
        if not force:  # early, before the work; checked again under the write lock
            for h, p in seen.items():
                if kb.has_log(h):
                    raise ValueError(f"{p} was already learned into {kb_path} (SHA-256 "
                                     f"{h[:12]}…); pass --force to learn it again")
        summary, writes, per_log = _learn_tables(kb, log_paths, models_dir, questionnaire,
                                                 strict, random_state)
        # Nothing usable (every trial skipped, no questionnaire answer): leave the KB as it
        # is, so the same logs can be learned again once the problem is fixed.
        if summary.trials_used or summary.questionnaire_answers:
            _write(kb, summary, writes, per_log, log_paths, hashes, questionnaire, q_hash,
                   force)
    return replace(summary, kb_path=kb_path)


def _models_beside(log: Path) -> Path:
    """The models folder beside a log (DESIGN.md): ``<log dir>/models`` or ``../models``."""
    here = log.absolute().parent  # a bare file name's parent and grandparent are both "."
    folders = (here / "models", here.parent / "models")
    for folder in folders:
        if folder.is_dir():
            return folder
    raise ValueError(f"no models folder beside {log} (looked for "
                     f"{' and '.join(str(f) for f in dict.fromkeys(folders))}); "
                     "pass --models DIR")


def _write(kb: KnowledgeBase, summary: LearnSummary, writes: list[tuple[str, pd.DataFrame]],
           per_log: dict[str, list[int]], log_paths: list[Path], hashes: list[str],
           questionnaire: str | Path | None, q_hash: str | None, force: bool) -> None:
    """Every write of one learn, in one transaction (rolled back on any error).

    The provenance goes first: under the transaction's write lock a log another process
    has learned meanwhile raises here (``AlreadyCountedError``), before any count is added;
    ``force`` records a re-count instead."""
    with kb.transaction():
        for p, h in zip(log_paths, hashes, strict=True):
            rows, trials, used = per_log[str(p)]
            if used:  # a log that taught nothing is not recorded as learned
                kb.add_provenance("log", p.name, h, rows, trials, used, recount=force)
        if questionnaire is not None:
            kb.add_provenance("questionnaire", Path(questionnaire).name, q_hash,
                              summary.questionnaire_answers + summary.questionnaire_skipped,
                              0, summary.questionnaire_answers, recount=force)
        for table, frame in writes:
            kb.add_counts(table, frame)
        if summary.labelled:
            kb.set_meta("grasp_features", list(FEATURE_NAMES))
        kb.rebuild_inference()


def _learn_tables(kb: KnowledgeBase, log_paths: list[Path], models_dir: str | Path | None,
                  questionnaire: str | Path | None, strict: bool, random_state: int | None,
                  ) -> tuple[LearnSummary, list[tuple[str, pd.DataFrame]], dict[str, list[int]]]:
    """Read, detect and count.

    Returns the summary, the ``(table, frame)`` writes and, per log, ``[rows, trials,
    trials used]``; writes nothing itself.
    """
    import pandas as pd

    writes: list[tuple[str, pd.DataFrame]] = []
    skipped: Counter[str] = Counter()
    q_answers = q_skipped = 0
    if questionnaire is not None:
        answers, q_skipped = read_questionnaire(questionnaire, strict=strict)
        q_answers = len(answers)
        writes.append(("pair_counts", pair_counts(answers, PRIMITIVE_IDS)))

    logs = [read_log(p, strict=strict) for p in log_paths]
    for log in logs:
        skipped.update(log.skipped)
    per_log = {str(log.path): [log.rows, log.trials, 0] for log in logs}
    rows = sum(log.rows for log in logs)
    n_trials_read = sum(log.trials for log in logs)
    frames = [log.frames.assign(_log=i) for i, log in enumerate(logs) if len(log.frames)]

    def bad(reason: str, trial_labels) -> None:
        trial_labels = list(trial_labels)
        if not trial_labels:
            return
        if strict:
            raise ValueError(f"trial {trial_labels[0]}: {reason} (run without --strict to "
                             "skip bad trials)")
        skipped[reason] += len(trial_labels)

    q_name = None if questionnaire is None else str(questionnaire)
    empty = LearnSummary(Path(kb.path), tuple(str(p) for p in log_paths), rows,
                         n_trials_read, 0, dict(skipped), 0, 0, None, None, q_answers,
                         q_skipped, questionnaire=q_name)
    if not frames:
        return empty, writes, per_log
    frame = pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]
    # Trial codes 0..n-1, contiguous (each log is sorted by trial, then t).
    code = frame.groupby(["_log", "trial"], sort=False).ngroup().to_numpy()
    n = int(code.max()) + 1
    first = np.flatnonzero(np.r_[True, code[1:] != code[:-1]])
    meta_cols = [c for c in ("_log", "trial", "subject", "object", "task", "grasp", "region")
                 if c in frame.columns]
    meta = frame.iloc[first][meta_cols].reset_index(drop=True)
    label = (meta["_log"].map(lambda i: logs[i].path.name) + ":" + meta["trial"].astype(str))

    # 1. stable grasp (Section 4.4)
    forces = np.column_stack([frame[c].to_numpy(dtype=np.float64) for c in FORCE_COLUMNS])
    stable = stable_grasp_runs(code, frame["t"].to_numpy(dtype=np.float64), forces)
    has_stable = np.zeros(n, dtype=bool)
    has_stable[stable.trials] = True
    bad("no stable grasp (two fingers with the thumb above the force threshold)",
        label[~has_stable])
    m = stable.mask
    code_s = code[m]
    contact_s = stable.contact[m]

    def columns(names):  # only the stable frames of the needed columns, as arrays
        return np.column_stack([frame[c].to_numpy(dtype=np.float64)[m] for c in names])

    tips_t = np.stack([columns([f"{f}_x", f"{f}_y", f"{f}_z"]) for f in FINGERS], axis=1)

    # 2. wrist frame (Eq. 24, full rotation) -> per-trial mean fingertip positions
    tips_w = points_in_frame(poses_from_array(columns(pose_columns("wrist"))),
                             tips_t).reshape(len(code_s), 15)
    count_s = np.bincount(code_s, minlength=n).astype(np.float64)
    mean_w = np.stack([np.bincount(code_s, weights=tips_w[:, j], minlength=n)
                       for j in range(15)], axis=1) / np.maximum(count_s, 1)[:, None]

    # 3. contacts in the object frame -> per trial x finger mean position and frame count
    tips_o = points_in_frame(poses_from_array(columns(pose_columns("object"))),
                             tips_t)  # (n_s, 5, 3)
    group = (code_s[:, None] * 5 + np.arange(5)[None, :])[contact_s]
    pts = tips_o[contact_s]
    weight = np.bincount(group, minlength=5 * n).astype(np.float64)
    mean_o = np.stack([np.bincount(group, weights=pts[:, j], minlength=5 * n)
                       for j in range(3)], axis=1) / np.maximum(weight, 1)[:, None]

    region = np.full(n, None, dtype=object)
    prim = np.full(n, None, dtype=object)
    objects: dict[str, ObjectParts] = {}
    obj_codes = meta["object"].astype(str).to_numpy()
    for name in pd.unique(obj_codes[has_stable]):
        trials_o = np.flatnonzero((obj_codes == name) & has_stable)
        try:
            parts = _object_parts(Path(models_dir), name, random_state)
        except FileNotFoundError as exc:
            if strict:
                raise ValueError(f"trial {label[trials_o[0]]}: {exc}") from None
            logger.warning("%s", exc)
            skipped["no model for the object"] += len(trials_o)
            continue
        objects[name] = parts
        groups = (trials_o[:, None] * 5 + np.arange(5)[None, :]).ravel()
        present = weight[groups] > 0
        part_idx = np.full(groups.size, -1, dtype=np.intp)
        part_idx[present] = assign_contacts(parts, mean_o[groups[present]])
        local = np.repeat(np.arange(trials_o.size), 5)
        winner = majority_part(local, part_idx, weight[groups], trials_o.size)
        off = winner < 0
        bad("no contact point on the object model", label[trials_o[off]])
        ok = trials_o[~off]
        region[ok] = np.asarray(parts.regions, dtype=object)[winner[~off]]
        prim[ok] = np.asarray(parts.primitives, dtype=object)[winner[~off]]
        unfitted = ok[pd.isna(prim[ok])]
        bad("the touched part has no fitted primitive", label[unfitted])
        region[unfitted] = None

    located = pd.notna(prim) & pd.notna(region)
    # 4. grasp types: labels where logged, else the stored + learned classifier
    grasp_label = (meta["grasp"].to_numpy(dtype=object) if "grasp" in meta.columns
                   else np.full(n, None, dtype=object))
    labelled = located & pd.notna(grasp_label)
    accuracy = None
    new_moments = None
    if labelled.any():
        y = grasp_label[labelled].astype(str)
        accuracy = evaluate_detectors(mean_w[labelled], y,
                                      meta["subject"].astype(str).to_numpy()[labelled],
                                      random_state=random_state)
        new_moments = GaussianGraspClassifier.moments(mean_w[labelled], y)
    unlabelled = located & ~labelled
    grasp_final = grasp_label.copy()
    detected = 0
    if unlabelled.any():
        clf = _combined_classifier(kb, new_moments)
        if clf is None:
            bad("no grasp label and no learned grasp classifier", label[unlabelled])
            unlabelled[:] = False
        else:
            grasp_final[unlabelled] = clf.predict(mean_w[unlabelled])
            detected = int(unlabelled.sum())
    used = labelled | unlabelled

    agreement = None
    if "region" in meta.columns:
        logged = meta["region"].to_numpy(dtype=object)
        has = used & pd.notna(logged)
        if has.any():
            agreement = float(np.mean(logged[has] == region[has]))

    # 5. histograms (Eqs. 21, 27; all states present) -> count tables
    if used.any():
        obs = pd.DataFrame({"task": meta["task"].to_numpy(dtype=object)[used],
                            "object": obj_codes[used], "region": region[used],
                            "primitive": prim[used], "grasp": grasp_final[used]})
        # A single-primitive object (the shape study, named by its primitive id) offers no
        # choice between parts or primitives: it teaches grasp types (Section 4.5) but not
        # which region is chosen (Section 4.4) nor an object identity (Section 4.6).
        everyday = obs.loc[~obs["object"].isin(PRIMITIVE_IDS)]
        writes.append(("region_counts", everyday.groupby(["task", "object", "region"])
                       .size().rename("count").reset_index()))
        writes.append(("task_primitive_counts",
                       count_table(everyday, {"task": TASKS, "primitive": PRIMITIVE_IDS})))
        writes.append(("grasp_primitive_counts",
                       count_table(obs, {"primitive": PRIMITIVE_IDS, "grasp": GRASP_IDS})))
        writes.append(("grasp_task_counts",
                       count_table(obs, {"task": TASKS, "grasp": GRASP_IDS})))
        # Section 4.6: every used trial is one observation of its object's components.
        per_object = everyday.groupby("object").size()
        comp = [(o, r, q, int(per_object[o])) for o in per_object.index
                for r, q in zip(objects[o].regions, objects[o].primitives, strict=True)
                if q is not None]
        writes.append(("component_counts", pd.DataFrame(
            comp, columns=["object", "region", "primitive", "count"])))
    if new_moments is not None:
        writes.extend(_moment_frames(*new_moments))
    log_of = meta["_log"].to_numpy()
    for i, log in enumerate(logs):
        per_log[str(log.path)][2] = int(np.sum(used & (log_of == i)))
    summary = LearnSummary(
        kb_path=Path(kb.path), logs=tuple(str(p) for p in log_paths), rows=rows,
        trials=n_trials_read, trials_used=int(used.sum()), skipped=dict(skipped),
        labelled=int(labelled.sum()), detected=detected, accuracy=accuracy,
        region_agreement=agreement, questionnaire_answers=q_answers,
        questionnaire_skipped=q_skipped, questionnaire=q_name,
        objects={o: p.primitives for o, p in objects.items()})
    return summary, writes, per_log


def _moment_frames(classes: np.ndarray, n: np.ndarray, dv_sum: np.ndarray, sums: np.ndarray,
                   prods: np.ndarray) -> Iterator[tuple[str, pd.DataFrame]]:
    """The grasp-feature statistics as rows of the three additive KB tables."""
    import pandas as pd

    k, f = sums.shape
    yield "grasp_feature_counts", pd.DataFrame({"grasp": classes, "n": n, "dv_sum": dv_sum})
    yield "grasp_feature_sums", pd.DataFrame({
        "grasp": np.repeat(classes, f), "feature": np.tile(np.arange(f), k),
        "value": sums.ravel()})
    ii, jj = np.meshgrid(np.arange(f), np.arange(f), indexing="ij")
    yield "grasp_feature_products", pd.DataFrame({
        "grasp": np.repeat(classes, f * f), "i": np.tile(ii.ravel(), k),
        "j": np.tile(jj.ravel(), k), "value": prods.ravel()})


def _combined_classifier(kb: KnowledgeBase, new_moments: tuple | None,
                         ) -> GaussianGraspClassifier | None:
    """The Gaussian classifier of the stored statistics plus this learn's labelled trials."""
    classes, n, dv, sums, prods = kb.grasp_feature_moments()
    stats: dict[str, list] = {}
    if classes:
        if sums.shape[1] != len(FEATURE_NAMES):
            raise ValueError(f"the knowledge base's grasp classifier has {sums.shape[1]} "
                             f"features, this graspkb uses {len(FEATURE_NAMES)}; learn into "
                             "a new knowledge base")
        for i, g in enumerate(classes):
            stats[g] = [n[i], dv[i], sums[i], prods[i]]
    if new_moments is not None:
        for i, g in enumerate(new_moments[0]):
            add = [new_moments[1][i], new_moments[2][i], new_moments[3][i], new_moments[4][i]]
            stats[g] = add if g not in stats else [a + b for a, b in zip(stats[g], add,
                                                                          strict=True)]
    if not stats:
        return None
    order = sorted(stats, key=lambda g: GRASP_IDS.index(g))
    return GaussianGraspClassifier.from_moments(
        order, [stats[g][0] for g in order], [stats[g][1] for g in order],
        np.stack([stats[g][2] for g in order]), np.stack([stats[g][3] for g in order]))
