"""Denormal floats flushed to zero on the calling thread, for the span of a model call.

The pose models' deeper layers produce activations below float32's normal range (~1.2e-38) on
real images; x86 cores compute with such *denormal* numbers through a microcode path many times
slower than normal arithmetic. They are far below the values they are summed with, so flushing
them leaves those sums as they were: on the Pose2Sim trial the keypoints are the same bits
either way (tested; the benchmark measures speed and accuracy both ways).

The flush is the SSE control register's flush-to-zero and denormals-are-zero bits (MXCSR
0x8040). They are per thread and inherited by threads started afterwards, so setting them
process-wide (what onnxruntime's ``session.set_denormal_as_zero`` does to the thread that opens
the first session of a process) would silently change the caller's own numpy results. Here they
are set around each call and restored after it: only onnxruntime's work sees them, on the
calling thread and (through the session option) on its intra-op pool threads alike, so the
result does not depend on which thread computed which part.

The register is read and written by the C extension (:mod:`fvvgraph._compiled`). Without it, or
on CPUs other than x86-64, nothing is flushed: the calls run with IEEE denormals, as
onnxruntime's default, and :func:`flush_supported` says why once (``-v``).
"""

from __future__ import annotations

import contextlib
import functools
import logging
import platform
from collections.abc import Iterator
from types import ModuleType

from fvvgraph import _compiled

__all__ = ["FLUSH_BITS", "denormals_flushed", "flush_supported"]

log = logging.getLogger(__name__)

#: MXCSR bits: flush-to-zero (results, bit 15) and denormals-are-zero (operands, bit 6).
FLUSH_BITS = 0x8040


@functools.cache
def _register() -> ModuleType | None:
    """The extension if it can set this thread's MXCSR, else None (the reason logged once)."""
    ext = _compiled.extension()
    if ext is None:
        log.info("denormals are not flushed: the C extension is not in use (model calls run "
                 "with IEEE denormals, slower)")
        return None
    if not hasattr(ext, "set_mxcsr"):
        log.info("denormals are not flushed on %s (only x86-64 has the SSE register)",
                 platform.machine())
        return None
    return ext


def flush_supported() -> bool:
    """Whether :func:`denormals_flushed` flushes on this machine (x86-64, the C extension)."""
    return _register() is not None


@contextlib.contextmanager
def denormals_flushed(enabled: bool = True) -> Iterator[None]:
    """Flush denormal floats to zero on this thread inside the block; restore the state after.

    Nested uses are safe (each restores what it found). ``enabled=False`` (or a machine
    without the register) leaves the state alone.
    """
    ext = _register() if enabled else None
    if ext is None:
        yield
        return
    before = ext.get_mxcsr()
    ext.set_mxcsr(before | FLUSH_BITS)
    try:
        yield
    finally:
        ext.set_mxcsr(before)
