"""The one boundary where library exceptions become exit codes.

Every subcommand is wrapped by :func:`handles_errors`: an :class:`InputError`
is one line on stderr and exit 2, an empty feasible set exit 1, Ctrl-C exit
130, and anything else (a bug) one line and exit 3. Tracebacks only with
``--debug``.
"""

from __future__ import annotations

import functools
import sys
import traceback
from collections.abc import Callable
from typing import Any, TypeVar

import typer

from localizer.errors import LocalizeError

EXIT_INTERRUPTED = 130
EXIT_INTERNAL = 3

F = TypeVar("F", bound=Callable[..., Any])

state: dict[str, bool] = {"debug": False}


def _fail(message: str, code: int) -> None:
    if state["debug"]:
        traceback.print_exc(file=sys.stderr)
    sys.stderr.write(message + "\n")
    sys.stderr.flush()
    raise typer.Exit(code)


def handles_errors(fn: F) -> F:
    """Wrap a command so that exceptions map to exit codes at one place."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except typer.Exit:
            raise
        except LocalizeError as exc:
            _fail(f"localize: error: {exc}", exc.exit_code)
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
