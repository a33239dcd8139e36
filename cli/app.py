"""The ``localize`` application: global options and the subcommands."""

from __future__ import annotations

import logging
import sys

import typer
from localize_cli.errors import LocalizeGroup, handles_errors, state

app = typer.Typer(
    name="localize",
    cls=LocalizeGroup,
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
) -> None:
    """Global options, shared by every subcommand."""
    state["debug"] = debug
    state["quiet"] = quiet
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    logging.basicConfig(level=level, format="localize: %(message)s", stream=sys.stderr, force=True)


def _register() -> None:
    # One module per subcommand; each is wrapped by the shared error boundary.
    from localize_cli import bearings, mapcmd, simulate, sivia, track

    app.command("sivia")(handles_errors(sivia.sivia_command))
    app.command("bearings")(handles_errors(bearings.bearings_command))
    app.command("simulate")(handles_errors(simulate.simulate_command))
    app.command("track")(handles_errors(track.track_command))
    app.add_typer(mapcmd.map_app, name="map")


_register()


def main() -> None:
    """Console-script entry point."""
    app(prog_name="localize")
