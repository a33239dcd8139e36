"""Build the optional compiled core (``localizer.ranges._kernel``); everything else is in pyproject.toml.

The extension is built with OpenMP where the compiler has it, else without
(one thread). Without a C compiler its build fails quietly (``optional``),
the package still installs, and the solver runs its numpy engine (one
warning line per process).
"""

import numpy
from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

# Round to nearest, no fused multiply-add, no fast-math: the kernel's float
# operations are the numpy engine's, one for one, with the same outward widening.
FLAGS = ["-O3", "-std=c11", "-ffp-contract=off", "-fno-fast-math", "-fno-math-errno"]
OPENMP = ["-fopenmp"]


class BuildExt(build_ext):
    """Build with OpenMP, and once more without it if that fails."""

    def build_extension(self, ext):
        try:
            super().build_extension(ext)
        except Exception:  # the compiler or linker has no OpenMP
            ext.extra_compile_args = [f for f in ext.extra_compile_args if f not in OPENMP]
            ext.extra_link_args = [f for f in ext.extra_link_args if f not in OPENMP]
            print("localize: building the compiled core without OpenMP (one thread)")
            super().build_extension(ext)


setup(
    ext_modules=[
        Extension(
            "localizer.ranges._kernel",
            sources=["localizer/ranges/_kernel.c"],
            include_dirs=[numpy.get_include()],
            extra_compile_args=FLAGS + OPENMP,
            extra_link_args=OPENMP,
            optional=True,
        )
    ],
    cmdclass={"build_ext": BuildExt},
)
