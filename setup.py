"""Build the optional compiled extensions (pure-Python fallbacks exist for each).

Flags keep the guarantee (METHOD.md §1.9): no fast-math, no FMA contraction,
round-to-nearest everywhere (results are widened outward in code, never by
switching the rounding mode).
"""

from __future__ import annotations

import numpy as np
from setuptools import Extension, setup

STRICT_FP = ["-O2", "-ffp-contract=off", "-fno-fast-math"]

setup(
    ext_modules=[
        Extension(
            "localizer.ranges._components",
            ["localizer/ranges/_components.c"],
            include_dirs=[np.get_include()],
            extra_compile_args=STRICT_FP,
            optional=True,
        ),
    ]
)
