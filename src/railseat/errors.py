"""Errors of railseat and how each becomes an exit code.

Two kinds: an :class:`InputError` is the user's to fix (a bad value, file or option;
exit status 2), a :class:`RuntimeFailure` happened while computing (a diverged run, failed
study runs; exit status 1). Both carry a one-line message that says which input and what
to do. ``ValueError`` and ``OSError`` raised by the standard library on user input are
mapped to exit 2 by the CLI as well.
"""

from __future__ import annotations

__all__ = ["EXIT_INPUT", "EXIT_RUNTIME", "InputError", "RailseatError", "RuntimeFailure",
           "exit_code", "failure"]

EXIT_RUNTIME = 1
EXIT_INPUT = 2


class RailseatError(Exception):
    """Base of the errors railseat raises on purpose."""

    exit_code = EXIT_RUNTIME


class InputError(RailseatError, ValueError):
    """Bad input: a value, a file, an option (exit status 2)."""

    exit_code = EXIT_INPUT


class RuntimeFailure(RailseatError, RuntimeError):
    """A computation failed (exit status 1)."""

    exit_code = EXIT_RUNTIME


def exit_code(exc: BaseException) -> int:
    """The exit status for an exception reaching the command line."""
    if isinstance(exc, RailseatError):
        return exc.exit_code
    if isinstance(exc, ValueError | OSError | LookupError):
        return EXIT_INPUT
    return EXIT_RUNTIME


def failure(exc: BaseException) -> tuple[int, str]:
    """(exit status, one-line message) of an exception reaching the command line: its own
    message for railseat's errors and the standard library's input errors, else a line that
    names it as a bug to report."""
    msg = str(exc) or type(exc).__name__
    if not isinstance(exc, RailseatError | ValueError | OSError | LookupError):
        msg = (f"unexpected {type(exc).__name__}: {msg} (a bug in railseat: please report "
               "it with RAILSEAT_DEBUG=1 output)")
    return exit_code(exc), msg
