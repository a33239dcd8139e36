"""The ``localize`` application: global options and the subcommands."""

from __future__ import annotations

import logging
import sys
from typing import Any

import typer
from localize_cli.errors import LocalizeCommand, LocalizeGroup, handles_errors, state

#: The global flags, accepted before or after the subcommand.
_GLOBAL_FLAGS = frozenset({"-q", "--quiet", "-v", "--verbose", "-vv", "-vvv", "--debug"})


#: The subcommands, in the order ``--help`` lists them: their module and what it defines (a
#: command function, or the Typer of a group). A run imports only the one it names.
SUBCOMMANDS = {
    "sivia": ("localize_cli.sivia", "sivia_command"),
    "bearings": ("localize_cli.bearings", "bearings_command"),
    "simulate": ("localize_cli.simulate", "simulate_command"),
    "track": ("localize_cli.track", "track_command"),
    "map": ("localize_cli.mapcmd", "map_app"),
}


def _subcommand(name: str) -> Any:
    """The click command of subcommand ``name``, built from its module (wrapped by the error boundary)."""
    import importlib

    import typer.main

    module, attr = SUBCOMMANDS[name]
    target = getattr(importlib.import_module(module), attr)
    if isinstance(target, typer.Typer):
        return typer.main.get_command(target)
    one = typer.Typer(add_completion=False, pretty_exceptions_enable=False, rich_markup_mode=None)
    one.command(name, cls=LocalizeCommand)(handles_errors(target))
    return typer.main.get_command(one)


class _Group(LocalizeGroup):
    """The command group, with the global flags also accepted after the subcommand.

    Subcommands are built when named (a run of ``sivia`` does not import or build
    the other four); ``--help`` lists them all, so it builds them all.
    """

    def list_commands(self, ctx: Any) -> list[str]:
        return list(SUBCOMMANDS)

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        if cmd_name in SUBCOMMANDS and cmd_name not in self.commands:
            self.add_command(_subcommand(cmd_name), cmd_name)
        return super().get_command(ctx, cmd_name)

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


def main() -> None:
    """Console-script entry point."""
    app(prog_name="localize")
