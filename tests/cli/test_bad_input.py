"""Bad input at the command line: one line naming the file and the field, exit 2, nothing written.

Each case breaks one thing in an otherwise good capture (the Pose2Sim excerpt in tests/data) or
clip file, runs the command the way a user would, and checks the output folder stays empty.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from fvvgraph.cli import main
from fvvgraph.clip import Clip, save_clip
from fvvgraph.skeleton import BODY_25

DATA = Path(__file__).parent.parent / "data" / "pose2sim"


def _capture(tmp_path: Path) -> Path:
    root = tmp_path / "capture"
    for cam in ("cam1_json", "cam3_json"):
        shutil.copytree(DATA / cam, root / "keypoints" / cam)
    shutil.copy(DATA / "Calib_qualisys.toml", root / "calibration.toml")
    return root


def _break_truncated(root: Path) -> str:
    path = root / "keypoints" / "cam1_json" / "cam01.0037.json"
    path.write_text(path.read_text()[:200])
    return "cam01.0037.json"


def _break_not_json(root: Path) -> str:
    (root / "keypoints" / "cam3_json" / "cam03.0036.json").write_text("<html>not json</html>")
    return "cam03.0036.json"


def _break_keypoint_count(root: Path) -> str:
    path = root / "keypoints" / "cam3_json" / "cam03.0038.json"
    path.write_text('{"version": 1.3, "people": [{"person_id": [-1], '
                    '"pose_keypoints_2d": [1, 2, 0.9, 3, 4, 0.8]}]}')
    return "pose_keypoints_2d"


def _break_matrix(root: Path) -> str:
    calib = root / "calibration.toml"
    text = calib.read_text().replace(
        "matrix = [ [ 1673.729614265625, 0.0, 534.494567875], [ 0.0, 1673.79724121875, "
        "963.225891109375], [ 0.0, 0.0, 1.0]]",
        "matrix = [ [ 1673.7, 0.0], [ 0.0, 1673.8], [ 0.0, 0.0]]")
    assert text != calib.read_text()
    calib.write_text(text)
    return "'matrix'"


def _break_missing_camera(root: Path) -> str:
    shutil.copytree(root / "keypoints" / "cam3_json", root / "keypoints" / "cam9_json")
    return "cam9"


@pytest.mark.parametrize(
    ("breaker", "names"),
    [(_break_truncated, "JSON"), (_break_not_json, "JSON"), (_break_keypoint_count, "75 values"),
     (_break_matrix, "3x3"), (_break_missing_camera, "calibration")],
    ids=["truncated-json", "not-json", "keypoint-count", "non-3x3-matrix", "uncalibrated-camera"],
)
def test_triangulate_refuses_a_broken_capture(tmp_path: Path, capsys, breaker, names: str) -> None:
    root = _capture(tmp_path)
    where = breaker(root)
    out = tmp_path / "out"
    status = main(["triangulate", str(root), "--out", str(out), "--layout", "BODY_25B"])
    err = capsys.readouterr().err.strip()
    assert status == 2
    assert len(err.splitlines()) == 1, err
    assert where in err and names in err, err
    assert not out.exists() or not any(out.iterdir())


def _bvh(path: Path, frames: list[str], frame_count: int | None = None) -> Path:
    path.write_text(
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
        "Zrotation Yrotation Xrotation\n JOINT Chest\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation "
        "Yrotation Xrotation\n  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\nMOTION\n"
        f"Frames: {len(frames) if frame_count is None else frame_count}\nFrame Time: 0.033333\n"
        + "".join(f + "\n" for f in frames))
    return path


def _good_clip(tmp_path: Path) -> Path:
    rng = np.random.default_rng(1)
    pos = rng.normal(size=(20, 25, 3))
    return save_clip(Clip(pos, np.ones((20, 25)), 30.0, "good", BODY_25), tmp_path / "good.npz")


@pytest.mark.parametrize(
    ("make", "names"),
    [
        (lambda d: _bvh(d / "short.bvh", ["0 90 0 0 0 0 0 0 0", "0 90 0 0 0 0 0 0"]),
         ["short.bvh", "line", "9"]),
        (lambda d: _bvh(d / "empty.bvh", []),
         ["empty.bvh", "'Frames' says 0 but the MOTION section has no frame lines"]),
    ],
    ids=["bvh-channel-count", "empty-clip"],
)
def test_detect_refuses_a_broken_clip(tmp_path: Path, capsys, make, names: list[str]) -> None:
    bad = make(tmp_path)
    out = tmp_path / "matches.json"
    status = main(["detect", str(_good_clip(tmp_path)), str(bad), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert status == 2 and len(err.splitlines()) == 1, err
    assert all(n in err for n in names), err
    assert not out.exists()


def test_detect_refuses_a_clip_with_nothing_in_it(tmp_path: Path, capsys) -> None:
    empty = save_clip(Clip(np.full((5, 25, 3), np.nan), np.zeros((5, 25)), 30.0, "void", BODY_25),
                      tmp_path / "void.npz")
    out = tmp_path / "matches.json"
    status = main(["detect", str(_good_clip(tmp_path)), str(empty), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert status == 2 and len(err.splitlines()) == 1
    assert "void" in err and "missing" in err, err
    assert not out.exists()
