"""onnxruntime sessions: the best available execution provider, thread settings, batched runs.

onnxruntime is imported inside functions only, so importing this module is free.
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.detector.pose2d.denormals import denormals_flushed, flush_supported
from fvvgraph.errors import InputError, input_error

__all__ = [
    "PROVIDER_PREFERENCE",
    "ModelSession",
    "TensorInfo",
    "choose_providers",
    "open_session",
]

log = logging.getLogger(__name__)

#: Execution providers in order of preference; the first ones present are used, CPU always last.
PROVIDER_PREFERENCE: tuple[str, ...] = (
    "TensorrtExecutionProvider",
    "CUDAExecutionProvider",
    "ROCMExecutionProvider",
    "DmlExecutionProvider",
    "CoreMLExecutionProvider",
    "CPUExecutionProvider",
)


@dataclass(frozen=True)
class TensorInfo:
    """Name, shape and element type of a model input or output.

    ``shape`` holds ``None`` for a dynamic axis (a symbolic or unknown dimension).
    """

    name: str
    shape: tuple[int | None, ...]
    type: str

    @property
    def size(self) -> int | None:
        """Number of elements per sample (batch axis excluded), ``None`` if any axis is dynamic."""
        dims = [d for d in self.shape[1:] if d is not None]
        if len(dims) != len(self.shape) - 1:
            return None
        return int(np.prod(dims, dtype=np.int64)) if dims else 1

    def describe(self) -> str:
        dims = ",".join("?" if d is None else str(d) for d in self.shape)
        return f"{self.name} [{dims}]"


def _dims(shape: Sequence[Any]) -> tuple[int | None, ...]:
    return tuple(d if isinstance(d, int) and d > 0 else None for d in shape)


def choose_providers(requested: Sequence[str] | None = None,
                     available: Sequence[str] | None = None) -> list[str]:
    """Execution providers to use, best first.

    Parameters
    ----------
    requested : sequence of str, optional
        Providers asked for (``"CUDAExecutionProvider"``; the suffix may be left out: ``"cuda"``);
        ``None`` picks every provider of :data:`PROVIDER_PREFERENCE` that is available.
    available : sequence of str, optional
        What onnxruntime offers (default: ``onnxruntime.get_available_providers()``).

    Returns
    -------
    list of str, always ending with ``"CPUExecutionProvider"``.
    """
    if available is None:
        import onnxruntime as ort

        available = ort.get_available_providers()
    have = list(available)
    if requested is None:
        chosen = [p for p in PROVIDER_PREFERENCE if p in have]
    else:
        chosen = []
        for name in requested:
            full = name if name.endswith("ExecutionProvider") else None
            if full is None:
                matches = [p for p in have if p.lower() == f"{name.lower()}executionprovider"]
                full = matches[0] if matches else name
            if full not in have:
                raise InputError(
                    f"execution provider {name!r} is not available; available: {have}"
                )
            chosen.append(full)
    if "CPUExecutionProvider" not in chosen:
        chosen.append("CPUExecutionProvider")
    return chosen


class ModelSession:
    """An onnxruntime inference session and what its model takes and gives.

    Use :func:`open_session` to build one. :meth:`run` takes a batch of any size: it is run in one
    call when the model's batch axis is dynamic, else one sample at a time.
    """

    def __init__(self, session: Any, path: Path, *, flush_denormals: bool = False) -> None:
        self.session = session
        self.path = path
        #: Whether calls run with denormal floats flushed to zero (see
        #: :mod:`~fvvgraph.detector.pose2d.denormals`).
        self.flush_denormals = flush_denormals
        #: Called with every batch before it is run (calibration records model inputs this way).
        self.observers: list[Callable[[np.ndarray], None]] = []
        self.inputs = tuple(
            TensorInfo(i.name, _dims(i.shape), i.type) for i in session.get_inputs()
        )
        self.outputs = tuple(
            TensorInfo(o.name, _dims(o.shape), o.type) for o in session.get_outputs()
        )
        self.providers: tuple[str, ...] = tuple(session.get_providers())

    @property
    def batch_dynamic(self) -> bool:
        """Whether the first input accepts any batch size."""
        return bool(self.inputs) and bool(self.inputs[0].shape) and self.inputs[0].shape[0] is None

    def describe(self) -> str:
        """One line listing inputs and outputs (for error messages)."""
        ins = ", ".join(t.describe() for t in self.inputs)
        outs = ", ".join(t.describe() for t in self.outputs)
        return f"inputs {ins}; outputs {outs}"

    def run(self, batch: np.ndarray, *, batched: bool | None = None) -> dict[str, np.ndarray]:
        """Run the model's first input on ``batch`` and return every output by name.

        Parameters
        ----------
        batch : (N, ...) float32
            N samples laid out as the first input wants them.
        batched : bool, optional
            Force one call for the whole batch (True) or a call per sample (False); by default
            one call when :attr:`batch_dynamic`.

        Returns
        -------
        dict of str to (N, ...) ndarray.
        """
        x = np.ascontiguousarray(batch, dtype=np.float32)
        for observe in self.observers:
            observe(x)
        name = self.inputs[0].name
        if batched is None:
            batched = self.batch_dynamic or len(x) == 1
        if batched:
            with denormals_flushed(self.flush_denormals):
                values = self.session.run(None, {name: x})
            return {t.name: np.asarray(v) for t, v in zip(self.outputs, values, strict=True)}
        with denormals_flushed(self.flush_denormals):
            parts = [self.session.run(None, {name: x[i: i + 1]}) for i in range(len(x))]
        return {
            t.name: np.concatenate([np.asarray(p[k]) for p in parts])
            for k, t in enumerate(self.outputs)
        }


def open_session(
    model: str | os.PathLike[str],
    *,
    providers: Sequence[str] | None = None,
    threads: int | None = 2,
    flush_denormals: bool = True,
) -> ModelSession:
    """Open an ONNX model with the best available execution provider.

    Session options, each set on purpose for these models (chains of convolutions over one image
    size per call, run thousands of times):

    - graph optimisation ``ORT_ENABLE_ALL`` (conv + activation fusion, NCHWc blocked layout);
    - sequential execution, one inter-op thread: the models are single chains, nothing to overlap;
    - ``threads`` intra-op threads, which do not spin once idle: on a machine shared with the video
      decoding threads (and other jobs) a spinning pool steals the cores it waits for;
    - the CPU memory arena on, its memory pattern planned per input shape: after the first call
      at a size, a run allocates nothing.

    - denormal floats flushed to zero inside each call, on the calling thread and the pool
      threads alike, and nowhere else (:mod:`~fvvgraph.detector.pose2d.denormals`): the
      activations of real images hold many, and arithmetic on them is slow on x86.

    Parameters
    ----------
    model : path
        The ``.onnx`` file.
    providers : sequence of str, optional
        Execution providers to use (see :func:`choose_providers`); default: the best available.
    threads : int or None
        Intra-op threads of the CPU provider (2 suits a 2-core machine; more cores, more threads);
        ``None`` lets onnxruntime choose (one per physical core).
    flush_denormals : bool
        Flush denormal floats to zero during calls (default); False runs with IEEE denormals.

    Raises
    ------
    InputError
        The file is missing, or not an ONNX model onnxruntime can load (the message names it).
    """
    import onnxruntime as ort

    path = Path(model)
    if not path.is_file():
        raise input_error(path, "model file not found")
    if threads is not None and threads < 1:
        raise InputError(f"threads must be a positive integer or None, got {threads}")
    options = ort.SessionOptions()
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.inter_op_num_threads = 1
    if threads is not None:
        options.intra_op_num_threads = int(threads)
    options.enable_cpu_mem_arena = True
    options.enable_mem_pattern = True
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    options.log_severity_level = 3  # onnxruntime's own warnings go to stderr otherwise
    flush = flush_denormals and flush_supported()
    if flush:  # the intra-op pool threads flush too
        options.add_session_config_entry("session.set_denormal_as_zero", "1")
    chosen = choose_providers(providers)
    opened: dict[str, Any] = {}

    def create() -> None:
        try:
            opened["session"] = ort.InferenceSession(str(path), sess_options=options,
                                                     providers=chosen)
        except Exception as exc:  # onnxruntime raises its own untyped errors for a bad file
            opened["error"] = exc

    if flush:
        # onnxruntime also flushes, for good, the thread that opens the first session of a
        # process with that option: open it on a thread of its own, which then ends.
        opener = threading.Thread(target=create, name="onnxruntime-open")
        opener.start()
        opener.join()
    else:
        create()
    if "error" in opened:
        exc = opened["error"]
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise input_error(path, f"not an ONNX model onnxruntime can load ({first})") from exc
    session = opened["session"]
    log.info("opened %s with %s", path.name, session.get_providers())
    return ModelSession(session, path, flush_denormals=flush)


def output_by_size(session: ModelSession, size: int) -> TensorInfo | None:
    """The first output holding exactly ``size`` values per sample, if any."""
    for out in session.outputs:
        if out.size == size:
            return out
    return None


def feeds_summary(outputs: Mapping[str, np.ndarray]) -> str:
    """``name (shape)`` of each output, for messages about unexpected results."""
    return ", ".join(f"{k} {tuple(v.shape)}" for k, v in outputs.items())
