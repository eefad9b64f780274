"""The ``graspkb`` command line.

Subcommands live in ``synthesis/commands/``: every module there that defines
``register(subparsers)`` is picked up. ``register`` adds its parsers and sets
``func=run`` on each, where ``run(args) -> int`` returns the exit status. Command
modules keep heavy imports (pybullet, matplotlib, trimesh, scikit-learn) inside ``run``
so that ``graspkb --help`` is fast.

Exit status: 0 success; 1 a valid request with no result (e.g. every grasp
infeasible); 2 a user error (bad file, bad option, bad knowledge base), printed as one
line on stderr without a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import pkgutil
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["main", "build_parser", "UsageError"]

# Options naming a file a command writes: their folders are created, as `-o out/x.json`
# users expect, and each path is checked to be writable before the command runs, so a bad
# path fails before the work, not after it (a store_true `--json` is a flag, not a path,
# and is left alone). An option whose metavar names a DIR may be a folder.
_OUTPUT_OPTIONS = ("output", "json", "plot", "export", "record", "transform")

EXIT_OK = 0
EXIT_NO_RESULT = 1
EXIT_USER_ERROR = 2


class UsageError(ValueError):
    """A user error detected by a command (bad combination of options, …)."""


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("graspkb")
    except Exception:  # not installed (running from a source tree)
        return "0+unknown"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="graspkb",
        description="Knowledge-based robot grasp synthesis from human demonstrations.",
    )
    parser.add_argument("--version", action="version", version=f"graspkb {_version()}")
    verbosity = parser.add_mutually_exclusive_group()
    verbosity.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    verbosity.add_argument("-q", "--quiet", action="store_true", help="only errors")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")

    from . import commands

    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(subparsers)
    return parser


def _folder_outputs(parser: argparse.ArgumentParser) -> dict[Any, set[str]]:
    """For each command's ``func``, its output options that may name a folder (metavar
    ``DIR``, ``OUT.gif|DIR``)."""
    out: dict[Any, set[str]] = {}
    stack = [parser]
    while stack:
        p = stack.pop()
        func = p.get_default("func")
        if func is not None:
            out[func] = {a.dest for a in p._actions if a.dest in _OUTPUT_OPTIONS
                         and "DIR" in str(a.metavar or "")}
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                stack.extend(action.choices.values())
    return out


def _check_output(value: str, folder_ok: bool) -> None:
    """Make the folder of an output path and check that the path can be written: a file
    that exists opens for appending, a new one could be created (a probe file in its
    folder), an existing device or pipe (``/dev/stdout``, ``/dev/null``) is writable by
    this user, and it is not a directory unless the option writes one."""
    path = Path(value)
    if path.is_dir() and not folder_ok:
        raise ValueError(f"cannot write {value}: it is a directory; give a file name")
    if path.exists() and not path.is_file() and not path.is_dir():
        # no probe file beside it: its folder (/dev) is the system's, not the user's
        if not os.access(path, os.W_OK):
            raise ValueError(f"cannot write {value}: it is not writable by this user")
        return
    folder = path if path.is_dir() else path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"cannot write {value}: cannot make its folder {folder} "
                         f"({exc.strerror or exc})") from None
    try:
        if path.is_file():
            with open(path, "ab"):
                pass
        else:
            with tempfile.TemporaryFile(dir=folder):
                pass
    except OSError as exc:
        where = path if path.is_file() else f"its folder {folder}"
        raise ValueError(f"cannot write {value}: {where} is not writable "
                         f"({exc.strerror or exc})") from None


def _configure_logging(verbose: int, quiet: bool) -> None:
    level = logging.ERROR if quiet else (logging.DEBUG if verbose > 1 else
                                         logging.INFO if verbose == 1 else logging.WARNING)
    logging.basicConfig(level=level, format="graspkb: %(levelname)s: %(message)s")
    # Third-party chatter stays at warning level unless -vv.
    if verbose < 2:
        for name in ("trimesh", "matplotlib", "PIL"):
            logging.getLogger(name).setLevel(logging.WARNING)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return (and, as a console script, exit with) the status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_USER_ERROR
    _configure_logging(args.verbose, args.quiet)
    try:
        folders = _folder_outputs(parser).get(args.func, set())
        for option in _OUTPUT_OPTIONS:
            value = getattr(args, option, None)
            if isinstance(value, str) and value:
                _check_output(value, option in folders)
        status = args.func(args)
    except BrokenPipeError:
        # The reader (`graspkb kb show KB | head`) went away: not an error of ours.
        # Point stdout at devnull so the interpreter's final flush does not raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except (ValueError, OSError) as exc:  # missing, unreadable or unwritable files too
        message = str(exc) or exc.__class__.__name__
        if isinstance(exc, OSError) and exc.filename and exc.strerror:
            # the system's wording, not "[Errno 2] No such file or directory: 'x'"
            message = f"{exc.filename}: {exc.strerror}"
        print(f"graspkb: error: {message.splitlines()[0]}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("graspkb: interrupted", file=sys.stderr)
        return 130
    return EXIT_OK if status is None else int(status)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
