"""The C extension fvvgraph._c_kernels, compiled when the package is built (docs/kernels.md).

Everything else about the package is in pyproject.toml. The sources share one set of flags
except for floating-point contraction, which the exactness design sets per source: the single-
precision screen and its bounds may fuse multiply-adds (their error budget covers it), the
double-precision kernels and the BVH reader may not (the same bits on every CPU, and the numpy
reader's). On x86-64 the code is generated for ``FVVGRAPH_X86_BASELINE`` (default
``x86-64-v2``, the level the benchmark in docs/kernels.md settled), never for the building
machine's own CPU: a wheel runs on every CPU of its level.
"""

from __future__ import annotations

import os
import platform

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

SOURCES = "fvvgraph/_c"
#: Sources whose products and sums may be contracted into fused multiply-adds.
CONTRACTED = ("screen.c", "bound.c")
#: Sources that must give the same bits on every CPU (no contraction).
EXACT = ("refine.c", "masked.c", "reader.c")
HEADERS = ("kernels.h", "constants.h")


def _x86() -> bool:
    machine = (os.environ.get("_PYTHON_HOST_PLATFORM", "") or platform.machine()).lower()
    return any(tag in machine for tag in ("x86_64", "amd64"))


class BuildKernels(build_ext):
    """Compiles the kernel sources in two groups, each with its contraction flag, and links
    them with ``module.c`` (the Python face, which needs no speed) into one extension."""

    def build_extension(self, ext: Extension) -> None:
        msvc = self.compiler.compiler_type == "msvc"
        if msvc:  # /fp:precise (the default) neither contracts nor reorders
            common = ["/O2"]
            contract, exact = ["/fp:contract"], []
        else:
            common = ["-O3", "-fno-math-errno", "-fno-trapping-math"]
            if _x86():
                common.append(f"-march={os.environ.get('FVVGRAPH_X86_BASELINE', 'x86-64-v2')}")
            contract, exact = ["-ffp-contract=fast"], ["-ffp-contract=off"]
        objects = []
        for names, flags in ((CONTRACTED, contract), (EXACT, exact)):
            objects += self.compiler.compile(
                [f"{SOURCES}/{name}" for name in names], output_dir=self.build_temp,
                include_dirs=[SOURCES], extra_postargs=common + flags,
                depends=[f"{SOURCES}/{h}" for h in HEADERS])
        ext.extra_objects = objects
        ext.extra_compile_args = ["/O1" if msvc else "-O1"]
        super().build_extension(ext)


setup(
    ext_modules=[Extension(
        "fvvgraph._c_kernels", sources=[f"{SOURCES}/module.c"], include_dirs=[SOURCES],
        depends=[f"{SOURCES}/{name}" for name in (*CONTRACTED, *EXACT, *HEADERS)],
        libraries=[] if os.name == "nt" else ["m"], optional=False)],
    cmdclass={"build_ext": BuildKernels},
)
