"""Denormal floats flushed to zero on the calling thread, for the span of a model call.

The pose models' deeper layers produce activations below float32's normal range (~1.2e-38) on
real images; x86 cores compute with such *denormal* numbers through a microcode path tens of
times slower than normal arithmetic. Measured here (the bundled mobilenet at 240x320, one
thread, a real frame of the Pose2Sim trial): 212 ms a crop with IEEE denormals, 154 ms with them
flushed. They are far below the values they are summed with, so flushing them leaves those sums
as they were: on the trial the keypoints are the same bits either way (tested; the benchmark
measures speed and accuracy both ways).

The flush is the SSE control register's flush-to-zero and denormals-are-zero bits (MXCSR
0x8040). They are per thread and inherited by threads started afterwards, so setting them
process-wide (what onnxruntime's ``session.set_denormal_as_zero`` does to the thread that opens
the first session of a process) would silently change the caller's own numpy results. Here they
are set around each call and restored after it: only onnxruntime's work sees them, on the
calling thread and (through the session option) on its intra-op pool threads alike, so the
result does not depend on which thread computed which part.

The two register instructions come from LLVM's intrinsics through ``llvmlite`` (numba's code
generator, already a dependency of the engine), compiled once per process (~20 ms). On CPUs
other than x86-64 nothing is flushed: the calls run with IEEE denormals, as onnxruntime's default.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import platform
import threading
from collections.abc import Callable, Iterator

__all__ = ["FLUSH_BITS", "denormals_flushed", "flush_supported"]

log = logging.getLogger(__name__)

#: MXCSR bits: flush-to-zero (results, bit 15) and denormals-are-zero (operands, bit 6).
FLUSH_BITS = 0x8040

_IR = """
declare void @llvm.x86.sse.stmxcsr(ptr)
declare void @llvm.x86.sse.ldmxcsr(ptr)

define i32 @fvvgraph_get_mxcsr() {
  %p = alloca i32, align 4
  call void @llvm.x86.sse.stmxcsr(ptr %p)
  %v = load i32, ptr %p, align 4
  ret i32 %v
}

define void @fvvgraph_set_mxcsr(i32 %v) {
  %p = alloca i32, align 4
  store i32 %v, ptr %p, align 4
  call void @llvm.x86.sse.ldmxcsr(ptr %p)
  ret void
}
"""

_lock = threading.Lock()
_registers: tuple[Callable[[], int], Callable[[int], None]] | None = None
_tried = False
_keep: list[object] = []  # the JIT engine must outlive the function pointers taken from it


def _load() -> tuple[Callable[[], int], Callable[[int], None]] | None:
    global _registers, _tried
    with _lock:
        if _tried:
            return _registers
        _tried = True
        if platform.machine().lower() not in ("x86_64", "amd64"):
            log.info("denormals are not flushed on %s (only x86-64 has the SSE register)",
                     platform.machine())
            return None
        try:
            import llvmlite.binding as llvm
        except ImportError:  # the pose extra names llvmlite; without it calls are only slower
            log.warning("llvmlite is missing: model calls run with IEEE denormals (slower)")
            return None
        llvm.initialize_native_target()
        llvm.initialize_native_asmprinter()
        module = llvm.parse_assembly(_IR)
        module.verify()
        machine = llvm.Target.from_default_triple().create_target_machine()
        engine = llvm.create_mcjit_compiler(module, machine)
        engine.finalize_object()
        _keep.append(engine)
        get = ctypes.CFUNCTYPE(ctypes.c_uint32)(engine.get_function_address("fvvgraph_get_mxcsr"))
        put = ctypes.CFUNCTYPE(None, ctypes.c_uint32)(
            engine.get_function_address("fvvgraph_set_mxcsr"))
        _registers = (get, put)
        return _registers


def flush_supported() -> bool:
    """Whether :func:`denormals_flushed` flushes on this machine (x86-64 with llvmlite)."""
    return _load() is not None


@contextlib.contextmanager
def denormals_flushed(enabled: bool = True) -> Iterator[None]:
    """Flush denormal floats to zero on this thread inside the block; restore the state after.

    Nested uses are safe (each restores what it found). ``enabled=False`` (or a CPU without the
    register) leaves the state alone.
    """
    registers = _load() if enabled else None
    if registers is None:
        yield
        return
    get, put = registers
    before = get()
    put(before | FLUSH_BITS)
    try:
        yield
    finally:
        put(before)
