"""Options the user gave that a run did not use: each one is a warning, never silence; options
that cannot apply to the run asked for (a batch's to one scan, one scan's to a batch) are refused.

A scan file's own ``range_error`` and ``beam_width_*`` columns win over
``--range-error`` and ``--beam-width`` (a simulated scan carries both on every
beam); ``--override-bounds`` makes the options win instead. An option given on
the command line that no beam then uses is named in a warning, so that the
echo of the option in the summary never passes for what was applied.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import typer
from typer._click.core import ParameterSource

from localizer.errors import InputError

if TYPE_CHECKING:  # names for annotations; the modules load when a command runs
    from localizer.core.scan import Scan


def given(ctx: typer.Context, name: str) -> bool:
    """Whether the option of parameter ``name`` was written on the command line (or in the environment)."""
    source = ctx.get_parameter_source(name)
    return source not in (None, ParameterSource.DEFAULT, ParameterSource.DEFAULT_MAP)


def _beams(count: int) -> str:
    return f"{count} beam" if count == 1 else f"{count} beams"


def unused_bound_options(ctx: typer.Context, scan: Scan) -> list[str]:
    """Warnings for ``--range-error`` and ``--beam-width`` given but (partly) overridden by the scan.

    The parameters must be named ``range_error`` and ``beam_width``.
    """
    notes = []
    with_return = int(scan.has_return.sum())
    for name, flag, column, from_file, out_of in (
        ("range_error", "--range-error", "range_error", scan.file_range_errors, with_return),
        ("beam_width", "--beam-width", "beam_width_deg/beam_width_rad", scan.file_beam_widths, len(scan)),
    ):
        if not given(ctx, name) or from_file == 0 or out_of == 0:
            continue
        if from_file >= out_of:
            notes.append(
                f"{flag} is not used: every beam gives its own {column} "
                "(add --override-bounds to apply the option to every beam)"
            )
        else:
            notes.append(
                f"{flag} applies to {_beams(out_of - from_file)} of {out_of}: {_beams(from_file)} give "
                f"their own {column} (add --override-bounds to apply the option to every beam)"
            )
    return notes


def refuse_single_scan_options(given: dict[str, bool]) -> None:
    """A batch writes records only: the options of one scan's outputs are refused, naming the first."""
    for flag, present in given.items():
        if present:
            raise InputError("applies to one scan, not to a batch (--all-scans or --scans)", flag)


def refuse_batch_options(given: dict[str, bool]) -> None:
    """Options that only make sense for a batch, given without ``--all-scans`` or ``--scans``."""
    for flag, present in given.items():
        if present:
            raise InputError("needs a batch: add --all-scans or --scans START:STOP", flag)
