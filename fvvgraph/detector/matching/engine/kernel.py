"""The engine's compiled kernels (the C extension), and how far their scores may be from canonical.

The kernels compute the same quantity as :func:`fvvgraph.detector.matching.distance.frame_distances`
(yaw-only Kabsch, the preset's translation model, missing joints left out, ``J / J_valid``
rescaling, NaN below 3 common joints), but not bit for bit: their dot products sum in another
order and they take ``cos``/``sin`` of the yaw as ``A / r``, ``B / r``. The engine therefore
treats their values as canonical to within ``tolerance`` (see :func:`block_tolerance`) and
settles every decision closer than that with canonical scores
(:mod:`fvvgraph.detector.matching.decision`). A cell whose yaw is ill-conditioned
(``r <= DEGENERATE_RATIO * g``: rounding could turn the yaw by more than ~4e-10 rad) is flagged
``degenerate`` and given its canonical score by the caller.

Without the extension (:mod:`fvvgraph._compiled`) the engine scores blocks with numpy, as the
direct path does, which is slower but gives the same match points. docs/kernels.md describes
the kernels, their build and their floating-point flags.
"""

from __future__ import annotations

from types import ModuleType

from fvvgraph import _compiled
from fvvgraph.detector.matching.canonical import DEGENERATE_RATIO, score_tolerance
from fvvgraph.errors import InputError

__all__ = ["DEGENERATE_RATIO", "KERNELS", "block_tolerance", "choose_kernel", "compiled_kernels"]

#: Valid values of the engine's ``kernel``: the C extension if installed (``'auto'``), the
#: C extension (``'c'``), or numpy's path (``'numpy'``).
KERNELS = ("auto", "c", "numpy")


def block_tolerance(extent_a: float, extent_b: float, n_joints: int, incomplete: bool) -> float:
    """Largest difference (metres) between a kernel score and the canonical one
    (:func:`~fvvgraph.detector.matching.canonical.score_tolerance`)."""
    return score_tolerance(extent_a, extent_b, n_joints, incomplete)


def choose_kernel(kernel: str) -> str:
    """``'c'`` or ``'numpy'`` for the engine's ``kernel`` argument (one of :data:`KERNELS`)."""
    if kernel not in KERNELS:
        raise InputError(f"kernel: expected one of {list(KERNELS)}, got {kernel!r}")
    if kernel == "auto":
        return "numpy" if _compiled.extension() is None else "c"
    if kernel == "c" and _compiled.extension() is None:
        raise InputError("kernel 'c': the C extension is not in use here (not installed, or "
                         f"{_compiled.ENVIRONMENT}=numpy); see docs/kernels.md")
    return kernel


def compiled_kernels() -> ModuleType:
    """The C extension's kernels (only called on the ``'c'`` path, which checked it is there)."""
    ext = _compiled.extension()
    if ext is None:
        raise RuntimeError("the C kernels were called on the numpy path")
    return ext
