"""Which engine evaluates a batch: the compiled core (``localizer.ranges._kernel``) or numpy.

``SiviaOptions.engine`` is ``"auto"``, ``"compiled"`` or ``"numpy"``. Under
``"auto"`` the environment variable ``LOCALIZE_ENGINE`` decides when set, else
the compiled core when it was built at install, else numpy (with one warning
line per process). ``SiviaOptions.jobs`` is the number of threads of the
compiled core (``None``: every core this process may run on).
"""

from __future__ import annotations

import importlib
import logging
import os
from types import ModuleType

from localizer.errors import InputError, OptionError

ENGINES = ("auto", "compiled", "numpy")
ENV_VAR = "LOCALIZE_ENGINE"

_log = logging.getLogger("localizer")


def _load_kernel() -> ModuleType | None:
    # The extension is optional (no compiler at install time): a missing one is
    # not an error, so it is looked up by name rather than imported. OpenMP's
    # wait policy is left to libgomp (idle threads spin briefly, then sleep):
    # threads put to sleep at once (OMP_WAIT_POLICY=passive) each took a wake-up
    # per parallel loop, and the small batches of a global search ran 15-20 %
    # slower on two threads.
    try:
        return importlib.import_module("localizer.ranges._kernel")
    except ImportError:
        return None


KERNEL = _load_kernel()
_warned = False


def available() -> bool:
    """Whether the compiled core is built and importable."""
    return KERNEL is not None


def resolve_engine(engine: str) -> str:
    """The engine to run, ``"compiled"`` or ``"numpy"``, for an option value.

    Raises
    ------
    OptionError
        For an unknown engine, or ``"compiled"`` when the extension is not built.
    InputError
        Likewise for the value of the environment variable.
    """
    global _warned
    error: type[InputError] = OptionError
    if engine == "auto" and os.environ.get(ENV_VAR, "").strip():
        # A bad environment variable is bad input named as such, not a parameter of the call.
        engine, error = os.environ[ENV_VAR].strip().lower(), InputError
    source = ENV_VAR if error is InputError else "engine"
    if engine not in ENGINES:
        raise error(f"{engine!r} is not an engine (auto, compiled or numpy)", source)
    if engine == "compiled" and KERNEL is None:
        raise error("the compiled core is not built (localizer.ranges._kernel is missing)", source)
    if engine == "auto":
        if KERNEL is not None:
            return "compiled"
        if not _warned:
            _warned = True
            _log.warning("compiled core not built: using the slower numpy engine")
        return "numpy"
    return engine


def resolve_jobs(jobs: int | None) -> int:
    """Threads for the compiled core: ``jobs``, or every core this process may run on.

    Raises
    ------
    OptionError
        For fewer than one thread.
    """
    if jobs is None:
        try:
            return len(os.sched_getaffinity(0))
        except AttributeError:  # not on Linux
            return os.cpu_count() or 1
    if jobs < 1:
        raise OptionError(f"jobs must be at least 1, not {jobs}", "jobs")
    return int(jobs)
