"""The folder of a demonstration set: its manifest, and what replacing it may delete.

:func:`~datasets.demos.generate_demonstrations` first writes :data:`DEMO_MANIFEST` into its
folder: it marks the folder as a set graspkb wrote and lists every file the run is about
to write. ``overwrite=True`` deletes only a folder holding that manifest and nothing but the
files it lists (:func:`demo_set_contents`), and of it only those files; a folder of one's
own files is never deleted, whatever their names.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from graspkb.kb.files import atomic_write

__all__ = [
    "DEMO_FILES",
    "DEMO_MANIFEST",
    "demo_set_contents",
    "planned_files",
    "prepare_demo_folder",
]

DEMO_MANIFEST = "graspkb_demo_set.json"
MANIFEST_MARK = "demo-set"
DEMO_FILES = ("questionnaire.csv", "trials.csv", "ground_truth.json")
DEMO_LOGS = tuple(f"{study}.{ext}" for study in ("shape_study", "task_study")
                  for ext in ("parquet", "csv"))
_SUBFOLDERS = ("logs", "models")


def _is_demo_file(rel: str) -> bool:
    """Whether ``rel`` (a '/'-separated path inside a set) is a name the writer uses."""
    parts = rel.split("/")
    if len(parts) == 1:
        return parts[0] in DEMO_FILES
    if len(parts) != 2 or parts[1] in ("", ".", ".."):
        return False
    if parts[0] == "logs":
        return parts[1] in DEMO_LOGS
    return parts[0] == "models" and parts[1].endswith(".obj") and "\\" not in parts[1]


def _read_manifest(out: Path) -> list[str]:
    """The files :data:`DEMO_MANIFEST` lists, or a one-line error when it is not graspkb's."""
    path = out / DEMO_MANIFEST
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FileExistsError(f"{path} cannot be read ({exc}); nothing was deleted: choose a "
                              "new or empty folder") from None
    files = data.get("files") if isinstance(data, dict) else None
    if not (isinstance(data, dict) and data.get("graspkb") == MANIFEST_MARK
            and isinstance(files, list) and all(isinstance(f, str) and _is_demo_file(f)
                                                for f in files)):
        raise FileExistsError(f"{path} is not a graspkb demonstration-set manifest; nothing "
                              "was deleted: choose a new or empty folder")
    return files


def _listed(rel: str, listed: set[str]) -> bool:
    """Whether ``rel`` is a listed file, or the temporary file ``kb.files.atomic_write``
    was writing it to (``.<name>.<random>.part`` beside it) when the run was killed."""
    if rel in listed:
        return True
    folder, _, name = rel.rpartition("/")
    if not (name.startswith(".") and name.endswith(".part")):
        return False
    target = name[1:-len(".part")].rpartition(".")[0]
    return (f"{folder}/{target}" if folder else target) in listed


def _sort_entries(out: Path, listed: set[str] | None) -> tuple[list[Path], list[str]]:
    """The folder's files the manifest lists (``listed``; None: no manifest), and the
    others ('/'-separated names, a folder with a trailing '/'). Links count as foreign."""
    foreign, files = [], []
    for entry in sorted(out.iterdir()):
        if entry.name == DEMO_MANIFEST and listed is not None:
            continue
        if entry.name in _SUBFOLDERS and entry.is_dir() and not entry.is_symlink():
            for p in sorted(entry.iterdir()):
                rel = f"{entry.name}/{p.name}"
                if p.is_symlink() or not p.is_file() or listed is None or \
                        not _listed(rel, listed):
                    foreign.append(rel + ("/" if p.is_dir() else ""))
                else:
                    files.append(p)
        elif not entry.is_symlink() and entry.is_file() and listed is not None and \
                _listed(entry.name, listed):
            files.append(entry)
        else:
            foreign.append(entry.name + ("/" if entry.is_dir() else ""))
    return files, foreign


def _refusal(out: Path, foreign: list[str], has_manifest: bool) -> FileExistsError:
    """The one-line error for a folder that is not (only) a set graspkb wrote."""
    shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more"
                                      if len(foreign) > 3 else "")
    if has_manifest:
        return FileExistsError(f"{out} is not a demonstration set written by graspkb datasets "
                               f"demos (it holds {shown}, which its {DEMO_MANIFEST} does not "
                               "list); nothing was deleted: choose a new or empty folder")
    if not foreign:  # only empty logs/ or models/ folders
        empty = [f"{d}/" for d in _SUBFOLDERS if (out / d).is_dir()]
        shown = (f"an empty {empty[0]} folder" if len(empty) == 1
                 else f"empty {' and '.join(empty)} folders")
    return FileExistsError(f"{out} is not a demonstration set written by graspkb datasets "
                           f"demos (it holds {shown}, and no {DEMO_MANIFEST}); nothing was "
                           "deleted: choose a new or empty folder (a set written before "
                           f"graspkb wrote {DEMO_MANIFEST}: delete it by hand)")


def demo_set_contents(out_dir: str | Path) -> list[Path]:
    """What replacing an existing folder by a new demonstration set deletes, or a one-line
    error when the folder is not a set :func:`generate_demonstrations` wrote.

    A set is a folder holding :data:`DEMO_MANIFEST` (``"graspkb": "demo-set"`` and the
    files the writer was about to write, each one of ``questionnaire.csv``, ``trials.csv``,
    ``ground_truth.json``, ``logs/`` ``shape_study`` or ``task_study`` ``.parquet`` or
    ``.csv``, ``models/*.obj``) and nothing but those files (some may be missing, and one
    may be left as the ``.<name>.<random>.part`` temporary it was being written to: an
    interrupted run) and its ``logs`` and ``models`` folders. Names alone prove nothing (a
    folder of one's own ``models/cup.obj`` and ``questionnaire.csv``), so a folder without
    the manifest is refused, sets written before it existed too (delete those by hand).
    Symbolic links count as foreign: replacing a set never deletes anything outside it.

    Parameters
    ----------
    out_dir : path
        An existing folder.

    Returns
    -------
    list of Path
        In deletion order: the listed files present, the manifest, then the ``logs`` and
        ``models`` folders present; empty for an empty folder.

    Raises
    ------
    NotADirectoryError
        ``out_dir`` is a file.
    FileExistsError
        It has no (valid) manifest, or holds something the manifest does not list (named).
    """
    out = Path(out_dir)
    if not out.is_dir():
        raise NotADirectoryError(f"{out} exists and is not a folder; give a folder name")
    if not any(out.iterdir()):
        return []
    manifest = out / DEMO_MANIFEST
    listed = set(_read_manifest(out)) if manifest.is_file() and not manifest.is_symlink() \
        else None
    files, foreign = _sort_entries(out, listed)
    if listed is None or foreign:
        raise _refusal(out, foreign, listed is not None)
    folders = [out / d for d in _SUBFOLDERS if (out / d).is_dir()]
    return [*files, manifest, *folders]


def _remove_demo_set(entries: Sequence[Path]) -> None:
    """Delete what :func:`demo_set_contents` listed: the files (the manifest last, so that an
    interrupted deletion can be retried), then the emptied folders (``rmdir`` deletes no
    folder that still holds anything)."""
    for entry in entries:
        if entry.is_dir():
            entry.rmdir()
        else:
            entry.unlink()


def planned_files(objects: Sequence[str], primitives: Sequence[str], log_format: str
                  ) -> list[str]:
    """Every file a run writes, '/'-separated and relative to its folder: the manifest's list.

    Parameters
    ----------
    objects, primitives : sequence of str
        Everyday objects of the task study and primitives of the shape study (either may
        be empty: that study and its log are skipped).
    log_format : {"parquet", "csv"}

    Returns
    -------
    list of str
        ``models/<name>.obj`` (objects, then primitives), ``logs/<study>.<format>``, then
        :data:`DEMO_FILES`.
    """
    planned = [f"models/{name}.obj" for name in [*objects, *primitives]]
    planned += [f"logs/{study}.{log_format}" for study, todo in
                (("shape_study", primitives), ("task_study", objects)) if todo]
    return planned + list(DEMO_FILES)


def prepare_demo_folder(out_dir: str | Path, overwrite: bool, planned: Sequence[str]) -> Path:
    """Make ``out_dir`` ready for a new set: refuse or empty an existing one, write the
    manifest, create ``logs/`` and ``models/``.

    Parameters
    ----------
    out_dir : path
        Created with its parents; an existing folder is refused unless ``overwrite``, and
        then emptied only if it is a set graspkb wrote (:func:`demo_set_contents`).
    overwrite : bool
    planned : sequence of str
        The files the run will write (:func:`planned_files`), listed in the manifest first,
        so that an interrupted run's folder is still recognised (and replaced) as a set.

    Returns
    -------
    Path
        The folder.

    Raises
    ------
    FileExistsError, NotADirectoryError
        One line naming the folder and the fix.
    """
    out = Path(out_dir)
    if out.exists():
        entries = demo_set_contents(out)  # refuses a file, or a folder not a set of ours
        if not overwrite:
            raise FileExistsError(f"output folder {out} exists; pass --overwrite "
                                  "(overwrite=True) to replace it")
        _remove_demo_set(entries)
    out.mkdir(parents=True, exist_ok=True)
    # written whole or not at all (a run killed mid-write leaves no truncated manifest)
    with atomic_write(out / DEMO_MANIFEST, "w") as fh:
        fh.write(json.dumps({"graspkb": MANIFEST_MARK, "version": 1, "files": list(planned)},
                            indent=1))
    for folder in _SUBFOLDERS:
        (out / folder).mkdir()
    return out
