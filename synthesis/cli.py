"""The ``graspkb`` command line.

Subcommands live in ``synthesis/commands/``: every module there that defines
``register(subparsers)`` is picked up. ``register`` adds its parsers and sets
``func=run`` on each, where ``run(args) -> int`` returns the exit status. Command
modules keep heavy imports (pybullet, matplotlib, trimesh, scikit-learn) inside ``run``
so that ``graspkb --help`` is fast.

Exit status: 0 success; 1 a valid request with no result (e.g. every grasp
infeasible); 2 a user error (bad file, bad option, bad knowledge base), printed as one
line on stderr without a traceback; 3 an internal error (a bug of graspkb), printed as
one line naming the exception (``-v`` adds the traceback); 130 interrupted.

Before a command runs, :func:`main` refuses an output path that is one of the command's
input files (the same path, or the same file through a hard or symbolic link), so no
command writes over what it reads.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import pkgutil
import sys
import tempfile
import traceback
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from graspkb.synthesis.errors import (
    EXIT_INTERNAL_ERROR,
    EXIT_OK,
    EXIT_USER_ERROR,
    UsageError,
)

__all__ = ["main", "build_parser", "Parser", "UsageError"]

# Options naming a file a command writes: their folders are created, as `-o out/x.json`
# users expect, and each path is checked to be writable before the command runs, so a bad
# path fails before the work, not after it (a store_true `--json` is a flag, not a path,
# and is left alone). An option whose metavar names a DIR may be a folder.
_OUTPUT_OPTIONS = ("output", "json", "plot", "export", "record", "transform")


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("graspkb")
    except Exception:  # not installed (running from a source tree)
        return "0+unknown"


class Parser(argparse.ArgumentParser):
    """An argument parser whose every error is one line naming the command, and exit 2.

    ``graspkb query: error: --task juggle is not one of pick_place, pick_lift, pick_pour
    (graspkb query -h for help)``: argparse's usage block is left out (``-h`` shows it),
    and subparsers (``add_subparsers`` makes them of this class too) report their own
    unknown options under their own name.
    """

    def error(self, message: str) -> None:  # type: ignore[override]
        """Print ``message`` as one line naming the command, then exit with status 2.

        Parameters
        ----------
        message : str
            argparse's message (possibly several lines: they are joined into one).

        Raises
        ------
        SystemExit
            Always, with ``EXIT_USER_ERROR`` (2).
        """
        line = " ".join(str(message).split())  # one line, whatever argparse built
        self.exit(EXIT_USER_ERROR, f"{self.prog}: error: {line} ({self.prog} -h for help)\n")

    def _check_value(self, action: argparse.Action, value: Any) -> None:
        if action.choices is not None and value not in action.choices:
            if action.option_strings:
                name = max(action.option_strings, key=len)
            else:
                name = action.metavar or action.dest
            choices = ", ".join(map(str, action.choices))
            if isinstance(action, argparse._SubParsersAction):
                raise argparse.ArgumentError(None, f"{value} is not a command; the commands "
                                                   f"are {choices}")
            raise argparse.ArgumentError(None, f"{name} {value} is not one of {choices}")

    def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
        """As :meth:`argparse.ArgumentParser.parse_known_args`; a subcommand refuses extras.

        Parameters
        ----------
        args : sequence of str, optional
            The words to parse; None parses ``sys.argv[1:]``.
        namespace : argparse.Namespace, optional
            The namespace to fill; None makes a new one.

        Returns
        -------
        parsed : argparse.Namespace
            The parsed options.
        extras : list of str
            The words not parsed (always empty for a subcommand).

        Raises
        ------
        SystemExit
            A subcommand got unknown options (via :meth:`error`, status 2).
        """
        parsed, extras = super().parse_known_args(args, namespace)
        if extras and getattr(self, "_graspkb_subcommand", False):
            # a subcommand's unknown option, reported by the subcommand, not the top
            self.error(f"unrecognized arguments: {' '.join(extras)}")
        return parsed, extras


def _mark_subcommands(parser: argparse.ArgumentParser) -> None:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                sub._graspkb_subcommand = True  # type: ignore[attr-defined]
                _mark_subcommands(sub)


def build_parser() -> argparse.ArgumentParser:
    """The ``graspkb`` parser, with every command of :mod:`synthesis.commands` registered.

    Each module of ``synthesis/commands/`` not starting with ``_`` that defines
    ``register(subparsers)`` adds its subcommands, in the modules' alphabetical order.

    Returns
    -------
    argparse.ArgumentParser
        A :class:`Parser`; every subcommand's errors are one line, exit status 2.
    """
    parser = Parser(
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
    _mark_subcommands(parser)
    return parser


def _command_parsers(parser: argparse.ArgumentParser) -> dict[Any, argparse.ArgumentParser]:
    """Each command's ``func`` and the (sub)parser that sets it."""
    out: dict[Any, argparse.ArgumentParser] = {}
    stack = [parser]
    while stack:
        p = stack.pop()
        func = p.get_default("func")
        if func is not None:
            out[func] = p
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                stack.extend(action.choices.values())
    return out


def _folder_outputs(command: argparse.ArgumentParser | None) -> set[str]:
    """A command's output options that may name a folder (metavar ``DIR``,
    ``OUT.gif|DIR``)."""
    if command is None:
        return set()
    return {a.dest for a in command._actions if a.dest in _OUTPUT_OPTIONS
            and "DIR" in str(a.metavar or "")}


def _option_name(command: argparse.ArgumentParser | None, dest: str) -> str:
    """``--json``, ``-o/--output`` as ``--output``, a positional by its metavar."""
    for action in [] if command is None else command._actions:
        if action.dest == dest:
            if action.option_strings:
                return max(action.option_strings, key=len)
            return str(action.metavar or action.dest).upper()
    return dest


def _input_files(args: argparse.Namespace) -> Iterator[tuple[str, str]]:
    """``(dest, path)`` of every value of ``args`` that names an existing file and is not
    an output option: the files a command reads (positional files, ``--grasps``,
    ``--frame``, ``--kb``, ...), found from the values, whatever the command."""
    for dest, value in vars(args).items():
        if dest in _OUTPUT_OPTIONS or dest == "command" or dest.endswith("_command"):
            continue
        for item in value if isinstance(value, (list, tuple)) else (value,):
            if isinstance(item, (str, os.PathLike)) and str(item) and os.path.isfile(item):
                yield dest, str(item)


def _check_outputs_are_not_inputs(args: argparse.Namespace,
                                  command: argparse.ArgumentParser | None) -> None:
    """Refuse an output that is an input file of the command (the same path, or the
    same file through a hard or symbolic link), or two outputs that are one file."""
    from graspkb.kb.files import same_file

    outputs = [(o, str(getattr(args, o))) for o in _OUTPUT_OPTIONS
               if isinstance(getattr(args, o, None), str) and getattr(args, o)]
    inputs = list(_input_files(args))
    for option, out in outputs:
        for dest, path in inputs:
            if same_file(out, path):
                via = "" if os.path.abspath(out) == os.path.abspath(path) else \
                    " (the same file through a link)"
                raise UsageError(f"{_option_name(command, option)} {out} is the input "
                                 f"{_option_name(command, dest)} {path}{via}: writing it "
                                 "would destroy what the command reads; name another "
                                 "output file")
    for i, (first, a) in enumerate(outputs):
        for second, b in outputs[i + 1:]:
            if os.path.realpath(a) == os.path.realpath(b) or same_file(a, b):
                raise UsageError(f"{_option_name(command, first)} {a} and "
                                 f"{_option_name(command, second)} {b} are the same file; "
                                 "give each output its own name")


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
    """Run the command line; return (and, as a console script, exit with) the status.

    Parameters
    ----------
    argv : sequence of str, optional
        The words after ``graspkb``; None reads ``sys.argv[1:]``.

    Returns
    -------
    int
        ``EXIT_OK`` (0); ``EXIT_NO_RESULT`` (1) for a valid request without a result;
        ``EXIT_USER_ERROR`` (2) for a user error (``ValueError`` or ``OSError``, printed
        as one ``graspkb: error: ...`` line) or no command; 130 when interrupted;
        ``EXIT_INTERNAL_ERROR`` (3) for a bug (the traceback with ``-v``).

    Raises
    ------
    SystemExit
        From argparse: ``-h``, ``--version`` (status 0) or a malformed option (status 2).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_USER_ERROR
    _configure_logging(args.verbose, args.quiet)
    command = _command_parsers(parser).get(args.func)
    try:
        _check_outputs_are_not_inputs(args, command)
        folders = _folder_outputs(command)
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
    except Exception as exc:  # a bug of ours: one line, the traceback with -v
        if args.verbose:
            traceback.print_exc()
        first = (str(exc).splitlines() or [""])[0][:200]
        detail = f"{exc.__class__.__name__}: {first}" if first else exc.__class__.__name__
        hint = "" if args.verbose else "; rerun with -v for the traceback"
        print(f"graspkb: error: internal error ({detail}){hint}", file=sys.stderr)
        return EXIT_INTERNAL_ERROR
    return EXIT_OK if status is None else int(status)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
