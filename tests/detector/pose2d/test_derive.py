"""Model variants made at first use: symbolic axes (bit-exact), int8, the cache that holds them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fvvgraph._io import sha256_file
from fvvgraph.detector.pose2d import bundled_model, open_session
from fvvgraph.detector.pose2d.derive import (
    calibration_table,
    derive_model,
    dynamic_axes_model,
    equalise_depthwise,
)
from fvvgraph.errors import InputError

pytest.importorskip("onnxruntime")
onnx = pytest.importorskip("onnx")


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("models")


def _image(h: int, w: int, n: int, seed: int) -> np.ndarray:
    return (np.random.default_rng(seed).random((n, h, w, 3)) * 255).astype(np.float32)


def test_symbolic_axes_reproduce_the_exported_model_bit_for_bit(cache: Path) -> None:
    derived = derive_model(bundled_model("tfpose_mobilenet_thin"), "float32", cache=cache)
    assert derived.size_free and derived.native_size == (432, 368)
    assert derived.manifest["verification"]["max_abs_difference"] == 0.0
    fixed = open_session(bundled_model("tfpose_mobilenet_thin"), threads=1)
    dynamic = open_session(derived.path, threads=1)
    assert dynamic.batch_dynamic and dynamic.inputs[0].shape == (None, None, None, 3)
    assert dynamic.outputs[0].shape[-1] == 57
    x = _image(368, 432, 3, seed=1)
    want = fixed.run(x)  # three calls of one
    got = dynamic.run(x)  # one call of three
    name = fixed.outputs[0].name
    assert np.array_equal(got[name], want[name])
    # Any size that is a multiple of the grid runs, and one batch gives each sample's own result.
    small = _image(256, 192, 2, seed=2)
    both = dynamic.run(small)[name]
    assert both.shape == (2, 32, 24, 57)
    assert np.array_equal(both[1:], dynamic.run(small[1:])[name])


def test_equalisation_moves_only_exponents() -> None:
    model = onnx.load(str(bundled_model("tfpose_mobilenet_thin")))
    before = {i.name: onnx.numpy_helper.to_array(i) for i in model.graph.initializer}
    assert equalise_depthwise(model) > 50  # the backbone's and every stage's separable convs
    changed = 0
    for init in model.graph.initializer:
        a, b = before[init.name], onnx.numpy_helper.to_array(init)
        if not np.array_equal(a, b):
            changed += 1
            ratio = b[a != 0] / a[a != 0]
            assert np.array_equal(np.exp2(np.round(np.log2(np.abs(ratio)))), np.abs(ratio))
    assert changed > 50


def test_cache_is_reused_checked_and_deterministic(cache: Path, tmp_path: Path) -> None:
    first = derive_model(bundled_model("tfpose_mobilenet_thin"), "float32", cache=cache)
    stamp = first.path.stat().st_mtime_ns
    again = derive_model(bundled_model("tfpose_mobilenet_thin"), "float32", cache=cache)
    assert again.path == first.path and again.path.stat().st_mtime_ns == stamp
    # Same source and tools, another cache: the same bytes.
    other = derive_model(bundled_model("tfpose_mobilenet_thin"), "float32", cache=tmp_path)
    assert sha256_file(other.path) == sha256_file(first.path)
    # A damaged file no longer matches its manifest and is made again.
    other.path.write_bytes(other.path.read_bytes()[:1000])
    repaired = derive_model(bundled_model("tfpose_mobilenet_thin"), "float32", cache=tmp_path)
    assert sha256_file(repaired.path) == sha256_file(first.path)
    names = [p.name for p in tmp_path.iterdir()]
    assert all(not n.startswith(".") for n in names)  # nothing temporary left


def test_int8_variant_is_made_from_the_shipped_table(cache: Path) -> None:
    table = calibration_table(bundled_model("tfpose_mobilenet_thin"))
    doc = json.loads(table.read_text())
    assert doc["format"] == "fvvgraph.int8-calibration" and doc["frames"] == [80, 100]
    assert doc["model_sha256"] == sha256_file(bundled_model("tfpose_mobilenet_thin"))
    derived = derive_model(bundled_model("tfpose_mobilenet_thin"), "int8", cache=cache)
    assert derived.manifest["made_from"]["calibration_sha256"] == sha256_file(table)
    ops = {n.op_type for n in onnx.load(str(derived.path)).graph.node}
    assert {"QuantizeLinear", "DequantizeLinear"} <= ops
    again = derive_model(bundled_model("tfpose_mobilenet_thin"), "int8", cache=cache / "again")
    assert sha256_file(again.path) == sha256_file(derived.path)


def test_bad_requests_are_named(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"unknown precision 'int4'; expected one of"):
        derive_model(bundled_model("tfpose_mobilenet_thin"), "int4", cache=tmp_path)
    with pytest.raises(InputError, match=r"nothere\.onnx: model file not found"):
        derive_model(tmp_path / "nothere.onnx", cache=tmp_path)
    copy = tmp_path / "copy.onnx"
    copy.write_bytes(bundled_model("tfpose_mobilenet_thin").read_bytes())
    with pytest.raises(InputError, match=r"copy\.int8-calibration\.json: int8 calibration table "
                                         r"not found"):
        derive_model(copy, "int8", cache=tmp_path)
    model = onnx.load(str(bundled_model("tfpose_mobilenet_thin")))
    model.graph.input[0].type.tensor_type.shape.dim[0].dim_value = 4
    with pytest.raises(InputError, match="batch of 1"):
        dynamic_axes_model(model)
