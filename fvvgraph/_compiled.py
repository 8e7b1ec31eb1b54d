"""Which kernels this process runs: the C extension built at install, or numpy's.

The extension (``fvvgraph._c_kernels``, sources in ``fvvgraph/_c``, built by the package build:
docs/kernels.md) is chosen when it is installed; without it (a build without a C compiler, or
``FVVGRAPH_KERNELS=numpy``) the match engine and the BVH reader run their numpy paths, which give
the same files, slower. The choice is made once a process and logged once (``-v``).
"""

from __future__ import annotations

import functools
import logging
import os
from types import ModuleType

from fvvgraph.errors import InputError

__all__ = ["CHOICES", "ENVIRONMENT", "extension", "kernels_name"]

log = logging.getLogger(__name__)

#: The variable that chooses the kernels, and its values: ``auto`` (the default: the extension if
#: installed) or ``numpy`` (never the extension: tests and CI run the fallback with it).
ENVIRONMENT = "FVVGRAPH_KERNELS"
CHOICES = ("auto", "numpy")


@functools.cache
def extension() -> ModuleType | None:
    """The C extension, or None where this process runs numpy's kernels."""
    choice = os.environ.get(ENVIRONMENT, "").strip().lower() or "auto"
    if choice not in CHOICES:
        raise InputError(f"{ENVIRONMENT}: expected one of {list(CHOICES)}, got {choice!r}")
    if choice == "numpy":
        log.info("kernels: numpy's (%s=numpy)", ENVIRONMENT)
        return None
    try:
        from fvvgraph import _c_kernels
    except ImportError as exc:
        log.info("kernels: numpy's (the C extension is not installed: %s)", exc)
        return None
    log.info("kernels: the C extension (%s)", os.path.basename(_c_kernels.__file__ or ""))
    return _c_kernels


def kernels_name() -> str:
    """``'C'`` or ``'numpy'``: what :func:`extension` chose (for reports and benchmarks)."""
    return "numpy" if extension() is None else "C"
