"""The ``localize`` command line (installed as the ``localize_cli`` package)."""

import os

# numpy's OpenBLAS starts a thread per core at import, and each spins for about 0.1 s of CPU
# before it sleeps: time taken from whatever else the machine runs (the range kernel's threads,
# the other localizations of a batch). No call the command makes is of a size OpenBLAS spreads
# over threads, so it runs on one unless the user says otherwise.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
