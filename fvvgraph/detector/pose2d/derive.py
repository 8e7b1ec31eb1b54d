"""Variants of a pose model made at first use: symbolic batch (and image) axes, int8 weights.

The bundled models were exported with a fixed batch of 1 and a fixed image size. This module
rewrites those axes to symbolic ones with the ``onnx`` package (so the cameras of a frame go
through the model in one call, and a fully convolutional model runs at any input size), and
quantises the result to int8 with onnxruntime's own static quantisation, from activation ranges
calibrated once on real frames and shipped beside the model.

Derived files are never committed: they are made from the bundled model the first time they are
asked for, into ``<cache>/models/`` (``$FVVGRAPH_CACHE`` or ``~/.cache/fvvgraph``), under a name
that holds the source model's sha256, the calibration table's sha256 and the versions of onnx,
onnxruntime and of the recipe below. Each derived file has a manifest beside it (its own sha256,
what it was made from, the verification figures); a file whose manifest is missing or whose
bytes no longer match it is made again. Derivation is deterministic: the same source, table and
tool versions give the same bytes.

Verification, before a derived model is kept:

``float32``
    On a fixed input at the source's own size, the derived model's outputs must equal the
    source's exactly (the rewrite touches shapes only, no weights), and a batch of two must give
    each sample's single-run outputs.
``int8``
    It must load, accept a batch and give finite outputs of the float model's shapes; its
    accuracy is measured on real frames (``benchmarks/bench_pose2d.py`` and the tests).
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph._io import atomic_path, sha256_file, write_json
from fvvgraph.errors import InputError, input_error

__all__ = [
    "DERIVE_RECIPE",
    "PRECISIONS",
    "DerivedModel",
    "calibration_table",
    "derive_model",
    "dynamic_axes_model",
    "equalise_depthwise",
    "model_cache_dir",
]

log = logging.getLogger(__name__)

#: Precisions a model can be run at.
PRECISIONS: tuple[str, ...] = ("float32", "int8")
#: Version of the derivation recipe; part of every derived file's name.
DERIVE_RECIPE = 2
#: Operators that never depend on the image size (a graph of only these runs at any size).
_SIZE_FREE_OPS = frozenset({
    "Conv", "Relu", "Concat", "MaxPool", "AveragePool", "Transpose", "Add", "Mul", "Sub", "Clip",
    "Sigmoid", "LeakyRelu", "PRelu", "BatchNormalization", "Identity",
})
_CALIBRATION_SUFFIX = ".int8-calibration.json"


def model_cache_dir() -> Path:
    """Where derived models live: ``$FVVGRAPH_CACHE/models`` or ``~/.cache/fvvgraph/models``."""
    root = Path(os.environ.get("FVVGRAPH_CACHE", Path.home() / ".cache" / "fvvgraph"))
    return root / "models"


@dataclass(frozen=True)
class DerivedModel:
    """A derived model file and what it was made from.

    Parameters
    ----------
    path : Path
        The ``.onnx`` file to open.
    source : Path
        The model it was derived from.
    precision : {'float32', 'int8'}
    native_size : (int, int)
        ``(width, height)`` of the source model's image input, pixels.
    size_free : bool
        Whether the image axes are symbolic too (the model runs at any input size).
    manifest : dict
        What the manifest beside the file says (sha256s, tool versions, verification figures).
    """

    path: Path
    source: Path
    precision: str
    native_size: tuple[int, int]
    size_free: bool
    manifest: dict[str, Any]


def _tool_versions() -> dict[str, str]:
    import onnx
    import onnxruntime as ort

    return {"onnx": onnx.__version__, "onnxruntime": ort.__version__}


def _image_layout(model: Any) -> tuple[bool, int, int]:
    """``(channels_last, height, width)`` of a model's first input, a fixed-size 3-channel image."""
    dims = [d.dim_value if d.HasField("dim_value") else 0
            for d in model.graph.input[0].type.tensor_type.shape.dim]
    if len(dims) == 4 and dims[3] == 3 and dims[1] and dims[2]:
        return True, dims[1], dims[2]
    if len(dims) == 4 and dims[1] == 3 and dims[2] and dims[3]:
        return False, dims[2], dims[3]
    raise InputError(f"expected a 4D image input with 3 channels, got dims {dims}")


def dynamic_axes_model(model: Any) -> tuple[Any, bool]:
    """A copy of an ONNX model with a symbolic batch axis (and image axes, if size-free).

    Parameters
    ----------
    model : onnx.ModelProto
        A model whose first input is one ``(1, H, W, 3)`` or ``(1, 3, H, W)`` image.

    Returns
    -------
    model : onnx.ModelProto
        Input axis 0 is ``'batch'``; when every operator is size-free (:data:`_SIZE_FREE_OPS`),
        the image axes are ``'height'`` and ``'width'`` too. Output shapes are inferred afresh.
        Depthwise convolutions are equalised with the convolutions after them
        (:func:`equalise_depthwise`), which changes no output bit and readies int8.
    size_free : bool

    Raises
    ------
    InputError
        The first input is not a batch-of-1 image, or a shape would not infer.
    """
    import onnx

    out = onnx.ModelProto()
    out.CopyFrom(model)
    if len(out.graph.input) != 1:
        raise InputError(f"expected one image input, got {len(out.graph.input)} inputs")
    dims = out.graph.input[0].type.tensor_type.shape.dim
    channels_last, _, _ = _image_layout(out)
    if not (dims[0].HasField("dim_value") and dims[0].dim_value == 1) and not dims[0].dim_param:
        raise InputError("expected the image input's first axis to be a batch of 1")
    size_free = {n.op_type for n in out.graph.node} <= _SIZE_FREE_OPS
    _resize_by_scales(out)
    equalise_depthwise(out)
    dims[0].dim_param = "batch"
    if size_free:
        h_axis, w_axis = (1, 2) if channels_last else (2, 3)
        dims[h_axis].dim_param = "height"
        dims[w_axis].dim_param = "width"
    del out.graph.value_info[:]
    for o in out.graph.output:
        for k, d in enumerate(o.type.tensor_type.shape.dim):
            d.dim_param = f"{o.name}_{k}"
    try:
        inferred = onnx.shape_inference.infer_shapes(out, strict_mode=True)
    except Exception as exc:  # onnx raises its own InferenceError types
        raise InputError(f"the shapes of the rewritten model do not infer ({exc})") from exc
    by_name = {v.name: v for v in inferred.graph.output}
    for o in out.graph.output:
        o.type.CopyFrom(by_name[o.name].type)
        if o.type.tensor_type.shape.dim:
            o.type.tensor_type.shape.dim[0].dim_param = "batch"
    onnx.checker.check_model(out)
    return out, size_free


def _resize_by_scales(model: Any) -> None:
    """Resize nodes with constant output ``sizes`` (batch 1 baked in) get the same ``scales``.

    A size-free batch needs ``scales``: ``sizes`` of ``(1, C, h, w)`` would resize a batch of
    two to one. The scales are the sizes over the input shape inferred at batch 1, exact ratios.
    """
    import onnx
    from onnx import numpy_helper

    inits = {i.name: i for i in model.graph.initializer}
    resizes = [n for n in model.graph.node
               if n.op_type == "Resize" and len(n.input) == 4 and n.input[3] in inits]
    if not resizes:
        return
    inferred = onnx.shape_inference.infer_shapes(model)
    shapes = {v.name: [d.dim_value for d in v.type.tensor_type.shape.dim]
              for v in [*inferred.graph.value_info, *inferred.graph.input]}
    for node in resizes:
        sizes = numpy_helper.to_array(inits[node.input[3]]).astype(np.int64)
        before = shapes.get(node.input[0])
        if before is None or len(before) != len(sizes) or not all(before) or sizes[0] != 1:
            continue
        name = f"{node.name}/scales_for_any_batch"
        scales = (sizes / np.asarray(before, dtype=np.int64)).astype(np.float32)
        model.graph.initializer.append(numpy_helper.from_array(scales, name))
        node.input[2] = name
        node.input[3] = ""


def equalise_depthwise(model: Any) -> int:
    """Cross-layer equalisation of depthwise → pointwise convolutions, in powers of two.

    A MobileNet's depthwise channels have ranges orders of magnitude apart, so one int8 scale
    per tensor loses the small ones. Scaling depthwise channel ``c`` by ``1 / s_c`` and the
    pointwise weights reading it by ``s_c`` (Nagel et al., "Data-Free Quantization Through
    Weight Equalization and Bias Correction", ICCV 2019; ``s_c = sqrt(r1_c r2_c) / r2_c`` from
    the two weight ranges) leaves the function unchanged; rounding ``s_c`` to a power of two
    makes it unchanged bit for bit (only exponents move), which the float verification checks.
    A ReLU between the two passes positive scales through.

    Returns the number of depthwise → pointwise pairs equalised (the model is changed in place).
    """
    from onnx import numpy_helper

    inits = {i.name: i for i in model.graph.initializer}
    consumers: dict[str, list[Any]] = {}
    for n in model.graph.node:
        for i in n.input:
            consumers.setdefault(i, []).append(n)

    def group(n: Any) -> int:
        return next((int(a.i) for a in n.attribute if a.name == "group"), 1)

    def arr(name: str) -> np.ndarray:
        return np.asarray(numpy_helper.to_array(inits[name]))

    def put(name: str, a: np.ndarray) -> None:
        inits[name].CopyFrom(numpy_helper.from_array(a.astype(np.float32), name))

    done = 0
    for dw in model.graph.node:
        if dw.op_type != "Conv" or len(dw.input) < 2 or dw.input[1] not in inits:
            continue
        wd = arr(dw.input[1])
        C = wd.shape[0]
        if wd.ndim != 4 or wd.shape[1] != 1 or group(dw) != C or C < 2:
            continue
        nxt = consumers.get(dw.output[0], [])
        if len(nxt) == 1 and nxt[0].op_type == "Relu":
            nxt = consumers.get(nxt[0].output[0], [])
        if len(nxt) != 1 or nxt[0].op_type != "Conv" or group(nxt[0]) != 1:
            continue
        pw = nxt[0]
        if pw.input[1] not in inits or arr(pw.input[1]).shape[1] != C:
            continue
        wp = arr(pw.input[1])
        r1 = np.abs(wd).reshape(C, -1).max(axis=1).astype(np.float64)
        r2 = np.abs(np.moveaxis(wp, 1, 0)).reshape(C, -1).max(axis=1).astype(np.float64)
        scale = np.ones(C)
        ok = (r1 > 0) & (r2 > 0)
        scale[ok] = np.sqrt(r1[ok] * r2[ok]) / r2[ok]
        scale = np.exp2(np.round(np.log2(scale)))
        put(dw.input[1], wd / scale[:, None, None, None])
        if len(dw.input) > 2 and dw.input[2] in inits:
            put(dw.input[2], arr(dw.input[2]) / scale)
        put(pw.input[1], wp * scale[None, :, None, None])
        done += 1
    return done


def calibration_table(source: str | os.PathLike[str]) -> Path:
    """The int8 calibration table shipped beside a model (``<stem>.int8-calibration.json``)."""
    path = Path(source)
    return path.with_name(path.stem + _CALIBRATION_SUFFIX)


def _verification_input(model_path: Path, batch: int) -> tuple[str, np.ndarray]:
    """A fixed, image-like input (smooth gradients plus seeded noise) at the model's own size."""
    import onnx

    model = onnx.load(str(model_path), load_external_data=False)
    channels_last, h, w = _image_layout(model)
    rng = np.random.default_rng(20201)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    base = np.stack([xx / w, yy / h, 0.5 + 0.5 * np.sin(xx / 7.0) * np.cos(yy / 11.0)], axis=-1)
    images = np.stack([np.clip(base + 0.2 * rng.standard_normal(base.shape), 0, 1)
                       for _ in range(batch)]).astype(np.float32)
    # tf-pose style BGR 0-255 when the model is NHWC, MediaPipe-style [0, 1] otherwise.
    images = images * np.float32(255.0) if channels_last else np.transpose(images, (0, 3, 1, 2))
    return model.graph.input[0].name, np.ascontiguousarray(images)


def _run(path: Path, name: str, x: np.ndarray) -> list[np.ndarray]:
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    options.log_severity_level = 3
    session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    return [np.asarray(v) for v in session.run(None, {name: x})]


def _verify_float(source: Path, derived: Path) -> dict[str, Any]:
    name, x = _verification_input(source, 2)
    want = [np.concatenate(parts) for parts in
            zip(*(_run(source, name, x[i:i + 1]) for i in range(2)), strict=True)]
    got = _run(derived, name, x)
    single = _run(derived, name, x[:1])
    diffs = [float(np.max(np.abs(g - w))) for g, w in zip(got, want, strict=True)]
    single_diffs = [float(np.max(np.abs(s - w[:1]))) for s, w in zip(single, want, strict=True)]
    if max(diffs) != 0.0 or max(single_diffs) != 0.0:
        raise InputError(
            f"{derived}: the model with symbolic axes does not reproduce {source.name} "
            f"(largest output difference {max(diffs + single_diffs):.3g}); not used"
        )
    return {"max_abs_difference": 0.0, "batch_checked": 2}


def _verify_int8(reference: Path, derived: Path, source: Path) -> dict[str, Any]:
    """The int8 model loads, takes a batch and gives finite outputs of the float model's shapes.

    How far its outputs lie from the float model's on this synthetic input is recorded, not
    judged: quantisation ranges come from real frames, and accuracy is measured on real frames
    (``benchmarks/bench_pose2d.py``, and the tests against the shipped OpenPose keypoints).
    """
    name, x = _verification_input(source, 2)
    want = _run(reference, name, x)
    got = _run(derived, name, x)
    errors = []
    for g, w in zip(got, want, strict=True):
        if g.shape != w.shape or not np.isfinite(g).all():
            raise InputError(f"{derived}: the int8 model gives outputs of shape {g.shape} "
                             f"(finite: {bool(np.isfinite(g).all())}), expected finite "
                             f"{w.shape}; not used")
        errors.append(float(np.max(np.abs(g - w))) / (float(np.ptp(w)) or 1.0))
    return {"synthetic_input_error_fraction_of_range": round(max(errors), 6), "batch_checked": 2}


def _manifest_ok(path: Path, manifest_path: Path,
                 expected: dict[str, Any]) -> dict[str, Any] | None:
    """The manifest if ``path`` exists, its bytes match it and it was made from ``expected``."""
    if not (path.is_file() and manifest_path.is_file()):
        return None
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(manifest, dict) or manifest.get("made_from") != expected:
        return None
    if manifest.get("sha256") != sha256_file(path):
        log.warning("%s does not match its manifest; deriving it again", path)
        return None
    return manifest


def _make(path: Path, expected: dict[str, Any], build: Any) -> dict[str, Any]:
    """Build ``path`` (``build(tmp_path) -> verification dict``) unless a valid copy exists."""
    manifest_path = path.with_suffix(".json")
    found = _manifest_ok(path, manifest_path, expected)
    if found is not None:
        return found
    failed = path.with_suffix(".failed.json")
    try:  # a derivation that failed its verification with these very inputs is not retried
        refused = json.loads(failed.read_text(encoding="utf-8"))
        if refused.get("made_from") == expected:
            raise InputError(str(refused["reason"]))
    except (OSError, ValueError, KeyError, AttributeError):
        pass
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_path(path) as tmp:
            verification = build(tmp)
    except InputError as exc:
        write_json(failed, {"format": "fvvgraph.derived-model-refused", "version": 1,
                            "made_from": expected, "reason": str(exc)})
        raise
    manifest = {
        "format": "fvvgraph.derived-model",
        "version": 1,
        "file": path.name,
        "sha256": sha256_file(path),
        "made_from": expected,
        "verification": verification,
    }
    write_json(manifest_path, manifest)
    log.info("derived %s", path)
    return manifest


def _quantize(float_model: Path, table: Path, out: Path) -> None:
    """Static int8 quantisation (QDQ, uint8 activations, int8 weights per channel), ``table``'s
    ranges, its ``float_nodes`` left in float."""
    import inspect

    from onnxruntime.quantization import quantize_static
    from onnxruntime.quantization.calibrate import TensorData

    if "calibration_cache_path" not in inspect.signature(quantize_static).parameters:
        raise InputError("int8 precision needs an onnxruntime whose quantize_static takes "
                         "calibration_cache_path; upgrade onnxruntime")
    document = json.loads(table.read_text(encoding="utf-8"))
    try:
        ranges = {name: TensorData(lowest=np.float32(lo), highest=np.float32(hi))
                  for name, (lo, hi) in document["ranges"].items()}
    except (KeyError, TypeError, ValueError) as exc:
        raise input_error(table, "expected 'ranges': {tensor: [lowest, highest]}",
                          field="ranges") from exc
    float_nodes = document.get("float_nodes", [])
    if not isinstance(float_nodes, list) or not all(isinstance(n, str) for n in float_nodes):
        raise input_error(table, "expected a list of node names", field="float_nodes")
    # onnxruntime's quantiser logs advice on the root logger; the library never prints.
    root_logger = logging.getLogger()
    advice = _DropAdvice()
    root_logger.addFilter(advice)
    try:
        _quantize_with(float_model, ranges, float_nodes, out)
    finally:
        root_logger.removeFilter(advice)


class _DropAdvice(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith("Please consider")


def _quantize_with(float_model: Path, ranges: dict[str, Any], float_nodes: list[str],
                   out: Path) -> None:
    from onnxruntime.quantization import CalibrationMethod, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.calibrate import TensorsData, save_tensors_data

    with tempfile.TemporaryDirectory(prefix="fvvgraph-quant.") as work:
        cache = Path(work) / "ranges.json"
        save_tensors_data(TensorsData(CalibrationMethod.MinMax, ranges), cache)
        quantize_static(
            str(float_model), str(Path(work) / "model.onnx"), None,
            calibration_cache_path=str(cache),
            quant_format=QuantFormat.QDQ,
            activation_type=QuantType.QUInt8,
            weight_type=QuantType.QInt8,
            # 7-bit weights: without VNNI, u8 x s8 products are summed pairwise in int16 and can
            # saturate; with them the result is the same on every x86 CPU, VNNI or not.
            reduce_range=True,
            per_channel=True,
            calibrate_method=CalibrationMethod.MinMax,
            nodes_to_exclude=float_nodes,
            extra_options={"ActivationSymmetric": False, "WeightSymmetric": True},
        )
        shutil.copyfile(Path(work) / "model.onnx", out)


def derive_model(
    source: str | os.PathLike[str],
    precision: str = "float32",
    *,
    calibration: str | os.PathLike[str] | None = None,
    cache: str | os.PathLike[str] | None = None,
) -> DerivedModel:
    """The variant of ``source`` with symbolic axes, at ``precision``, made (or found) in the cache.

    Parameters
    ----------
    source : path
        An ONNX model with one image input of batch 1.
    precision : {'float32', 'int8'}
    calibration : path, optional
        int8 only: the activation ranges (JSON, ``{"ranges": {tensor: [lowest, highest]}}``);
        default the table shipped beside the model (:func:`calibration_table`).
    cache : path, optional
        Folder of derived models (default :func:`model_cache_dir`).

    Returns
    -------
    DerivedModel

    Raises
    ------
    InputError
        Unknown precision, a source that is not a batch-of-1 image model, no calibration table
        for int8, onnx not installed, or a derived model that fails its verification.
    """
    if precision not in PRECISIONS:
        raise InputError(f"unknown precision {precision!r}; expected one of {list(PRECISIONS)}")
    try:
        import onnx
    except ImportError as exc:
        raise InputError("deriving models needs the onnx package, which is not installed "
                         "here: pip install onnx") from exc
    src = Path(source)
    if not src.is_file():
        raise input_error(src, "model file not found")
    folder = Path(cache) if cache is not None else model_cache_dir()
    try:
        model = onnx.load(str(src))
        _, h, w = _image_layout(model)
    except InputError as exc:
        raise input_error(src, str(exc), field=f"input '{model.graph.input[0].name}'") from exc
    except Exception as exc:  # protobuf's DecodeError and friends
        raise input_error(src, f"not an ONNX model ({exc})") from exc
    src_sha = sha256_file(src)
    tools = _tool_versions()
    made_from: dict[str, Any] = {"source": src.name, "source_sha256": src_sha,
                                 "recipe": DERIVE_RECIPE, **tools}
    tag = f"r{DERIVE_RECIPE}-onnx{tools['onnx']}-ort{tools['onnxruntime']}"
    dynamic = folder / f"{src.stem}.{src_sha[:16]}.dynamic.{tag}.onnx"

    def build_dynamic(tmp: Path) -> dict[str, Any]:
        try:
            rewritten, size_free = dynamic_axes_model(model)
        except InputError as exc:
            raise input_error(src, str(exc)) from exc
        onnx.save(rewritten, str(tmp))
        return {**_verify_float(src, tmp), "size_free": size_free}

    manifest = _make(dynamic, made_from, build_dynamic)
    size_free = bool(manifest["verification"]["size_free"])
    path = dynamic
    if precision == "int8":
        table = Path(calibration) if calibration is not None else calibration_table(src)
        if not table.is_file():
            raise input_error(table, "int8 calibration table not found (make one with "
                              "python -m fvvgraph.cli.calibrate_pose2d)")
        table_sha = sha256_file(table)
        int8_from = {**made_from, "calibration": table.name, "calibration_sha256": table_sha}
        path = folder / f"{src.stem}.{src_sha[:16]}.int8-{table_sha[:12]}.{tag}.onnx"

        def build_int8(tmp: Path) -> dict[str, Any]:
            _quantize(dynamic, table, tmp)
            return {**_verify_int8(dynamic, tmp, src), "size_free": size_free}

        manifest = _make(path, int8_from, build_int8)
    return DerivedModel(path, src, precision, (w, h), size_free, manifest)
