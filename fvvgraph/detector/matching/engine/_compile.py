"""The kernels' signature table, and numba's just-in-time compilation of them on every core.

:data:`KERNEL_SIGNATURES` lists each kernel the engine (and the BVH reader) calls from Python
with the one set of argument types it calls it with (a test holds the list to what they really
call), :data:`KERNEL_RESULTS` what each returns: the ahead-of-time build (:mod:`._aot`) compiles
from them. Where that build cannot serve (no C compiler, ``FVVGRAPH_KERNELS=jit``), numba
compiles each engine kernel for the types of its first call into its disk cache. A first run of
that kind (the cache empty, or made by another numba, CPU or version of the kernels) compiles
every kernel it needs, one after the other in one process (13 of them took about 8.7 s on this
project's 2-core reference machine). Knowing the types, :func:`compile_missing` compiles the
kernels missing from the cache in up to ``os.cpu_count()`` processes at once: this one and
children (``python -m`` this module) that each compile their share into numba's on-disk cache,
from which this process then loads it.
Nothing but numba's own cache passes between the processes, and a kernel compiles to the same
machine code whichever process compiles it (same numba, same CPU target, same environment: the
children inherit it, ``NUMBA_CPU_NAME`` and ``NUMBA_CACHE_DIR`` included). A child that fails
costs only time: what it did not write to the cache is compiled here when first called.

Imports numba: imported only by the just-in-time warm-up (:func:`.search.warm_up`) and the
ahead-of-time build's child processes.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import time
from collections.abc import Iterable, Sequence
from typing import Any

from numba import types

from fvvgraph.detector.matching.engine.kernel import PART_KERNELS, shares

__all__ = ["KERNEL_RESULTS", "KERNEL_SIGNATURES", "PART_KERNELS", "compile_kernels",
           "compile_missing", "kernel", "missing_kernels"]

log = logging.getLogger(__name__)

_MODULE = "fvvgraph.detector.matching.engine."
f8, f4, i8, b1, u1 = types.float64, types.float32, types.int64, types.boolean, types.uint8


def ro(dtype: Any, ndim: int) -> types.Array:
    """A read-only C-contiguous array type (the engine's features are read-only)."""
    return types.Array(dtype, ndim, "C", readonly=True)


def rw(dtype: Any, ndim: int) -> types.Array:
    """A writable C-contiguous array type."""
    return types.Array(dtype, ndim, "C")


#: Each kernel the engine calls from Python: its module (under the engine) and the one
#: signature it is called with. Kernels only other kernels call (``cell_masked``, ``tap_bound``,
#: ``cell_complete``, ``candidate_runs``, ``row_stats``) are compiled into their callers.
KERNEL_SIGNATURES: dict[str, tuple[str, tuple[Any, ...]]] = {
    "block_masked": ("_numba_kernels", (ro(f8, 3), ro(b1, 2), ro(f8, 2), i8, i8, ro(f8, 3),
                                        ro(b1, 2), ro(f8, 2), i8, i8, b1, b1, rw(f8, 2),
                                        rw(b1, 2))),
    "cells": ("_numba_kernels", (ro(f8, 3), ro(b1, 2), ro(f8, 2), rw(i8, 1), ro(f8, 3), ro(b1, 2),
                                 ro(f8, 2), rw(i8, 1), b1, b1, rw(f8, 1), rw(b1, 1))),
    "cells_complete": ("_numba_kernels", (ro(f8, 3), ro(f8, 2), rw(i8, 1), ro(f8, 3), ro(f8, 2),
                                          rw(i8, 1), rw(f8, 1), rw(b1, 1))),
    "ring_filter": ("_numba_kernels", (rw(f8, 2), i8, i8, i8, i8, i8, i8, i8, rw(f8, 2), i8, i8)),
    "scan": ("_numba_kernels", (rw(f8, 2), i8, i8, i8, i8, i8, b1, b1, i8, i8, b1, f8, f8, f8,
                                rw(f8, 1), rw(i8, 1), rw(i8, 1), rw(f8, 1), rw(u1, 1), rw(i8, 1),
                                rw(f8, 1))),
    "pivot_bound": ("_numba_screen", (ro(f4, 3), ro(b1, 1), ro(f4, 3), ro(b1, 1), ro(f4, 2),
                                      i8, i8, i8, i8, f8, i8, rw(f4, 2), rw(f4, 2))),
    "window_bound": ("_numba_screen", (rw(f4, 2), f4, ro(f4, 2), rw(f4, 2), rw(f4, 2), i8, i8,
                                       ro(f4, 3), ro(f4, 1), ro(f4, 2), ro(f4, 2), ro(f4, 3),
                                       ro(f4, 1), ro(f4, 2), ro(f4, 2), i8, i8, i8, i8, i8,
                                       b1, b1, i8, i8, rw(b1, 2), rw(b1, 2))),
    "block32": ("_numba_screen", (ro(f8, 3), ro(f4, 3), ro(f8, 1), i8, i8,
                                  types.Tuple((ro(f8, 3), ro(f8, 3), ro(f4, 3), ro(f4, 3),
                                               ro(f4, 3), ro(f8, 2))),
                                  i8, i8, rw(b1, 2), rw(f4, 2), rw(b1, 2))),
    "window32": ("_numba_screen", (rw(f4, 2), i8, i8, i8, i8, i8, i8, i8, rw(f4, 2), i8, i8,
                                   rw(b1, 2))),
    "screen": ("_numba_screen", (rw(f4, 2), i8, i8, i8, i8, b1, b1, i8, i8, b1, f8, f8, f8,
                                 rw(b1, 2), rw(i8, 1), rw(i8, 1), rw(u1, 1), rw(u1, 1))),
    "taps64": ("_numba_screen", (ro(f8, 3), ro(f8, 2), ro(f8, 3), ro(f8, 2), i8, i8, i8, i8, i8,
                                 rw(i8, 1), rw(i8, 1), rw(f8, 2), rw(b1, 2), rw(b1, 2))),
    "means64": ("_numba_screen", (rw(f8, 2), i8, i8, i8, i8, i8, rw(i8, 1), rw(i8, 1),
                                  rw(f8, 1))),
    # The BVH reader's (only ever compiled ahead of time, see fvvgraph.io._bvh_kernels).
    "motion_values": ("fvvgraph.io._bvh_kernels", (ro(u1, 1), i8, i8, rw(f8, 2))),
    "forward_kinematics": ("fvvgraph.io._bvh_kernels", (ro(i8, 1), ro(f8, 2), ro(i8, 1),
                                                        ro(b1, 2), ro(i8, 2), ro(i8, 1),
                                                        ro(f8, 2), rw(f8, 3))),
}

#: What each kernel of :data:`KERNEL_SIGNATURES` returns (the ahead-of-time compiler, which
#: infers nothing, is told).
KERNEL_RESULTS: dict[str, Any] = {
    "block_masked": types.none, "cells": types.none, "cells_complete": types.none,
    "ring_filter": types.none, "scan": types.UniTuple(i8, 5),
    "pivot_bound": types.none, "window_bound": i8, "block32": i8, "window32": types.none,
    "screen": types.UniTuple(i8, 3), "taps64": i8, "means64": types.none,
    "motion_values": i8, "forward_kinematics": types.none,
}


def kernel(name: str) -> Any:
    """The numba dispatcher of kernel ``name``."""
    import importlib

    module, _ = KERNEL_SIGNATURES[name]
    path = module if module.startswith("fvvgraph.") else _MODULE + module
    return getattr(importlib.import_module(path), name)


def missing_kernels(names: Iterable[str]) -> list[str]:
    """Those of ``names`` this process has not compiled or loaded and numba's disk cache
    does not hold for this machine (reads only the cache's small index files)."""
    out = []
    for name in names:
        d = kernel(name)
        sig = KERNEL_SIGNATURES[name][1]
        if not hasattr(d, "overloads") or sig in d.overloads:
            continue  # plain Python (NUMBA_DISABLE_JIT), or ready in this process
        cache = d._cache  # numba's cache of this dispatcher (a NullCache if disabled)
        impl = getattr(cache, "_impl", None)
        if impl is None:
            out.append(name)
            continue
        key = cache._index_key(sig, d.targetctx.codegen())
        if key not in cache._cache_file._load_index():
            out.append(name)
    return out


def compile_kernels(names: Iterable[str]) -> None:
    """Compile (or load from the cache) kernels ``names`` for their signatures."""
    for name in names:
        d = kernel(name)
        if hasattr(d, "compile"):  # not with NUMBA_DISABLE_JIT (the kernels run as Python)
            d.compile(KERNEL_SIGNATURES[name][1])


def compile_missing(names: Iterable[str], processes: int | None = None) -> int:
    """Compile the kernels of ``names`` that the disk cache lacks, in up to ``processes``
    processes at once (default: the machine's cores); returns how many the children compiled.

    This process compiles one share (counted in numba's own statistics of its dispatchers) and
    waits for the children's; each child's kernels are then in the cache, loaded by this process
    when first called. Without a disk cache (numba's caching disabled) nothing is done here.
    """
    todo = missing_kernels(names)
    if not todo or not all(hasattr(kernel(name)._cache, "_impl") for name in todo):
        return 0
    n = max(1, min(processes or os.cpu_count() or 1, len(todo)))
    groups = shares(todo, n)
    started = time.perf_counter()
    children = [subprocess.Popen([sys.executable, "-m", __name__, *share],
                                 stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE)
                for share in groups[1:]]
    in_children = 0
    try:
        compile_kernels(groups[0])
    finally:
        for child, share in zip(children, groups[1:], strict=True):
            _, err = child.communicate()
            if child.returncode == 0:
                in_children += len(share)
            else:
                # Not fatal: what the child left out is compiled here when first called.
                last = err.decode(errors="replace").strip().splitlines()[-1:]
                log.warning("compiling kernels %s in a child process failed (status %d): %s",
                            ", ".join(share), child.returncode, " ".join(last))
    log.info("compiling %d kernels missing from numba's cache: %.2f s in %d processes",
             len(todo), time.perf_counter() - started, len(groups))
    return in_children


def main(argv: Sequence[str]) -> int:
    """``python -m fvvgraph.detector.matching.engine._compile KERNEL...``: compile those
    kernels into numba's disk cache."""
    unknown = [name for name in argv if name not in KERNEL_SIGNATURES]
    if unknown:
        sys.stderr.write(f"unknown kernels {unknown}; expected among "
                         f"{sorted(KERNEL_SIGNATURES)}\n")
        return 2
    compile_kernels(argv)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
