"""What graspkb's JSON documents share: reading, the depth limit, the schema check, the
one-line errors and the files a document names.

Every reader runs the same steps: :func:`read_document` (valid UTF-8 JSON at most
:data:`MAX_DOCUMENT_DEPTH` deep), :func:`validate` (the format's JSON Schema, shipped in
``schemas/``), then the checks a schema cannot express (a 4 x 4 that is a rigid transform,
a part a grasp names that the object holds), all inside :func:`document_errors`, so that a
document makes graspkb raise nothing but a one-line ``ValueError`` (or ``OSError``)
naming the file.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = [
    "MAX_DOCUMENT_DEPTH",
    "check_depth",
    "check_format",
    "document_errors",
    "document_name",
    "document_path",
    "is_count",
    "is_positive",
    "read_document",
    "read_json",
    "schema",
    "validate",
]

# graspkb's documents nest at most 5 levels (a result's attempt pose rows); a document
# nested deeper than this is none of them, and is refused before a recursive check meets it.
MAX_DOCUMENT_DEPTH = 32


def is_count(value: Any) -> bool:
    """A JSON integer >= 0 (``true`` is no count, though Python's bool is an int).

    Parameters
    ----------
    value : object
        A parsed JSON value.

    Returns
    -------
    bool
    """
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def is_positive(value: Any) -> bool:
    """A finite JSON number > 0 (not a bool).

    Parameters
    ----------
    value : object
        A parsed JSON value.

    Returns
    -------
    bool
    """
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and 0 < value < float("inf"))


def read_json(path: str | Path) -> Any:
    """A JSON file's content, or a one-line error naming the file and what is wrong.

    Parameters
    ----------
    path : str or Path
        The JSON file (UTF-8).

    Returns
    -------
    object
        The parsed JSON.

    Raises
    ------
    FileNotFoundError, IsADirectoryError
        ``path`` is missing or a folder.
    ValueError
        Not UTF-8 text, or not valid JSON (with the line of the error).
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a directory, not a JSON file")
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found")
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError:
        raise ValueError(f"{path} is not a text file, so not JSON") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not valid JSON ({exc.msg} at line {exc.lineno})") from None


# ----------------------------------------------------------------------------- schemas


@cache
def schema(name: str) -> dict[str, Any]:
    """The JSON Schema of a format, as shipped in ``formats/schemas/<name>.schema.json``.

    The file is ``graspkb/synthesis/formats/schemas/<name>.schema.json``.

    Parameters
    ----------
    name : {"grasp_list", "execution_result", "frame"}
        The format.

    Returns
    -------
    dict
        The parsed schema (cached: do not modify it).
    """
    text = resources.files(__package__) / "schemas" / f"{name}.schema.json"
    return json.loads(text.read_text(encoding="utf-8"))


@cache
def _validator(name: str, definition: str | None) -> Any:
    """A draft 2020-12 validator of the schema ``name`` (or of its ``$defs/definition``),
    whose ``integer`` is a JSON integer only: ``true`` and ``1.0`` are none (as
    :func:`is_count` has it)."""
    from jsonschema import Draft202012Validator, validators

    checker = Draft202012Validator.TYPE_CHECKER.redefine(
        "integer", lambda _, v: isinstance(v, int) and not isinstance(v, bool))
    cls = validators.extend(Draft202012Validator, type_checker=checker)
    root = schema(name)
    if definition is not None:  # the definition, its references resolved in the root
        root = {"$defs": root["$defs"], "$ref": f"#/$defs/{definition}"}
    return cls(root)


_TYPE_WORDS = {"integer": "an integer", "number": "a number", "string": "text",
               "boolean": "true or false", "null": "null", "array": "a list",
               "object": "an object"}


def _shown(value: Any) -> str:
    """A value for a message: a short scalar as it is, a container by its kind only (a
    document's value is never echoed at length)."""
    if isinstance(value, (dict, list)):
        return "an object" if isinstance(value, dict) else f"a list of {len(value)}"
    text = json.dumps(value) if isinstance(value, (bool, type(None))) else repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _short(error: Any) -> str:
    """One short line for a jsonschema ``ValidationError`` (its own message may quote a
    large value)."""
    kind, expected, value = error.validator, error.validator_value, error.instance
    if kind == "type":
        kinds = [expected] if isinstance(expected, str) else list(expected)
        return f"must be {' or '.join(_TYPE_WORDS[k] for k in kinds)}, got {_shown(value)}"
    if kind == "required":
        missing = next((k for k in expected if k not in value), expected[0])
        return f"lacks \"{missing}\""
    if kind == "enum":
        shown = ", ".join("null" if v is None else str(v) for v in expected)
        return f"must be one of {shown}, got {_shown(value)}"
    if kind == "const":
        return f"must be {json.dumps(expected)}, got {_shown(value)}"
    words = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=",
             "exclusiveMaximum": "<"}
    if kind in words:
        return f"must be {words[kind]} {expected}, got {_shown(value)}"
    if kind in ("minItems", "maxItems"):
        bound = "at least" if kind == "minItems" else "at most"
        return f"must hold {bound} {expected} items, got {len(value)}"
    if kind == "pattern":
        return f"must match {expected}, got {_shown(value)}"
    return f"is not valid ({kind})"


def validate(data: Any, name: str, path: str | Path, definition: str | None = None) -> None:
    """Check a parsed document against its format's schema (:func:`schema`).

    Or raise a one-line ``ValueError`` ``"<file>: <field>: <what is wrong>"``.

    Parameters
    ----------
    data : object
        The parsed JSON (at most :data:`MAX_DOCUMENT_DEPTH` deep: :func:`read_document`).
    name : str
        The schema: ``"grasp_list"``, ``"execution_result"`` or ``"frame"``.
    path : str or Path
        The document's file, for the message.
    definition : str, optional
        Check against the schema's ``$defs/<definition>`` instead of the whole schema (what
        one reader needs beyond the format: a replayable execution result).

    Raises
    ------
    ValueError
        The first schema violation, naming ``path`` and the field.
    """
    from jsonschema.exceptions import best_match

    error = best_match(_validator(name, definition).iter_errors(data))
    if error is None:
        return
    where = "/".join(str(k) for k in error.absolute_path)
    raise ValueError(f"{path}: {where}: {_short(error)}" if where else
                     f"{path}: {_short(error)}")


# ----------------------------------------------------------------------------- reading


# What an exception of a malformed document's check means, in fixed words: its message
# (a key or a value of the file) is not repeated.
_MALFORMED = ((KeyError, "a required key is missing"),
              (IndexError, "a list is shorter than it must be"),
              (OverflowError, "a number is too large"),
              ((TypeError, AttributeError), "a value has the wrong type"))


@contextlib.contextmanager
def document_errors(path: str | Path, what: str) -> Iterator[None]:
    """Turn whatever goes wrong reading the document ``path`` into one line naming the file.

    A ``ValueError`` (an ``OSError`` stays one). Readers validate what they know; this
    catches what they did not foresee (a list where a number goes, a number beyond float
    range, nesting deeper than Python's recursion limit) at the document's boundary, so no
    document makes graspkb raise anything but ``ValueError`` or ``OSError``.

    Parameters
    ----------
    path : str or Path
        The document's file, for the message.
    what : str
        What the document is ("grasp list", "execution result"), for the message.

    Yields
    ------
    None
        The ``with`` block reads and checks the document.

    Raises
    ------
    ValueError
        Any error of the block but an ``OSError``, as one line naming ``path``.
    """
    try:
        yield
    except RecursionError:
        raise ValueError(f"{path} is nested too deeply to be a graspkb {what}") from None
    except ValueError as exc:
        lines = str(exc).splitlines() or [""]
        if len(lines) == 1 and Path(path).name in lines[0]:  # it names the file already
            raise
        raise ValueError(f"{path} is not a well-formed graspkb {what}: {lines[0][:200]}"
                         ) from None
    except OSError:
        raise
    except Exception as exc:  # noqa: BLE001 - the boundary: anything a document causes
        why = next((text for kinds, text in _MALFORMED if isinstance(exc, kinds)),
                   f"{type(exc).__name__}")
        raise ValueError(f"{path} is not a well-formed graspkb {what} ({why}); write it "
                         "with graspkb") from None


def check_depth(data: Any, path: str | Path, what: str,
                limit: int = MAX_DOCUMENT_DEPTH) -> None:
    """Refuse a parsed document whose lists and objects nest deeper than ``limit``.

    Iteratively, so the check itself meets no recursion limit.

    Parameters
    ----------
    data : object
        The parsed JSON.
    path : str or Path
        The document's file, for the message.
    what : str
        What the document is, for the message.
    limit : int
        The deepest nesting allowed.

    Raises
    ------
    ValueError
        ``data`` nests deeper than ``limit``.
    """
    stack = [(data, 1)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, (dict, list)):
            if depth > limit:
                raise ValueError(f"{path} nests lists or objects more than {limit} deep: not "
                                 f"a graspkb {what}")
            children = value.values() if isinstance(value, dict) else value
            stack.extend((child, depth + 1) for child in children)


def read_document(path: str | Path, what: str) -> Any:
    """A JSON document's content (:func:`read_json`), at most ``MAX_DOCUMENT_DEPTH`` deep.

    Any failure is one line naming the file (:func:`document_errors`).

    Parameters
    ----------
    path : str or Path
        The JSON file.
    what : str
        What the document is ("grasp list", "execution result"), for the messages.

    Returns
    -------
    object
        The parsed JSON, at most :data:`MAX_DOCUMENT_DEPTH` deep.

    Raises
    ------
    ValueError, OSError
        A missing or unreadable file, invalid JSON, or nesting too deep, naming ``path``.
    """
    with document_errors(path, what):
        data = read_json(path)
        check_depth(data, path, what)
    return data


def check_format(data: Any, path: str | Path, name: str, what: str, *, version: int = 1,
                 version_optional: bool = False, hint: str = "") -> None:
    """Check the ``"graspkb"`` tag (``name``) and the ``version`` of a document.

    Parameters
    ----------
    data : object
        The parsed JSON.
    path : str or Path
        The document's file, for the message.
    name : str
        The expected ``"graspkb"`` tag ("grasp_list", "execution_result", "frame").
    what : str
        What the document is, for the message.
    version : int
        The one version this graspkb reads.
    version_optional : bool
        The document may leave its version out (a hand-written execution result).
    hint : str
        How to write such a document, appended to the message.

    Raises
    ------
    ValueError
        A wrong or missing tag, or another version: one line naming the file and ``what``
        it is not.
    """
    if not isinstance(data, dict) or data.get("graspkb") != name:
        raise ValueError(f"{path} is not a graspkb {what} (expected \"graspkb\": "
                         f"\"{name}\"{hint})")
    got = data.get("version", version) if version_optional else data.get("version")
    if isinstance(got, bool) or got != version:
        raise ValueError(f"{path}: {what.replace(' ', '-')} version {got!r:.40} is not "
                         f"supported (expected {version})")


# ----------------------------------------------------------------------------- file names


def document_name(file: str | Path, document: str | Path) -> str:
    """How a document names ``file``: relative to the document's own folder.

    That is where :func:`document_path` looks, so the name resolves wherever the document
    is read from. A name that is no file (a bundled object's name) stays as it is.

    Parameters
    ----------
    file : str or Path
        The file the document refers to (a cloud, a grasp list), or a bundled name.
    document : str or Path
        The document being written.

    Returns
    -------
    str
        The relative path, an absolute one on another drive, or ``file`` unchanged.
    """
    if not Path(file).exists():
        return str(file)
    folder = os.path.dirname(os.path.abspath(document))
    try:
        return os.path.relpath(os.path.abspath(file), folder)
    except ValueError:  # another drive (Windows): no relative path
        return os.path.abspath(file)


def document_path(name: str, document: str | Path, *, allow_outside: bool = False,
                  what: str = "file") -> Path:
    """The file a document names, found only inside the document's own folder.

    ``name`` is relative to that folder, and neither ``..`` nor an absolute path nor a link
    leads out of it, unless ``allow_outside`` (the user's ``--allow-outside``). A document
    from elsewhere cannot make graspkb read any file.

    Parameters
    ----------
    name : str
        The file name as the document writes it.
    document : str or Path
        The document's file.
    allow_outside : bool
        Accept a file outside the document's folder.
    what : str
        What the file is ("cloud", "grasp list"), for the message.

    Returns
    -------
    Path
        The file.

    Raises
    ------
    ValueError
        A path outside the folder, naming the document and ``--allow-outside``; or a
        ``name`` that is no file name.
    """
    if not isinstance(name, str) or not name or "\0" in name:
        raise ValueError(f"{document}: the {what} it names is no file name")
    folder = Path(os.path.abspath(document)).parent
    candidate = Path(name) if Path(name).is_absolute() else folder / name
    if allow_outside:
        return candidate
    inside = folder.resolve()
    resolved = candidate.resolve()
    if resolved != inside and inside not in resolved.parents:
        raise ValueError(f"{document} names its {what} outside its own folder; graspkb "
                         f"follows such paths only with --allow-outside (or name the {what} "
                         "on the command line)")
    return candidate
