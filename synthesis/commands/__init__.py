"""Subcommands of ``graspkb``: one module per group, each with ``register(subparsers)``.

See :mod:`synthesis.cli` for the contract.
"""

import argparse


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0 (a scale, a voxel size)."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value
