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
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

from fvvgraph.detector.matching.canonical import DEGENERATE_RATIO, score_tolerance

__all__ = ["DEGENERATE_RATIO", "block_tolerance", "compiled_kernels", "numba_available"]


def block_tolerance(extent_a: float, extent_b: float, n_joints: int, incomplete: bool) -> float:
    """Largest difference (metres) between a kernel score and the canonical one
    (:func:`~fvvgraph.detector.matching.canonical.score_tolerance`)."""
    return score_tolerance(extent_a, extent_b, n_joints, incomplete)


@functools.cache
def numba_available() -> bool:
    """Whether numba imports (the compiled kernel is used then)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


@functools.cache
def compiled_kernels() -> dict[str, Callable[..., Any]]:
    """The numba kernels (:mod:`._numba_kernels`), compiled once per machine and then loaded
    from numba's disk cache."""
    from fvvgraph.detector.matching.engine import _numba_kernels as k

    return {name: getattr(k, name) for name in (
        "block_complete", "block_masked", "cells", "cell_complete", "cells_complete",
        "ring_filter", "scan")}
