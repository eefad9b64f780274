"""The exit statuses of ``graspkb`` and the user error a library function or a command may
raise for a bad combination of options; the CLI (:mod:`synthesis.cli`) and the command
modules import them from here, so no command module imports the CLI."""

__all__ = ["EXIT_INTERNAL_ERROR", "EXIT_NO_RESULT", "EXIT_OK", "EXIT_USER_ERROR", "UsageError"]

EXIT_OK = 0
EXIT_NO_RESULT = 1  # a valid request with no result (e.g. every grasp infeasible)
EXIT_USER_ERROR = 2
EXIT_INTERNAL_ERROR = 3


class UsageError(ValueError):
    """A user error detected by a command (bad combination of options, …): a one-line
    message naming the option, printed as ``graspkb: error: ...`` with exit status 2."""
