"""Build the optional compiled extensions; everything else is in pyproject.toml.

- ``localizer.ranges._kernel``: the compiled core of the range solver, with
  OpenMP where the compiler has it, else without (one thread);
- ``localizer.ranges._components``: connected components of the kept boxes (OpenMP
  likewise: two or more threads sweep runs of cells each);
- ``localizer.core._order``: the lexicographic order of a paving's boxes (its canonical
  order), OpenMP likewise;
- ``localizer.io._floattext``: floats as their shortest round-trip text (repr's), for
  the paving's rows.

Without a C compiler their builds fail quietly (``optional``), the package
still installs, and the numpy paths run (the solver says so once per process).
Flags keep the guarantee (METHOD.md §1.9): round to nearest, no fused
multiply-add, no fast-math; results are widened outward in code, never by
switching the rounding mode.
"""

import numpy
from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

FLAGS = ["-O3", "-std=c11", "-ffp-contract=off", "-fno-fast-math", "-fno-math-errno"]
OPENMP = ["-fopenmp"]


class BuildExt(build_ext):
    """Build with OpenMP, and once more without it if that fails."""

    def build_extension(self, ext):
        try:
            super().build_extension(ext)
        except Exception:  # the compiler or linker has no OpenMP
            if OPENMP[0] not in ext.extra_compile_args:
                raise
            ext.extra_compile_args = [f for f in ext.extra_compile_args if f not in OPENMP]
            ext.extra_link_args = [f for f in ext.extra_link_args if f not in OPENMP]
            print(f"localize: building {ext.name} without OpenMP (one thread)")
            super().build_extension(ext)


def extension(name: str, openmp: bool = True, depends: tuple[str, ...] = ()) -> Extension:
    """An optional extension built from its one C file (``a.b._c`` from ``a/b/_c.c``) and the
    headers it includes (``depends``: a change to one rebuilds it)."""
    threads = OPENMP if openmp else []
    return Extension(
        name,
        sources=[name.replace(".", "/") + ".c"],
        depends=list(depends),
        include_dirs=[numpy.get_include()],
        extra_compile_args=FLAGS + threads,
        extra_link_args=threads,
        optional=True,
    )


setup(
    ext_modules=[
        extension("localizer.ranges._kernel", depends=("localizer/ranges/_kernel_eval.h",)),
        extension("localizer.io._floattext", openmp=False),
        extension("localizer.core._order"),
        extension("localizer.ranges._components"),
    ],
    cmdclass={"build_ext": BuildExt},
)
