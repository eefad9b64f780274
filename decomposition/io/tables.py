"""Numbers written as text (ASCII PLY and PCD bodies, XYZ/CSV/TXT, OBJ/STL/OFF vertices),
read in bulk, with a message naming the first bad line but never its text."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ["NumberedLines", "split_words", "numeric_table", "numbered_body", "numbered_rows",
           "parse_floats"]

# Called only when a row is bad: the (line number, text) pairs the message searches.
NumberedLines = Callable[[], list[tuple[int, str]]]


def split_words(line: str, delimiter: str | None) -> list[str]:
    """The values of one line: split at ``delimiter`` (and stripped), or at whitespace.

    Parameters
    ----------
    line : str
        One line of a text table.
    delimiter : str or None
        The separator of values; None (or empty) splits at runs of whitespace.

    Returns
    -------
    list of str
        The line's values, in order.
    """
    return [w.strip() for w in line.split(delimiter)] if delimiter else line.split()


def _row_error(path: Path, numbered: list[tuple[int, str]], expected: int | None,
               delimiter: str | None = None) -> ValueError:
    """The first bad row of a numeric table, said without repeating its text."""
    for number, line in numbered:
        words = split_words(line.split("#", 1)[0], delimiter)
        if expected is not None and len(words) != expected:
            return ValueError(f"{path}: line {number} has {len(words)} values, expected "
                              f"{expected}")
        for j, word in enumerate(words, start=1):
            try:
                float(word)
            except ValueError:
                return ValueError(f"{path}: line {number}: value {j} is not a number")
        if expected is None:
            expected = len(words)
    return ValueError(f"{path}: malformed numeric rows (each line must hold the same number "
                      "of decimal numbers)")


def numeric_table(path: Path, lines: list[str], numbered: NumberedLines,
                  expected: int | None, delimiter: str | None = None) -> NDArray[np.float64]:
    """Rows of numbers as a float64 table.

    Parameters
    ----------
    path : Path
        The file, for the message.
    lines : list of str
        One row a line, no blank lines.
    numbered : callable
        ``numbered()`` gives the (line number, text) pairs of the rows, for the message when
        a row is bad (so the common case never numbers them).
    expected : int or None
        Values a row must hold; None: as many as the first.
    delimiter : str or None
        Between values; None: whitespace.

    Returns
    -------
    ndarray, shape (len(lines), expected), float64

    Raises
    ------
    ValueError
        A row with another number of values, or a value that is no number, naming its line.
    """
    if not lines:  # loadtxt would warn of no data
        return np.empty((0, expected or 0))
    try:
        table = np.loadtxt(lines, dtype=np.float64, ndmin=2, delimiter=delimiter)
    except ValueError:
        raise _row_error(path, numbered(), expected, delimiter) from None
    if expected is not None and table.shape[1] != expected:
        raise _row_error(path, numbered(), expected, delimiter)
    return table


def numbered_body(body: str, first_line: int) -> NumberedLines:
    """The ``numbered`` argument of :func:`numeric_table` for the non-blank lines of ``body``.

    Parameters
    ----------
    body : str
        The table's text, blank lines included.
    first_line : int
        The line number (1-based, in the file) of the first line of ``body``.

    Returns
    -------
    NumberedLines
        A callable returning ``(line number, line)`` for each non-blank line of ``body``
        (called only to name a bad line in a message).
    """
    return lambda: [(first_line + k, ln) for k, ln in enumerate(body.splitlines())
                    if ln.strip()]


def numbered_rows(rows: list[str], first_line: int) -> NumberedLines:
    """The ``numbered`` argument of :func:`numeric_table` for ``rows``, one a line.

    Parameters
    ----------
    rows : list of str
        The table's lines, in order.
    first_line : int
        The line number (1-based, in the file) of ``rows[0]``.

    Returns
    -------
    NumberedLines
        A callable returning ``(line number, row)`` for each row.
    """
    return lambda: list(enumerate(rows, start=first_line))


def parse_floats(path: Path, words: list[str],
                 numbers: Callable[[int], int]) -> NDArray[np.float64]:
    """Coordinate words as floats, or the line of the first that is no number.

    Parameters
    ----------
    path : Path
        The file, for the message.
    words : list of str
        The coordinates, in order.
    numbers : callable
        ``numbers(k)`` is the line number of word ``k``.

    Returns
    -------
    ndarray, shape (len(words),), float64

    Raises
    ------
    ValueError
        A word is no number, naming its line.
    """
    try:
        return np.array(words, dtype=np.float64)
    except ValueError:
        for k, word in enumerate(words):
            try:
                float(word)
            except ValueError:
                raise ValueError(f"{path}: line {numbers(k)}: a vertex coordinate is not a "
                                 "number") from None
        raise ValueError(f"{path}: a vertex coordinate is not a number") from None
