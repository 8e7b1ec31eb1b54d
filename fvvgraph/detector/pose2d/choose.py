"""Choosing the adapter that fits a model: the one place that knows every adapter."""

from __future__ import annotations

from fvvgraph.detector.pose2d.adapters import ADAPTERS, PoseAdapter
from fvvgraph.detector.pose2d.blazepose import BlazePoseAdapter
from fvvgraph.detector.pose2d.paf import PafAdapter
from fvvgraph.detector.pose2d.session import ModelSession
from fvvgraph.errors import InputError, input_error

__all__ = ["detect_adapter", "make_adapter"]


def detect_adapter(session: ModelSession, input_size: tuple[int, int] | None = None) -> str:
    """The adapter name fitting a model's inputs and outputs (``input_size``: see make_adapter).

    Raises
    ------
    InputError
        No adapter fits; the message names the model and lists its inputs and outputs.
    """
    for cls in (PafAdapter, BlazePoseAdapter):
        if cls.matches(session, input_size):
            return cls.name
    raise input_error(
        session.path,
        f"no adapter fits this model ({session.describe()}); expected heatmaps + part-affinity "
        "fields (19 + 38 channels, COCO-18) or BlazePose landmarks (195 values) + presence",
    )


def make_adapter(session: ModelSession, adapter: str = "auto", *,
                 input_size: tuple[int, int] | None = None) -> PoseAdapter:
    """Wrap ``session`` in the adapter called ``adapter``, one of ``{'auto', 'paf', 'blazepose'}``.

    ``'auto'`` detects it from the model's inputs and outputs. A named adapter whose model does not
    fit raises :class:`InputError` naming the model and the tensor that does not fit.
    ``input_size`` ``(width, height)`` is the size to run a model with symbolic image axes at.
    """
    name = adapter.strip().lower()
    if name == "auto":
        name = detect_adapter(session, input_size)
    if name == "paf":
        return PafAdapter(session, input_size=input_size)
    if name == "blazepose":
        return BlazePoseAdapter(session, input_size=input_size)
    raise InputError(f"unknown adapter {adapter!r}; expected one of {['auto', *ADAPTERS]}")
