"""onnxruntime sessions: provider choice, threads, batching, bad model files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fvvgraph.detector.pose2d import bundled_model, choose_providers, open_session
from fvvgraph.errors import InputError

pytest.importorskip("onnxruntime")


@pytest.mark.parametrize(
    ("available", "expected"),
    [
        (["AzureExecutionProvider", "CPUExecutionProvider"], ["CPUExecutionProvider"]),
        (["CPUExecutionProvider", "CUDAExecutionProvider", "TensorrtExecutionProvider"],
         ["TensorrtExecutionProvider", "CUDAExecutionProvider", "CPUExecutionProvider"]),
    ],
    ids=["cpu-only", "gpu"],
)
def test_best_providers_first(available: list[str], expected: list[str]) -> None:
    assert choose_providers(None, available) == expected


def test_requested_provider_short_name_and_unknown() -> None:
    have = ["CUDAExecutionProvider", "CPUExecutionProvider"]
    assert choose_providers(["cuda"], have) == ["CUDAExecutionProvider", "CPUExecutionProvider"]
    with pytest.raises(InputError, match=r"'rocm' is not available; available: \["):
        choose_providers(["rocm"], have)


def test_missing_and_corrupt_model_files(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"nothere\.onnx: model file not found"):
        open_session(tmp_path / "nothere.onnx")
    bad = tmp_path / "broken.onnx"
    bad.write_bytes(b"\x08\x07 this is not a protobuf" * 10)
    with pytest.raises(InputError, match=r"broken\.onnx: not an ONNX model onnxruntime can load"):
        open_session(bad)
    with pytest.raises(InputError, match="threads must be a positive integer"):
        open_session(bundled_model(), threads=0)


def test_session_describes_io_and_loops_over_a_fixed_batch() -> None:
    session = open_session(bundled_model("pose_landmark_lite"), threads=1)
    assert session.providers[-1] == "CPUExecutionProvider"
    assert not session.batch_dynamic  # the export fixed the batch to 1
    assert session.inputs[0].shape == (1, 3, 256, 256)
    assert "Identity [1,195]" in session.describe()
    x = np.random.default_rng(3).random((3, 3, 256, 256), dtype=np.float32)
    out = session.run(x)  # three calls, concatenated
    assert out["Identity"].shape == (3, 195)
    assert_allclose(out["Identity"][1], session.run(x[1:2])["Identity"][0], rtol=1e-5)
