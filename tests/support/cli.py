"""Running the command line in-process, as the tests do."""

from __future__ import annotations

from localize_cli.app import app
from typer.testing import CliRunner, Result


def run(args: list[str], input: str | bytes | None = None) -> Result:
    """``localize ARGS`` in-process; stdout and stderr apart."""
    return CliRunner().invoke(app, args, input=input)


def stderr_lines(res: Result) -> list[str]:
    """The non-blank lines a run wrote on stderr."""
    return [ln for ln in res.stderr.splitlines() if ln.strip()]
