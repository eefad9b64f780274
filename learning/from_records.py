"""Counting recorded human grasps into the knowledge base (:func:`learn_records`).

:func:`graspkb.learning.records.read_records` reads and checks a records file (its module
docstring gives what each record adds to which table); this module turns the records into
count rows (:func:`record_counts`) and writes them, with provenance of kind ``records``,
in one transaction, as :func:`graspkb.learning.pipeline.learn` does for demonstration logs.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from graspkb.kb.vocabulary import GRASP_IDS, PRIMITIVE_IDS, TASKS
from graspkb.learning.records import Records, read_records

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from graspkb.kb.store import KnowledgeBase

__all__ = ["RecordsSummary", "learn_records", "record_counts"]


def record_counts(frame: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """The ``(table, rows)`` writes of records (a :attr:`Records.frame`, or several
    concatenated), for :meth:`kb.store.KnowledgeBase.add_counts`.

    Parameters
    ----------
    frame : DataFrame
        Records as :attr:`Records.frame` holds them (``object``, ``grasp``, ``task``,
        ``primitive``, ``parts``, ``region``).

    Returns
    -------
    list of (str, DataFrame)
        Table name and its count rows (``[*states, "count"]``), in write order:
        ``grasp_primitive_counts`` always (when there are records), then, when any
        record gives them, ``grasp_task_counts``, ``region_counts``,
        ``task_primitive_counts`` and ``component_counts``. Empty for no records.
    """
    import pandas as pd

    from .histograms import count_table

    writes: list[tuple[str, pd.DataFrame]] = []
    if not len(frame):
        return writes
    writes.append(("grasp_primitive_counts",
                   count_table(frame, {"primitive": PRIMITIVE_IDS, "grasp": GRASP_IDS})))
    tasked = frame.loc[frame["task"].notna()]
    if len(tasked):
        writes.append(("grasp_task_counts",
                       count_table(tasked, {"task": TASKS, "grasp": GRASP_IDS})))
    # The part tables: as in learning.pipeline, an object named by a primitive id (a shape
    # study) offers no choice of part and is no everyday object.
    parted = frame.loc[frame["region"].notna() & ~frame["object"].isin(PRIMITIVE_IDS)]
    chosen = parted.loc[parted["task"].notna()]
    if len(chosen):
        writes.append(("region_counts", chosen.groupby(["task", "object", "region"])
                       .size().rename("count").reset_index()))
        writes.append(("task_primitive_counts",
                       count_table(chosen, {"task": TASKS, "primitive": PRIMITIVE_IDS})))
    if len(parted):
        seen = parted.groupby(["object", "primitive", "parts"]).size()
        names = {1: ("whole",), 2: ("top", "bottom"), 3: ("top", "middle", "bottom")}
        comp = [(o, r, q, int(n)) for (o, q, p), n in seen.items() for r in names[int(p)]]
        writes.append(("component_counts", pd.DataFrame(
            comp, columns=["object", "region", "primitive", "count"])))
    return writes


@dataclass(frozen=True)
class RecordsSummary:
    """What one :func:`learn_records` did.

    Attributes
    ----------
    kb_path : Path
        The knowledge base written.
    files : tuple of str
        The records files learned, in the order given.
    rows : int
        Data rows read.
    records : int
        Rows that are grasps: each one counted under its primitive.
    skipped : dict of str to int
        Rows that are no grasp, by reason.
    with_task, other_tasks : int
        Records with one of the three tasks, and with another (``other``).
    parts : dict of str to int
        Records that counted a graspable part, by region.
    no_part : dict of str to int
        Records that counted none, by reason.
    shape_sources : dict of str to int
        ``shape`` (from the stated shape), ``renamed`` (a stated primitive renamed by its
        dimensions), ``dimensions`` (no shape, or a Yale ``Type`` that is no shape class).
    primitives : dict of str to int
        Records per primitive id.
    objects : int
        Distinct object names.
    seconds : float
        Wall-clock time of the learning (s).
    """

    kb_path: Path
    files: tuple[str, ...]
    rows: int
    records: int
    skipped: dict[str, int]
    with_task: int
    other_tasks: int
    parts: dict[str, int]
    no_part: dict[str, int]
    shape_sources: dict[str, int]
    primitives: dict[str, int]
    objects: int
    seconds: float = 0.0

    def format(self) -> str:
        """Human-readable multi-line summary (printed by ``graspkb learn --records``).

        Returns
        -------
        str
            Several lines, no trailing newline.
        """
        lines = [f"learned {len(self.files)} records file(s) into {self.kb_path} in "
                 f"{self.seconds:.2f} s",
                 f"  rows {self.rows}, records {self.records} of {self.objects} objects, "
                 f"skipped {sum(self.skipped.values())}"]
        for reason, n in sorted(self.skipped.items(), key=lambda kv: -kv[1]):
            lines.append(f"    {n:6d}  {reason}")
        lines.append(f"  grasp type given primitive: {self.records} records; given task: "
                     f"{self.with_task} ({self.other_tasks} with task other, not counted)")
        got = ", ".join(f"{r} {n}" for r, n in sorted(self.parts.items()))
        lines.append(f"  graspable part: {sum(self.parts.values())} records"
                     + (f" ({got})" if got else ""))
        for reason, n in sorted(self.no_part.items(), key=lambda kv: -kv[1]):
            lines.append(f"    {n:6d}  no part: {reason}")
        src = self.shape_sources
        lines.append(f"  primitive from the stated shape {src.get('shape', 0)}, renamed by "
                     f"the dimensions {src.get('renamed', 0)}, from the dimensions "
                     f"{src.get('dimensions', 0)}: "
                     + ", ".join(f"{q} {n}" for q, n in sorted(self.primitives.items(),
                                                              key=lambda kv: -kv[1])))
        return "\n".join(lines)


def learn_records(paths: str | Path | Sequence[str | Path], kb_path: str | Path,
                  format: str = "graspkb", force: bool = False,
                  strict: bool = False) -> RecordsSummary:
    """Count records files into the knowledge base ``kb_path``, in one transaction.

    Parameters
    ----------
    paths : str, Path or sequence of them
        Records files (CSV).
    kb_path : str or Path
        The knowledge base; created when missing. Counts add to what it holds.
    format : {"graspkb", "yale"}
        The layout of every file (:func:`read_records`).
    force : bool
        Learn a file again even though its SHA-256 is in the provenance.
    strict : bool
        Fail on a row that is no grasp instead of skipping it.

    Returns
    -------
    RecordsSummary

    Raises
    ------
    FileNotFoundError
        A records file does not exist.
    ValueError
        No file given, a malformed file (:func:`read_records`), a file learned before
        (without ``force``), the same content given twice. The knowledge base is left as
        it was (and not created).
    """
    import pandas as pd

    from graspkb.kb.store import KnowledgeBase

    start = time.perf_counter()
    paths = [Path(paths)] if isinstance(paths, (str, Path)) else [Path(p) for p in paths]
    if not paths:
        raise ValueError("nothing to learn: give one or more records files")
    read = [read_records(p, format, strict=strict) for p in paths]
    seen: dict[str, Path] = {}
    for r in read:
        if r.sha256 in seen:
            raise ValueError(f"{r.path} has the same content as {seen[r.sha256]}; give each "
                             "file once")
        seen[r.sha256] = r.path
    frame = pd.concat([r.frame for r in read], ignore_index=True) if len(read) > 1 \
        else read[0].frame
    writes = record_counts(frame)

    kb_path = Path(kb_path)
    created = not (kb_path.is_file() and kb_path.stat().st_size > 0)
    kb = KnowledgeBase.open(kb_path, create=True)
    try:
        kb.check_writable()
        _write(kb, read, writes, force)
    except BaseException:
        kb.close()
        if created:
            kb_path.unlink(missing_ok=True)
        raise
    kb.close()

    skipped: Counter[str] = Counter()
    for r in read:
        skipped.update(r.skipped)
    regions = frame["region"].dropna().value_counts()
    no_part = frame.loc[frame["region"].isna(), "part_note"].value_counts()
    return RecordsSummary(
        kb_path=kb_path, files=tuple(str(p) for p in paths),
        rows=sum(r.rows for r in read), records=len(frame), skipped=dict(skipped),
        with_task=int(frame["task"].notna().sum()),
        other_tasks=sum(r.other_tasks for r in read),
        parts={str(k): int(v) for k, v in regions.items()},
        no_part={str(k): int(v) for k, v in no_part.items()},
        shape_sources={str(k): int(v) for k, v in frame["shape_source"].value_counts().items()},
        primitives={str(k): int(v) for k, v in frame["primitive"].value_counts().items()},
        objects=int(frame["object"].nunique()), seconds=time.perf_counter() - start)


def _write(kb: KnowledgeBase, read: list[Records],
           writes: list[tuple[str, pd.DataFrame]], force: bool) -> None:
    """The provenance check and every write, in one transaction (as learning.pipeline)."""
    with kb.transaction():
        if not force:
            for r in read:
                if kb.has_log(r.sha256, "records"):
                    raise ValueError(f"{r.path} was already learned into {kb.path} (SHA-256 "
                                     f"{r.sha256[:12]}…); pass --force to learn it again")
        for table, rows in writes:
            kb.add_counts(table, rows)
        for r in read:
            kb.add_provenance("records", r.path.name, r.sha256, r.rows,
                              r.rows - sum(r.skipped.values()), len(r), recount=force)
        kb.rebuild_inference()

