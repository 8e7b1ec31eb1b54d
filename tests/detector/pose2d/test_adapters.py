"""Adapters: detection from model inputs and outputs, clear errors for models that do not fit."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fvvgraph.detector.pose2d import (
    BlazePoseAdapter,
    Crop,
    PafAdapter,
    bundled_model,
    detect_adapter,
    make_adapter,
    open_session,
)
from fvvgraph.detector.pose2d.blazepose import roi_from_alignment
from fvvgraph.detector.pose2d.session import ModelSession
from fvvgraph.errors import InputError
from fvvgraph.skeleton import BODY_25

pytest.importorskip("onnxruntime")


@dataclass
class _Arg:
    name: str
    shape: list[object]
    type: str = "tensor(float)"


class _FakeOrt:
    """Stands in for an onnxruntime session: only its declared inputs and outputs matter here."""

    def __init__(self, inputs: list[_Arg], outputs: list[_Arg]) -> None:
        self._inputs, self._outputs = inputs, outputs

    def get_inputs(self) -> list[_Arg]:
        return self._inputs

    def get_outputs(self) -> list[_Arg]:
        return self._outputs

    def get_providers(self) -> list[str]:
        return ["CPUExecutionProvider"]


def _fake(inputs: list[_Arg], outputs: list[_Arg]) -> ModelSession:
    return ModelSession(_FakeOrt(inputs, outputs), Path("custom.onnx"))


@pytest.mark.parametrize(("model", "expected"),
                         [("tfpose_mobilenet_thin", "paf"), ("pose_landmark_lite", "blazepose")],
                         ids=["paf", "blazepose"])
def test_bundled_models_are_detected(model: str, expected: str) -> None:
    session = open_session(bundled_model(model), threads=1)
    assert detect_adapter(session) == expected
    adapter = make_adapter(session)
    assert adapter.name == expected
    assert adapter.input_size == ((432, 368) if expected == "paf" else (256, 256))


def test_a_model_with_unexpected_outputs_is_named() -> None:
    session = open_session(bundled_model("pose_landmark_lite"), threads=1)
    with pytest.raises(InputError, match=r"pose_landmark_lite\.onnx: outputs: expected 19 "
                                         r"heatmaps \+ 38 part-affinity fields.*got Identity"):
        make_adapter(session, "paf")
    odd = _fake([_Arg("x", [1, 3, 224, 224])], [_Arg("logits", [1, 1000])])
    with pytest.raises(InputError, match=r"custom\.onnx: no adapter fits this model \(inputs "
                                         r"x \[1,3,224,224\]; outputs logits \[1,1000\]\)"):
        make_adapter(odd)
    with pytest.raises(InputError, match=r"unknown adapter 'rtm'; expected one of \['auto', "):
        make_adapter(odd, "rtm")


def test_layouts_are_read_from_shapes() -> None:
    # OpenPose-caffe-like: NCHW input, heatmaps and fields as two NCHW outputs, dynamic batch.
    split = _fake([_Arg("data", ["N", 3, 368, 368])],
                  [_Arg("heat", ["N", 19, 46, 46]), _Arg("paf", ["N", 38, 46, 46])])
    adapter = PafAdapter(split)
    assert adapter.input_size == (368, 368) and split.batch_dynamic
    image = np.zeros((100, 80, 3), dtype=np.uint8)
    image[..., 2] = 255  # blue in RGB: channel 0 once the adapter turns it to BGR
    sample = adapter.prepare(image, Crop((39.5, 49.5), 80.0, 100.0))
    assert sample.shape == (3, 368, 368)
    assert_allclose(sample[:, 184, 184], [255.0, 0.0, 0.0])
    heat = np.zeros((19, 46, 46), dtype=np.float32)
    assert adapter.decode({"heat": heat, "paf": np.zeros((38, 46, 46), np.float32)},
                          Crop((39.5, 49.5), 80.0, 100.0)) == []
    # A landmark model exported channels-last (as the original TFLite) is fine too.
    nhwc = _fake([_Arg("in", [1, 256, 256, 3])], [_Arg("lm", [1, 195]), _Arg("flag", [1, 1])])
    assert BlazePoseAdapter(nhwc).prepare(image, Crop((40.0, 50.0), 90.0, 90.0)).shape == (
        256, 256, 3)
    # Symbolic image axes (a size-free model) run at the size asked for, and need one.
    free = _fake([_Arg("x", ["N", 3, "h", "w"])], [_Arg("o", ["N", 57, "gh", "gw"])])
    assert PafAdapter(free, input_size=(192, 256)).input_size == (192, 256)
    with pytest.raises(InputError, match=r"custom\.onnx: input 'x': the image size is symbolic"):
        PafAdapter(free)
    with pytest.raises(InputError, match=r"input size must be multiples of 8"):
        PafAdapter(free, input_size=(190, 256))
    with pytest.raises(InputError, match=r"input 'data': the model takes 368x368 images only"):
        PafAdapter(split, input_size=(192, 256))
    with pytest.raises(InputError, match="expected a square image, got 320x256"):
        BlazePoseAdapter(_fake([_Arg("x", [1, 3, 256, 320])],
                               [_Arg("lm", [1, 195]), _Arg("flag", [1, 1])]))


def test_blazepose_crop_follows_the_body() -> None:
    # MediaPipe's rule: centre on the hips, side 2 x radius x 1.25, upright along hips → top.
    crop = roi_from_alignment(np.array([500.0, 900.0]), np.array([500.0, 500.0]))
    assert crop.center == (500.0, 900.0) and crop.angle == pytest.approx(0.0)
    assert crop.width == pytest.approx(1000.0)
    leaning = roi_from_alignment(np.array([0.0, 0.0]), np.array([100.0, -100.0]))
    assert leaning.angle == pytest.approx(np.pi / 4)  # top to the right: clockwise on screen
    adapter = BlazePoseAdapter(open_session(bundled_model("pose_landmark_lite"), threads=1))
    pts = np.full((25, 2), np.nan)
    conf = np.zeros(25)
    pts[BODY_25.index("MidHip")], pts[BODY_25.index("Neck")] = (500, 900), (500, 600)
    pts[BODY_25.index("Nose")] = (500, 500)
    conf[[BODY_25.index("MidHip"), BODY_25.index("Neck"), BODY_25.index("Nose")]] = 0.9
    crop = adapter.crop_for(pts, conf)
    assert crop is not None
    assert crop.center == (500.0, 900.0) and crop.angle == pytest.approx(0.0)
    assert crop.width == pytest.approx(2 * 1.15 * 400 * 1.25)
    assert adapter.crop_for(pts, np.zeros(25)) is None


def test_heatmap_refinement_moves_only_sure_landmarks() -> None:
    from fvvgraph.detector.pose2d.blazepose import refine_from_heatmaps

    heat = np.full((3, 64, 64), -10.0)  # logits: probability ~0 everywhere
    heat[0, 20, 31] = 10.0  # a sure peak at column 31, row 20, near landmark 0
    heat[1, 40, 10] = -0.5  # landmark 1: a weak bump (probability 0.38)
    pts = np.array([[30 * 4.0, 21 * 4.0], [11 * 4.0, 40 * 4.0], [300.0, 10.0]])
    out = refine_from_heatmaps(pts, heat, 4.0)
    np.testing.assert_allclose(out[0], [31 * 4.0, 20 * 4.0], atol=0.01)
    np.testing.assert_array_equal(out[1:], pts[1:])  # weak heatmap; outside the heatmap


def test_little_toes_lie_outward_of_the_foot_index() -> None:
    from fvvgraph.detector.pose2d.blazepose import SMALL_TOE_BACK, SMALL_TOE_SIDE, small_toes
    from fvvgraph.detector.pose2d.layouts import BLAZEPOSE_33_JOINTS

    lm = np.zeros((33, 3))
    at = {n: i for i, n in enumerate(BLAZEPOSE_33_JOINTS)}
    for side, x in (("L", 20.0), ("R", -20.0)):  # the performer's left at +x (facing -z)
        lm[at[f"{side}Hip"]] = (x / 2, 0, 0)
        lm[at[f"{side}Knee"]] = (x, 50, 0)
        lm[at[f"{side}Ankle"]] = (x, 100, 0)
        lm[at[f"{side}Heel"]] = (x, 105, 5)
        lm[at[f"{side}FootIndex"]] = (x, 108, -15)
    toes = small_toes(lm)
    length = float(np.hypot(3, 20))
    back = SMALL_TOE_BACK * np.array([0.0, 3.0])
    np.testing.assert_allclose(toes[0], [20 + SMALL_TOE_SIDE * length, 108] - back)
    np.testing.assert_allclose(toes[1], [-20 - SMALL_TOE_SIDE * length, 108] - back)
    lm[at["LHeel"]] = lm[at["LFootIndex"]]  # a degenerate foot gives no toe
    assert np.isnan(small_toes(lm)[0]).all() and np.isfinite(small_toes(lm)[1]).all()
