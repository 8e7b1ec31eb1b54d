"""Calibration readers and writer: Pose2Sim TOML, OpenCV FileStorage YAML/XML (EasyMocap)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.cameras import Camera, rodrigues_to_matrix
from fvvgraph.errors import InputError
from fvvgraph.io.calibration import read_calibration, write_calibration_toml

DATA = Path(__file__).resolve().parents[1] / "data" / "pose2sim"
TOML = DATA / "Calib_qualisys.toml"


def _same_cameras(a, b) -> None:
    assert len(a) == len(b)
    for ca, cb in zip(a.values(), b.values(), strict=True):
        assert_allclose(ca.K, cb.K, rtol=0, atol=1e-12)
        assert_allclose(ca.R, cb.R, rtol=0, atol=1e-12)
        assert_allclose(ca.t, cb.t, rtol=0, atol=1e-12)
        assert_allclose(ca.dist, cb.dist, rtol=0, atol=1e-15)
        assert ca.size == cb.size


def test_pose2sim_toml_reads_four_portrait_cameras() -> None:
    cams = read_calibration(TOML)
    assert cams.names == ["cam_01", "cam_02", "cam_03", "cam_04"]
    cam = cams["cam1_json"]  # Pose2Sim's keypoint folder name finds the section
    assert cam.name == "cam_01"
    assert cam.size == (1088, 1920)
    assert_allclose(cam.K[0, 0], 1681.244873046875)
    assert_allclose(cam.dist, [-0.000721609375, 0.002187234375, 9.5e-06, 1.078125e-05, 0])
    assert_allclose(cam.R, rodrigues_to_matrix(np.array([1.68827548, 1.04832205, -0.41955852])),
                    atol=1e-8)
    assert_allclose(cam.t, [0.32110489, 0.95633206, 2.89071305], atol=1e-8)


def test_real_sample_calibration_matches_committed_copy(pose2sim_demo: Path) -> None:
    _same_cameras(read_calibration(pose2sim_demo / "calibration" / "Calib_qualisys.toml"),
                  read_calibration(TOML))


def test_every_camera_sees_the_performer_in_front() -> None:
    # the performer stands near the world origin: it must project inside each portrait image
    for cam in read_calibration(TOML).values():
        u, v = cam.project(np.zeros(3))
        assert 0 < u < cam.size[0] and 0 < v < cam.size[1], cam.name


@pytest.mark.parametrize(
    "path",
    [DATA / "intri.yml", DATA / "extri.yml", DATA, DATA / "calibration.xml"],
    ids=["easymocap-intri", "easymocap-extri", "easymocap-folder", "opencv-xml"],
)
def test_opencv_filestorage_layouts_match_the_toml(path: Path) -> None:
    _same_cameras(read_calibration(path), read_calibration(TOML))


def test_easymocap_names_and_both_files_in_source() -> None:
    cams = read_calibration(DATA / "intri.yml")
    assert cams.names == ["01", "02", "03", "04"]
    assert "extri.yml" in cams.source


def test_write_toml_round_trip(tmp_path: Path) -> None:
    cams = read_calibration(TOML)
    out = write_calibration_toml(tmp_path / "calibration.toml", cams)
    _same_cameras(read_calibration(out), cams)
    assert "[metadata]" in out.read_text()
    assert not list(tmp_path.glob(".*"))  # no temporary left behind


rotations = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3)


@settings(max_examples=30, deadline=None)
@given(rvec=rotations, t=st.lists(st.floats(-10, 10), min_size=3, max_size=3),
       f=st.floats(100, 5000), k3=st.sampled_from([0.0, 0.01]))
def test_write_read_round_trip_property(tmp_path_factory: pytest.TempPathFactory,
                                        rvec: list[float], t: list[float], f: float,
                                        k3: float) -> None:
    cam = Camera("studio cam/1", K=[[f, 0, 320], [0, f * 1.01, 240], [0, 0, 1]],
                 R=rodrigues_to_matrix(np.array(rvec)), t=t, dist=[0.1, -0.02, 1e-4, 0, k3],
                 size=(640, 480))
    path = tmp_path_factory.mktemp("rt") / "c.toml"
    back = read_calibration(write_calibration_toml(path, [cam]))["studio cam/1"]
    assert_allclose(back.R, cam.R, atol=1e-12)
    assert_allclose(back.K, cam.K)
    assert_allclose(back.t, cam.t)
    assert_allclose(back.dist, cam.dist)


def _bad_toml(tmp_path: Path, old: str, new: str) -> Path:
    path = tmp_path / "calib.toml"
    text = TOML.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ("matrix = [ [ 1673.729614265625, 0.0, 534.494567875], [ 0.0, 1673.79724121875, "
         "963.225891109375], [ 0.0, 0.0, 1.0]]",
         "matrix = [ [ 1.0, 0.0], [ 0.0, 1.0], [ 0.0, 0.0]]",
         "calib.toml: camera 'cam_02': 'matrix' must be 3x3, got 3x2"),
        ("distortions = [ -0.000747609375, 0.00213728125, 1.51875e-05, 4.546875e-06]",
         "distortions = [ 0.1, 0.2]",
         "calib.toml: camera 'cam_02': 'distortions' must have 4 or 5 values, got 2"),
        ("translation = [ -0.11152829000000017, 0.7766184800000001, 3.0675519599999994]",
         "translation = [ 1.0, 2.0]",
         "calib.toml: camera 'cam_02': 'translation' must have 3 values, got 2"),
        ("rotation = [ 1.34975875, 1.5963809099999993, -1.1983285799999999]",
         "rotation = [ 1.0, 2.0, 3.0, 4.0]",
         "calib.toml: camera 'cam_02': 'rotation' must be a Rodrigues 3-vector or 3x3, got 4"),
        ('name = "cam_02"\nsize = [ 1088.0, 1920.0]', 'name = "cam_02"\nsize = "big"',
         "calib.toml: camera 'cam_02': 'size' must be numbers"),
        ("fisheye = false\n\n[cam_03]", "fisheye = true\n\n[cam_03]",
         "calib.toml: camera 'cam_02': 'fisheye' must be false"),
        ("[cam_01]", "[cam_01", "calib.toml: not valid TOML"),
    ],
    ids=["matrix-3x2", "distortions-2", "translation-2", "rotation-4", "size-text", "fisheye",
         "broken-toml"],
)
def test_bad_toml_names_file_camera_and_field(tmp_path: Path, old: str, new: str,
                                              expected: str) -> None:
    path = _bad_toml(tmp_path, old, new)
    with pytest.raises(InputError) as info:
        read_calibration(path)
    assert str(info.value).startswith(str(path.parent) + "/" + expected)
    assert "\n" not in str(info.value)


def test_missing_field_and_not_a_rotation(tmp_path: Path) -> None:
    path = _bad_toml(tmp_path, "translation = [ 0.5030217200000007, 0.04894934000000083, "
                     "4.406564460000002]\n", "")
    with pytest.raises(InputError, match=r"calib.toml: camera 'cam_04': 'translation' is missing"):
        read_calibration(path)
    path = tmp_path / "scaled.toml"
    path.write_text('[a]\nsize = [4, 4]\nmatrix = [[1,0,0],[0,1,0],[0,0,1]]\n'
                    'distortions = [0,0,0,0]\nrotation = [[2,0,0],[0,1,0],[0,0,1]]\n'
                    'translation = [0,0,0]\n')
    with pytest.raises(InputError, match=r"scaled.toml: camera 'a': 'rotation'.*not a rotation"):
        read_calibration(path)


@pytest.mark.parametrize(
    ("name", "text", "expected"),
    [
        ("c.yml", "%YAML:1.0\n---\nK: !!opencv-matrix\n  rows: 3\n  cols: 2\n  dt: d\n"
         "  data: [1, 0, 0, 1, 0, 0]\n", "c.yml: camera 'c': 'K' must be 3x3, got 3x2"),
        ("c.yml", "%YAML:1.0\n---\nK: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
         "  data: [1, 0, 0]\n", "c.yml: line 3: an opencv-matrix needs rows, cols"),
        ("c.yml", "%YAML:1.0\n---\nnames: [a]\nK_a: [[1,0,0],[0,1,0],[0,0,1]]\nR_a: [0,0,0]\n",
         "c.yml: camera 'a': 'T_a' is missing"),
        ("c.yml", "%YAML:1.0\n---\nfoo: 1\n", "c.yml: no cameras found"),
        ("c.xml", "<opencv_storage><K>1 2", "c.xml: not valid XML"),
        ("c.json", "{}", "c.json: unknown calibration file type '.json'"),
    ],
    ids=["yaml-3x2", "yaml-short-data", "yaml-missing-T", "yaml-no-camera", "xml-broken",
         "suffix"],
)
def test_bad_filestorage_names_file_and_field(tmp_path: Path, name: str, text: str,
                                              expected: str) -> None:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_calibration(path)
    assert str(info.value).startswith(f"{path.parent}/{expected}")


def test_single_camera_opencv_yaml_with_image_size(tmp_path: Path) -> None:
    path = tmp_path / "left.yaml"
    path.write_text(
        "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
        "   rows: 3\n   cols: 3\n   dt: d\n"
        "   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n"
        "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
        "   data: [ -0.1, 0.01, 0., 0., 0. ]\n"
    )
    (cam,) = read_calibration(path).values()
    assert cam.name == "left" and cam.size == (640, 480)
    assert_allclose(cam.R, np.eye(3))
    assert_allclose(cam.dist, [-0.1, 0.01, 0, 0, 0])
