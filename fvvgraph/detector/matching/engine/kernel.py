"""The compiled scoring kernel (numba): static scores of a block of frame pairs, both cores.

Why a compiled kernel: scoring is 22 square roots and ~300 flops per frame pair; numpy spends
most of its time writing ``(J, ti, tj)`` temporaries, numba keeps them in registers, releases the
GIL (``nogil``) so two threads score two tiles at once (``benchmarks/bench_engine.py`` measures
how much faster per core than the numpy reference).

The kernel computes the same quantity as :func:`fvvgraph.detector.matching.distance.frame_distances`
(yaw-only Kabsch, the preset's translation model, missing joints left out, ``J / J_valid``
rescaling, NaN below 3 common joints), but not bit for bit: its dot products sum in another
order and it takes ``cos``/``sin`` of the yaw as ``A / r``, ``B / r``, and the code numba
generates depends on the CPU. The engine therefore treats its values as canonical to within
``tolerance`` (see :func:`block_tolerance`) and settles every decision closer than that with
canonical scores (:mod:`fvvgraph.detector.matching.decision`). A cell whose yaw is ill-conditioned
(``r <= DEGENERATE_RATIO * g``: rounding could turn the yaw by more than ~4e-10 rad) is flagged
``degenerate`` and given its canonical score by the caller.

numba is optional (extra ``scale``); without it the engine scores blocks with numpy, as the
direct path does, which is slower but gives the same match points.

This module also holds what the engine's kernels are, without importing numba: which kernels each
kind of run needs (:data:`PART_KERNELS`), how their compilation is shared out (:func:`shares`),
and, by name, the callable a run uses (:class:`KernelTable`): the one compiled ahead of time
(:mod:`._aot`) when this process loaded it, else numba's dispatcher.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
from collections.abc import Callable, Sequence
from typing import Any

from fvvgraph.detector.matching.canonical import DEGENERATE_RATIO, score_tolerance

__all__ = ["AHEAD_OF_TIME", "COMPILE_SECONDS", "C_KERNELS", "C_PARTS", "DEGENERATE_RATIO",
           "PART_KERNELS",
           "KernelTable", "block_tolerance", "compiled_kernels", "numba_available", "run_parts",
           "shares"]


def block_tolerance(extent_a: float, extent_b: float, n_joints: int, incomplete: bool) -> float:
    """Largest difference (metres) between a kernel score and the canonical one
    (:func:`~fvvgraph.detector.matching.canonical.score_tolerance`)."""
    return score_tolerance(extent_a, extent_b, n_joints, incomplete)


@functools.cache
def numba_available() -> bool:
    """Whether numba is installed (the compiled kernels are used then). Found, not imported:
    a process whose kernels were compiled ahead of time never imports it."""
    return importlib.util.find_spec("numba") is not None


#: The kernels a run on clips of each kind calls (the parts of :func:`.search.warm_up`):
#: frames with every joint take the single-precision screen; frames with missing joints
#: also the double-precision masked path.
PART_KERNELS: dict[str, tuple[str, ...]] = {
    "complete": ("cells_complete", "pivot_bound", "window_bound", "block32", "window32",
                 "screen", "taps64", "means64"),
    "masked": ("block_masked", "cells", "ring_filter", "scan"),
    # The BVH reader's, handed to fvvgraph.io.bvh: ahead of time only (never just in time).
    "reader": ("motion_values", "forward_kinematics"),
}

#: The kernels written in C as well (``_c/``), every one of them: :mod:`._aot` builds them all
#: at once with the platform's C compiler, in about a second, where numba's ahead-of-time
#: compiler took several for those of complete frames alone. numba's are the same kernels where
#: the C module cannot be built, and the reference the C ones are tested against.
C_KERNELS: tuple[str, ...] = tuple(name for part in PART_KERNELS.values() for name in part)


def run_parts(complete: bool) -> tuple[str, ...]:
    """The parts of :data:`PART_KERNELS` a run calls: clips whose frames all have every joint
    never take the double-precision masked path."""
    return ("complete",) if complete else ("complete", "masked")


#: The C parts every module compiled ahead of time links (numba's module init, helpers and
#: runtime), as one more piece of a build's work: compiled once a build (:mod:`._aot`).
C_PARTS = "<C parts>"

#: CPU seconds each kernel's code took to generate ahead of time on the reference machine (a
#: build process with it alone, less the about 1.9 s such a process costs before any kernel:
#: medians of three), and the C parts every module links: only to share the work out evenly.
COMPILE_SECONDS = {
    "block_masked": 0.25, "cells": 0.05, "cells_complete": 0.4, "ring_filter": 0.2, "scan": 1.05,
    "pivot_bound": 1.5, "window_bound": 2.3, "block32": 1.1, "window32": 1.0,
    "screen": 1.7, "taps64": 0.3, "means64": 0.1, "motion_values": 0.5,
    "forward_kinematics": 0.85,
    C_PARTS: 0.9,
}


def shares(names: Sequence[str], n: int) -> list[list[str]]:
    """``names`` in ``n`` groups of about equal compile time (longest first, each to the
    least loaded group); deterministic."""
    groups: list[list[str]] = [[] for _ in range(n)]
    loads = [0.0] * n
    for name in sorted(names, key=lambda x: (-COMPILE_SECONDS.get(x, 1.0), x)):
        k = loads.index(min(loads))
        groups[k].append(name)
        loads[k] += COMPILE_SECONDS.get(name, 1.0)
    return [g for g in groups if g]


#: Kernels made ready ahead of time in this process (:func:`.search.warm_up`, from
#: :mod:`._aot`); any other is numba's just-in-time dispatcher.
AHEAD_OF_TIME: dict[str, Callable[..., Any]] = {}


class KernelTable:
    """The compiled kernels ``names`` of engine module ``module``, by name: the ahead-of-time
    one when this process loaded it, else numba's dispatcher (numba imported on first use)."""

    def __init__(self, module: str, names: tuple[str, ...]) -> None:
        self._module = f"fvvgraph.detector.matching.engine.{module}"
        self._names = frozenset(names)

    def __getitem__(self, name: str) -> Callable[..., Any]:
        if name not in self._names:
            raise KeyError(name)
        fn = AHEAD_OF_TIME.get(name)
        if fn is None:
            fn = getattr(importlib.import_module(self._module), name)
        return fn


def compiled_kernels() -> KernelTable:
    """The double-precision kernels (:mod:`._numba_kernels`)."""
    return _KERNELS


_KERNELS = KernelTable("_numba_kernels", (
    "block_complete", "block_masked", "cells", "cell_complete", "cells_complete",
    "ring_filter", "scan"))
