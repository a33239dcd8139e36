"""The one boundary where exceptions become exit codes.

Every subcommand is wrapped by :func:`handles_errors`: an :class:`InputError`
is one line on stderr and exit 2, an empty feasible set exit 1, Ctrl-C exit
130, and anything else (a bug) one line and exit 3. Tracebacks only with
``--debug``. Command-line usage errors (an unknown option, a missing
argument), found before any command runs, are one line and exit 2 too: the
application's group, :class:`LocalizeGroup`, reports them.
"""

from __future__ import annotations

import functools
import sys
import traceback
from collections.abc import Callable
from typing import Any, TypeVar

import typer
from localize_cli.coercion import PlainCoercion
from localize_cli.options import OptionValueError
from typer import _click
from typer.core import TyperCommand, TyperGroup

from localizer.errors import InconsistentDataError, LocalizeError, OptionError, one_line

EXIT_INTERRUPTED = 130
EXIT_INTERNAL = 3
EXIT_BAD_INPUT = 2
EXIT_INCONSISTENT = 1


def exit_status(exc: LocalizeError) -> int:
    """The exit status of a library error: bad input 2, data the map cannot explain 1."""
    if isinstance(exc, InconsistentDataError):
        return EXIT_INCONSISTENT
    return EXIT_BAD_INPUT


F = TypeVar("F", bound=Callable[..., Any])

state: dict[str, bool] = {"debug": False}


def _fail(message: str, code: int) -> None:
    if state["debug"]:
        traceback.print_exc(file=sys.stderr)
    sys.stderr.write(one_line(message) + "\n")
    sys.stderr.flush()
    raise typer.Exit(code)


def _fail_quietly(message: str) -> None:
    if state["debug"]:
        traceback.print_exc(file=sys.stderr)
    sys.stderr.write(one_line(message) + "\n")


def handles_errors(fn: F) -> F:
    """Wrap a command so that exceptions map to exit codes at one place."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except typer.Exit:
            raise
        except OptionError as exc:
            # The library names its parameter; here it is the flag of the same name.
            _fail(f"localize: error: --{exc.option.replace('_', '-')}: {exc.message}", EXIT_BAD_INPUT)
        except LocalizeError as exc:
            _fail(f"localize: error: {exc}", exit_status(exc))
        except KeyboardInterrupt:
            _fail("localize: interrupted", EXIT_INTERRUPTED)
        except BrokenPipeError:
            raise typer.Exit(EXIT_INTERNAL) from None
        except Exception as exc:  # a bug: one line, the trace on request
            _fail(
                f"localize: internal error: {type(exc).__name__}: {exc} "
                "(rerun with --debug for the traceback)",
                EXIT_INTERNAL,
            )
        return None

    return wrapper  # type: ignore[return-value]


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _usage_line(exc: _click.exceptions.UsageError) -> str:
    """``localize: error: sivia: No such option: --bogus (see 'localize sivia --help')``."""
    ctx = exc.ctx
    path = ctx.command_path if ctx is not None else "localize"
    command = path.partition(" ")[2]
    where = f"{command}: " if command else ""
    return f"localize: error: {where}{_one_line(exc.format_message())} (see '{path} --help')"


class LocalizeGroup(PlainCoercion, TyperGroup):
    """The application's command group: every failure is one line on stderr and an exit status.

    Click prints a usage error as a block (usage, hint, message); here it is one
    line and exit 2, for scripts that log stderr. ``--help``, and a bare
    ``localize`` (which shows the help), work as usual.
    """

    def main(self, *args: Any, standalone_mode: bool = True, **kwargs: Any) -> Any:
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        if len(args) < 2:  # main(args, prog_name, ...): name the program unless the caller did
            kwargs.setdefault("prog_name", "localize")
        code = 0
        try:
            rv = super().main(*args, standalone_mode=False, **kwargs)
            # Non-standalone click returns the code of a typer.Exit, else the command's value.
            code = rv if isinstance(rv, int) else 0
        except OptionValueError as exc:
            # An option's value, refused by its parser before the command ran.
            _fail_quietly(f"localize: error: {exc.error}")
            code = EXIT_BAD_INPUT
        except _click.exceptions.NoArgsIsHelpError as exc:
            exc.show()
            code = exc.exit_code
        except _click.exceptions.UsageError as exc:
            sys.stderr.write(_usage_line(exc) + "\n")
            code = 2
        except _click.exceptions.ClickException as exc:
            sys.stderr.write(f"localize: error: {_one_line(exc.format_message())}\n")
            code = exc.exit_code
        except (_click.exceptions.Abort, KeyboardInterrupt):
            sys.stderr.write("localize: interrupted\n")
            code = EXIT_INTERRUPTED
        sys.stderr.flush()
        sys.exit(code)


class LocalizeCommand(PlainCoercion, TyperCommand):
    """A subcommand: typer's, with its option values converted directly."""


class SubcommandGroup(PlainCoercion, TyperGroup):
    """A group below the application (``localize map``): typer's, values converted directly."""
