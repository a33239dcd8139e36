"""The ``localize`` command line (installed as the ``localize_cli`` package)."""

import os

# numpy's OpenBLAS starts a thread per core at import, and each spins for about 0.1 s before it
# sleeps: on a small machine that takes a core from the first work of the command (the range
# kernel's own threads) and adds about 20 ms to numpy's import. No call the command makes is
# of a size OpenBLAS spreads over threads, so it runs on one unless the user says otherwise.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import gc  # noqa: E402  (after the environment is set, like everything the command imports)

# Start-up makes tens of thousands of long-lived objects (modules, classes, typer's commands),
# and the collector, run every 700 new containers, walks them again each time: 57 collections
# and 11 ms of the corridor example's 0.24 s. Past 20,000 new containers it still collects.
gc.set_threshold(20_000, 10, 10)
