"""Capture folders: standard layout (one and several takes), Pose2Sim's demo as is, errors."""

from __future__ import annotations

import logging
import shutil
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fvvgraph.errors import InputError
from fvvgraph.io.calibration import read_calibration, write_calibration_toml
from fvvgraph.io.capture import open_capture
from fvvgraph.io.keypoints import MultiViewKeypoints, write_multiview
from fvvgraph.skeleton import BODY_25B, COCO_17

DATA = Path(__file__).resolve().parents[1] / "data" / "pose2sim"


def _views(rng: np.random.Generator, names: tuple[str, ...], take: str) -> MultiViewKeypoints:
    pts = 200 + rng.random((len(names), 5, 17, 2)) * 400
    return MultiViewKeypoints(names, pts, np.full(pts.shape[:3], 0.9), COCO_17, take=take)


@pytest.fixture
def cameras():
    return read_calibration(DATA / "Calib_qualisys.toml")


def _studio(root: Path, cameras, takes: dict[str, MultiViewKeypoints], multi: bool) -> Path:
    write_calibration_toml(root / "calibration.toml", cameras)
    for take, views in takes.items():
        write_multiview(root / "keypoints" / take if multi else root / "keypoints", views)
    return root


def test_single_take(tmp_path: Path, cameras, rng: np.random.Generator) -> None:
    views = _views(rng, ("cam01", "cam02", "cam03", "cam04"), "walk_01")
    root = _studio(tmp_path / "walk_01", cameras, {"walk_01": views}, multi=False)
    (root / "capture.toml").write_text('up = "Z"\nfps = 50\nlayout = "coco_17"\n')
    capture = open_capture(root)
    assert capture.take_names == ["walk_01"]
    assert list(capture.takes["walk_01"]) == ["cam_01", "cam_02", "cam_03", "cam_04"]
    assert (capture.up, capture.fps, capture.layout) == ("z", 50.0, "COCO_17")
    back = capture.read_take("walk_01")
    assert back.camera_names == ("cam_01", "cam_02", "cam_03", "cam_04")
    assert back.layout is COCO_17 and back.fps == 50.0
    assert_allclose(back.points, views.points, atol=1e-4)
    assert capture.labels.labels_for("walk_01") == ("walk",)


def test_several_takes_and_labels(tmp_path: Path, cameras, rng: np.random.Generator,
                                  caplog) -> None:
    takes = {
        "start_01": _views(rng, ("cam1", "cam2", "cam3", "cam4"), "start_01"),
        "walk_02": _views(rng, ("cam1", "cam2", "cam4"), "walk_02"),  # camera 3 failed
    }
    root = _studio(tmp_path / "studio", cameras, takes, multi=True)
    (root / "labels.toml").write_text('[clips]\nwalk_02 = ["walk", "loop"]\n')
    with caplog.at_level(logging.WARNING, logger="fvvgraph.io.capture"):
        capture = open_capture(root)
    assert capture.take_names == ["start_01", "walk_02"]
    assert list(capture.takes["walk_02"]) == ["cam_01", "cam_02", "cam_04"]
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "cam_03 (takes walk_02)" in warnings[0].getMessage()
    assert capture.read_take("walk_02").n_cameras == 3
    assert capture.labels.labels_for("walk_02") == ("walk", "loop")
    with pytest.raises(InputError, match=r"no take 'run'; takes are \['start_01', 'walk_02'\]"):
        capture.read_take("run")


def test_pose2sim_layout_as_is(tmp_path: Path) -> None:
    root = tmp_path / "Demo"
    shutil.copytree(DATA / "cam1_json", root / "pose" / "cam1_json")
    shutil.copytree(DATA / "cam3_json", root / "pose" / "cam3_json")
    (root / "calibration").mkdir()
    shutil.copy(DATA / "Calib_qualisys.toml", root / "calibration")
    capture = open_capture(root)
    assert capture.calibration_path == root / "calibration" / "Calib_qualisys.toml"
    assert list(capture.takes["Demo"]) == ["cam_01", "cam_03"]
    views = capture.read_take("Demo", "BODY_25B")
    assert views.points.shape == (2, 3, 25, 2)


def test_real_pose2sim_demo(pose2sim_demo: Path) -> None:
    capture = open_capture(pose2sim_demo)
    (take,) = capture.take_names
    views = capture.read_take(take, "BODY_25B")
    assert views.points.shape == (4, 100, 25, 2)
    assert views.layout is BODY_25B
    assert views.camera_names == ("cam_01", "cam_02", "cam_03", "cam_04")
    assert (views.confidence > 0).mean() > 0.9


def test_keypoint_camera_missing_from_calibration(tmp_path: Path, cameras,
                                                  rng: np.random.Generator) -> None:
    views = _views(rng, ("cam1", "cam2", "cam7"), "t")
    root = _studio(tmp_path / "t", cameras, {"t": views}, multi=False)
    with pytest.raises(InputError) as info:
        open_capture(root)
    message = str(info.value)
    assert message.startswith(f"{root / 'keypoints' / 'cam7'}: camera 'cam7' is not in the "
                              "calibration calibration.toml")
    assert "'cam_04'" in message


def test_two_folders_for_one_camera(tmp_path: Path, cameras, rng: np.random.Generator) -> None:
    views = _views(rng, ("cam1", "cam_01"), "t")
    root = _studio(tmp_path / "t", cameras, {"t": views}, multi=False)
    with pytest.raises(InputError, match="'cam1' and 'cam_01' are both camera 'cam_01'"):
        open_capture(root)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('up = "w"', r"capture.toml: 'up' must be one of \['auto', 'x'.*got 'w'"),
        ("fps = -3", r"capture.toml: 'fps' must be a positive number, got -3"),
        ('fps = "30"', r"capture.toml: 'fps' must be a positive number, got '30'"),
        ('layout = "BODY_99"', r"capture.toml: 'layout': unknown layout 'BODY_99'; expected one"),
        ("up = ", r"capture.toml: not valid TOML"),
    ],
    ids=["up", "fps-negative", "fps-text", "layout", "broken"],
)
def test_bad_capture_toml(tmp_path: Path, cameras, rng: np.random.Generator, text: str,
                          expected: str) -> None:
    root = _studio(tmp_path / "t", cameras, {"t": _views(rng, ("cam1", "cam2"), "t")},
                   multi=False)
    (root / "capture.toml").write_text(text + "\n")
    with pytest.raises(InputError, match=expected):
        open_capture(root)


def test_unknown_capture_key_is_a_warning(tmp_path: Path, cameras, rng: np.random.Generator,
                                          caplog) -> None:
    root = _studio(tmp_path / "t", cameras, {"t": _views(rng, ("cam1", "cam2"), "t")},
                   multi=False)
    (root / "capture.toml").write_text("fsp = 25\n")
    with caplog.at_level(logging.WARNING, logger="fvvgraph.io.capture"):
        capture = open_capture(root)
    assert capture.fps == 30.0
    assert "ignoring unknown key(s) ['fsp']" in caplog.text


@pytest.mark.parametrize(
    ("setup", "expected"),
    [
        ("no-calibration", "no calibration found"),
        ("two-calibrations", "several calibration files"),
        ("no-keypoints", "no keypoint folder"),
        ("mixed", "mixes camera folders"),
    ],
    ids=["no-calibration", "two-calibrations", "no-keypoints", "mixed"],
)
def test_bad_capture_folders(tmp_path: Path, cameras, rng: np.random.Generator, setup: str,
                             expected: str) -> None:
    root = _studio(tmp_path / "t", cameras, {"t": _views(rng, ("cam1", "cam2"), "t")},
                   multi=False)
    if setup == "no-calibration":
        (root / "calibration.toml").unlink()
    elif setup == "two-calibrations":
        (root / "calibration.toml").rename(root / "a.toml")
        shutil.copy(root / "a.toml", root / "b.toml")
    elif setup == "no-keypoints":
        shutil.rmtree(root / "keypoints")
    else:
        write_multiview(root / "keypoints" / "take2", _views(rng, ("cam1",), "take2"))
    with pytest.raises(InputError, match=expected):
        open_capture(root)
