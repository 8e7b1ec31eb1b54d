"""The int8 calibration table of a pose model: activation ranges seen on real frames.

Static quantisation needs the range of every activation. They are measured once, by running the
float model the way the front end runs it (tracked crops at the tracking size, whole-image
bootstrap passes at the model's own size) over chosen frames of real videos, and shipped beside
the model as ``<model>.int8-calibration.json`` (format ``fvvgraph.int8-calibration``, version 1:
the ranges, and the videos, frames and tool versions they came from). The int8 model is then
derived from the bundled model and that table at first use
(:func:`~fvvgraph.detector.pose2d.derive.derive_model`).

Calibrate on frames you will never evaluate on. The bundled tables come from the last 20 frames
(80–99) of each of the four Pose2Sim balancing-trial videos; ``benchmarks/bench_pose2d.py``
measures accuracy on frames 0–79 only::

    python -m fvvgraph.cli.calibrate_pose2d --model tfpose_mobilenet_thin --frames 80:100
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph._io import sha256_file, write_json
from fvvgraph.detector.pose2d.derive import _tool_versions, calibration_table, derive_model
from fvvgraph.detector.pose2d.run import PoseEstimator, PoseSettings, _resolve_model, iter_keypoints
from fvvgraph.detector.pose2d.sources import discover_sources
from fvvgraph.errors import InputError

__all__ = ["CALIBRATION_FORMAT", "calibrate_model", "record_model_inputs"]

CALIBRATION_FORMAT = "fvvgraph.int8-calibration"


def record_model_inputs(
    videos: Sequence[str | os.PathLike[str]],
    settings: PoseSettings,
    frames: tuple[int, int],
) -> dict[str, list[np.ndarray]]:
    """The model inputs the float front end feeds during frames ``[start, stop)`` of ``videos``.

    Frames before ``start`` are run too (the tracker needs them) but their inputs are not kept.

    Returns
    -------
    dict of model path (str) to a list of ``(N, ...)`` float32 batches.
    """
    start, stop = frames
    est = PoseEstimator(settings=PoseSettings(**{**settings.__dict__, "precision": "float32"}))
    kept: dict[str, list[np.ndarray]] = {}
    frame = [0]
    sessions = {id(a.session): a.session for a in (est.adapter, est.finder) if a is not None}
    for session in sessions.values():
        def observe(x: np.ndarray, key: str = str(session.path)) -> None:
            if start <= frame[0] < stop:
                kept.setdefault(key, []).append(x.copy())
        session.observers.append(observe)

    def advance(_: int) -> None:
        frame[0] += 1

    cameras = discover_sources(videos)
    for _ in iter_keypoints(cameras, est, group=1, max_frames=stop, progress=advance):
        frame[0] = 0  # the next camera starts at its frame 0
    return kept


def calibrate_model(
    videos: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str] | None = None,
    *,
    settings: PoseSettings | None = None,
    frames: tuple[int, int] = (80, 100),
    float_nodes: Sequence[str] = (),
) -> Path:
    """Measure the activation ranges of ``settings.model`` and write its calibration table.

    Parameters
    ----------
    videos : sequence of path
        Calibration videos (or image folders).
    out : path, optional
        The table to write; default beside the model (:func:`calibration_table`).
    settings : PoseSettings, optional
        The front end's settings (the tracking size matters); precision is ignored.
    frames : (int, int)
        Half-open range of frames whose model inputs are calibrated on.
    float_nodes : sequence of str
        Prefixes of node names left in float by the int8 model (written into the table).

    Returns
    -------
    Path of the table written.
    """
    from onnxruntime.quantization import CalibrationDataReader, CalibrationMethod
    from onnxruntime.quantization.calibrate import create_calibrator

    st = settings or PoseSettings()
    if not 0 <= frames[0] < frames[1]:
        raise InputError(f"frames must be a range start:stop with 0 <= start < stop, got {frames}")
    source = _resolve_model(st.model)
    derived = derive_model(source, "float32")
    batches = [b for bs in record_model_inputs(videos, st, frames).values() for b in bs]
    if not batches:
        raise InputError(f"no model inputs recorded in frames {frames[0]}:{frames[1]}")
    name = _input_name(derived.path)

    class Reader(CalibrationDataReader):
        def __init__(self) -> None:
            self._it = iter(batches)

        def get_next(self) -> dict[str, np.ndarray] | None:
            x = next(self._it, None)
            return None if x is None else {name: x}

    with tempfile.TemporaryDirectory(prefix="fvvgraph-calib.") as work:
        calibrator = create_calibrator(
            derived.path, None, augmented_model_path=str(Path(work) / "augmented.onnx"),
            calibrate_method=CalibrationMethod.MinMax,
        )
        calibrator.collect_data(Reader())
        data = calibrator.compute_data()
    ranges = {tensor: [float(np.asarray(d.range_value[0]).item()),
                       float(np.asarray(d.range_value[1]).item())]
              for tensor, d in sorted(data.data.items())}
    target = Path(out) if out is not None else calibration_table(source)
    document: dict[str, Any] = {
        "format": CALIBRATION_FORMAT,
        "version": 1,
        "model": source.name,
        "model_sha256": sha256_file(source),
        "method": "MinMax",
        "frames": list(frames),
        "tracking_input_size": list(st.input_size) if st.input_size else None,
        "samples": int(sum(len(b) for b in batches)),
        "videos": [{"name": c.name, "file": c.path.name,
                    "sha256": sha256_file(c.path) if c.path.is_file() else None}
                   for c in discover_sources(videos)],
        "tools": _tool_versions(),
        "float_nodes": sorted(n.name for n in _nodes(derived.path)
                              if any(n.name.startswith(p) for p in float_nodes)),
        "ranges": ranges,
    }
    write_json(target, document)
    return target


def _nodes(path: Path) -> list[Any]:
    import onnx

    return list(onnx.load(str(path), load_external_data=False).graph.node)


def _input_name(path: Path) -> str:
    import onnx

    return str(onnx.load(str(path), load_external_data=False).graph.input[0].name)
