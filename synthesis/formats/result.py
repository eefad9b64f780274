"""The execution-result format: ``graspkb execute --json``, read by ``graspkb feedback``
and ``graspkb replay``.

The fields are documented, and checked, by
``graspkb/synthesis/formats/schemas/execution_result.schema.json``. The writer,
:func:`synthesis.execution.result_json`, lives beside the simulation whose attempts it
records; the attempts' own fields are checked by their readers (the rank pool's
:func:`synthesis.ranking.record_feedback`, the replay's ``GraspSpec``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from graspkb.synthesis.formats.documents import (
    check_format,
    document_errors,
    is_positive,
    read_document,
    validate,
)

__all__ = [
    "RESULT_FORMAT",
    "RESULT_VERSION",
    "ExecutionResult",
    "check_replayable",
    "read_execution_result",
    "read_result",
]

RESULT_FORMAT = "execution-result"
RESULT_VERSION = 1  # what synthesis.execution.result_json writes and this reads
SCHEMA = "execution_result"


class ExecutionResult(dict):
    """A parsed execution result (a plain dict of the file's keys) that remembers its file.

    And the file's SHA-256, so that :func:`synthesis.ranking.record_feedback` counts one
    file once.
    """

    path: Path | None = None
    sha256: str | None = None


def read_execution_result(path: str | Path) -> ExecutionResult:
    """Read and validate an execution-result JSON (``graspkb execute --json``).

    Version :data:`RESULT_VERSION`, or none in a hand-written one, checked against its
    schema.

    Parameters
    ----------
    path : str or Path
        The execution result.

    Returns
    -------
    ExecutionResult
        The file's keys, with its path and SHA-256.

    Raises
    ------
    ValueError, OSError
        A missing, unreadable or malformed file, or a ``scale`` that is not a finite
        number > 0, naming the file.
    """
    from graspkb.kb.files import file_sha256

    path = Path(path)
    data = read_document(path, "execution result")
    with document_errors(path, "execution result"):
        check_format(data, path, RESULT_FORMAT, "execution result",
                     version=RESULT_VERSION, version_optional=True)
        validate(data, SCHEMA, path)
        scale = data.get("scale")
        if scale is not None and not is_positive(scale):  # NaN, infinity: JSON numbers
            raise ValueError(f"{path}: scale: must be a finite number > 0, got "
                             f"{scale!r:.40}")
    out = ExecutionResult(data)
    out.path = path
    out.sha256 = file_sha256(path)
    return out


def read_result(path: str | Path) -> ExecutionResult:
    """:func:`read_execution_result`, whatever is wrong with the file one line naming it.

    Parameters
    ----------
    path : str or Path
        The execution result.

    Returns
    -------
    ExecutionResult

    Raises
    ------
    ValueError, OSError
        Anything wrong with the file, as one line naming it.
    """
    with document_errors(path, "execution result"):
        return read_execution_result(path)


def check_replayable(doc: Any, path: str | Path) -> list[dict[str, Any]]:
    """The attempts of a result that ``graspkb replay`` can run.

    At least one, each with its rank and grasp type: the schema's ``$defs/replayable``.

    Parameters
    ----------
    doc : object
        A parsed execution result.
    path : str or Path
        Its file, for the message.

    Returns
    -------
    list of dict
        ``doc["attempts"]``.

    Raises
    ------
    ValueError
        No replayable attempt, one line naming the file and the field.
    """
    validate(doc, SCHEMA, path, definition="replayable")
    return doc["attempts"]
