"""The ``localize`` application: global options and the subcommands."""

from __future__ import annotations

import logging
import sys
from typing import Any

import typer
from localize_cli.errors import LocalizeCommand, LocalizeGroup, handles_errors, state

#: The global flags, accepted before or after the subcommand.
_GLOBAL_FLAGS = frozenset({"-q", "--quiet", "-v", "--verbose", "-vv", "-vvv", "--debug"})


class _Group(LocalizeGroup):
    """The command group, with the global flags also accepted after the subcommand."""

    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
        # `localize sivia ... -q` is as natural as `localize -q sivia ...`: the global
        # flags (which take no value) are moved before the subcommand; `--` ends the search.
        end = args.index("--") if "--" in args else len(args)
        flags = [a for a in args[:end] if a in _GLOBAL_FLAGS]
        rest = [a for a in args[:end] if a not in _GLOBAL_FLAGS]
        return super().parse_args(ctx, flags + rest + args[end:])


def _version(value: bool) -> None:
    if value:
        import localizer

        sys.stdout.write(f"localize {localizer.__version__}\n")
        raise typer.Exit(0)


app = typer.Typer(
    name="localize",
    cls=_Group,
    help="Where is the robot? Guaranteed pose sets from ranges (sivia), poses from bearings.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)


@app.callback()
def _global(
    verbose: int = typer.Option(0, "--verbose", "-v", count=True, help="More log output on stderr."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Only errors on stderr."),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks for errors."),
    show_version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Global options, shared by every subcommand."""
    state["debug"] = debug
    state["quiet"] = quiet
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    logging.basicConfig(level=level, format="localize: %(message)s", stream=sys.stderr, force=True)


def _register() -> None:
    # One module per subcommand; each is wrapped by the shared error boundary.
    from localize_cli import bearings, mapcmd, simulate, sivia, track

    app.command("sivia", cls=LocalizeCommand)(handles_errors(sivia.sivia_command))
    app.command("bearings", cls=LocalizeCommand)(handles_errors(bearings.bearings_command))
    app.command("simulate", cls=LocalizeCommand)(handles_errors(simulate.simulate_command))
    app.command("track", cls=LocalizeCommand)(handles_errors(track.track_command))
    app.add_typer(mapcmd.map_app, name="map")


_register()


def main() -> None:
    """Console-script entry point."""
    app(prog_name="localize")
