"""Subcommands of ``graspkb``: one module per group, each with ``register(subparsers)``.

See :mod:`synthesis.cli` for the contract.
"""
