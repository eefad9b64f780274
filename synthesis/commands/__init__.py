"""Subcommands of ``graspkb``: one module per group, each with ``register(subparsers)``.

See :mod:`synthesis.cli` for the contract.
"""

import argparse


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0 (a scale, a voxel size).

    Parameters
    ----------
    text : str
        The option's word on the command line.

    Returns
    -------
    float

    Raises
    ------
    argparse.ArgumentTypeError
        ``text`` is not such a number (argparse reports it as a one-line usage error).
    """
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def seed(text: str) -> int:
    """argparse type: a random seed, an integer >= 0 (numpy's generators refuse negatives).

    Parameters
    ----------
    text : str
        The option's word on the command line.

    Returns
    -------
    int

    Raises
    ------
    argparse.ArgumentTypeError
        ``text`` is not such a number (argparse reports it as a one-line usage error).
    """
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value


def count(text: str) -> int:
    """argparse type: a count, an integer >= 0.

    Parameters
    ----------
    text : str
        The option's word on the command line.

    Returns
    -------
    int

    Raises
    ------
    argparse.ArgumentTypeError
        ``text`` is not such a number (argparse reports it as a one-line usage error).
    """
    return seed(text)


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (instances, workers).

    Parameters
    ----------
    text : str
        The option's word on the command line.

    Returns
    -------
    int

    Raises
    ------
    argparse.ArgumentTypeError
        ``text`` is not such a number (argparse reports it as a one-line usage error).
    """
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value
