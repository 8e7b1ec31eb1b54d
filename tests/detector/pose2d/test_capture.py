"""Writing the capture folder, and the ``fvvgraph pose2d`` command."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from fvvgraph._io import read_versioned_json
from fvvgraph.cli import main
from fvvgraph.detector.pose2d import estimate_capture, open_source, write_capture
from fvvgraph.detector.pose2d.run import CameraKeypoints
from fvvgraph.errors import InputError
from fvvgraph.skeleton import BODY_25

pytest.importorskip("onnxruntime")


def _fake_camera(name: str, src_path: Path, frames: int = 2) -> CameraKeypoints:
    pts = np.full((frames, 25, 2), np.nan)
    conf = np.zeros((frames, 25))
    pts[0, :3] = [[10.0, 20.0], [30.0, 40.0], [50.0, 60.0]]
    conf[0, :3] = 0.7
    return CameraKeypoints(name, pts, conf, open_source(src_path))


def test_write_capture_layout(tmp_path: Path, videos: list[Path], pose2sim_demo: Path) -> None:
    calib = pose2sim_demo / "calibration" / "Calib_qualisys.toml"
    out = write_capture(tmp_path / "cap", [_fake_camera("cam01", videos[0])], calibration=calib)
    files = sorted(p.name for p in (out / "keypoints" / "cam01").iterdir())
    assert files == ["cam01_000000000000_keypoints.json", "cam01_000000000001_keypoints.json"]
    first = json.loads((out / "keypoints" / "cam01" / files[0]).read_text())
    assert first["people"][0]["pose_keypoints_2d"][:6] == [10.0, 20.0, 0.7, 30.0, 40.0, 0.7]
    assert len(first["people"][0]["pose_keypoints_2d"]) == 75
    assert json.loads((out / "keypoints" / "cam01" / files[1]).read_text())["people"] == []
    assert (out / "calibration.toml").read_bytes() == calib.read_bytes()
    doc = read_versioned_json(out / "pose2d.json", "pose2d")
    assert doc["cameras"][0]["frames_with_person"] == 1 and doc["layout"] == "BODY_25"
    assert 'fps = 60.0' in (out / "capture.toml").read_text()
    # Writing again replaces the camera's folder and leaves nothing temporary behind.
    write_capture(out, [_fake_camera("cam01", videos[0], frames=1)])
    assert len(list((out / "keypoints" / "cam01").iterdir())) == 1
    assert [p.name for p in (out / "keypoints").iterdir()] == ["cam01"]


def test_estimate_capture_reads_back(tmp_path: Path, videos: list[Path]) -> None:
    from fvvgraph.io.keypoints import read_openpose_camera

    out = estimate_capture(videos[:2], tmp_path / "cap", max_frames=2)
    pts, conf, numbers = read_openpose_camera(out / "keypoints" / "cam02", "BODY_25")
    assert pts.shape == (2, 25, 2) and numbers.tolist() == [0, 1]
    assert (conf.max(axis=1) > 0).all()
    doc = read_versioned_json(out / "pose2d.json", "pose2d")
    assert doc["adapter"] == "blazepose" and doc["model"]["file"] == "pose_landmark_full.onnx"
    assert (conf[:, [BODY_25.index(j) for j in ("LHeel", "RBigToe", "LSmallToe")]] > 0).any()


def test_corrupt_video_leaves_nothing_behind(tmp_path: Path, videos: list[Path]) -> None:
    data = videos[2].read_bytes()
    cut = tmp_path / "in" / "cam03.mp4"
    cut.parent.mkdir()
    cut.write_bytes(data[: len(data) // 2])
    shutil.copy(videos[0], tmp_path / "in" / "cam01.mp4")
    out = tmp_path / "cap"
    with pytest.raises(InputError, match=r"cam03\.mp4: "):
        estimate_capture([tmp_path / "in"], out, model="pose_landmark_lite",
                         bootstrap="whole-image")
    assert not (out / "keypoints").exists()


def test_cli_writes_a_capture(tmp_path: Path, videos: list[Path], pose2sim_demo: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    calib = pose2sim_demo / "calibration" / "Calib_qualisys.toml"
    code = main(["pose2d", str(videos[3]), "--out", str(tmp_path / "cap"), "--max-frames", "1",
                 "--model", "pose_landmark_lite", "--calibration", str(calib), "--threads", "1"])
    assert code == 0
    assert "1 cameras: cam04" in capsys.readouterr().out
    assert (tmp_path / "cap" / "keypoints" / "cam04" / "cam04_000000000000_keypoints.json").exists()
    assert read_versioned_json(tmp_path / "cap" / "pose2d.json", "pose2d")["bootstrap"] == "paf"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["missing.mp4"], "missing.mp4: no such video file or image folder"),
        (["{video}", "--model", "{here}"], "not an ONNX model onnxruntime can load"),
        (["{video}", "--calibration", "nope.toml"], "nope.toml: calibration file not found"),
        (["{video}", "--provider", "tensorrt"], "'tensorrt' is not available"),
    ],
    ids=["missing-video", "bad-model", "missing-calibration", "unavailable-provider"],
)
def test_cli_bad_input_exits_2(args: list[str], message: str, tmp_path: Path,
                               videos: list[Path], capsys: pytest.CaptureFixture[str]) -> None:
    bad_model = tmp_path / "here.onnx"
    bad_model.write_text("no model")
    argv = [a.format(video=videos[0], here=bad_model) for a in args]
    assert main(["pose2d", *argv, "--out", str(tmp_path / "cap"), "--max-frames", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("fvvgraph pose2d: error: ") and message in err
    assert err.count("\n") == 1
