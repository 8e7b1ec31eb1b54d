"""OpenPose JSON readers: file names, versions, layouts, errors, and choosing the performer."""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from fvvgraph.errors import InputError
from fvvgraph.io.calibration import read_calibration
from fvvgraph.io.keypoints import (
    MultiViewKeypoints,
    read_openpose_camera,
    read_openpose_views,
    write_multiview,
    write_openpose_camera,
)
from fvvgraph.skeleton import BODY_25, BODY_25B, COCO_17, HALPE_26

DATA = Path(__file__).resolve().parents[1] / "data" / "pose2sim"


def _person(J: int, centre: tuple[float, float], size: float, conf: float = 0.8,
            rng: np.random.Generator | None = None) -> list[float]:
    """A flat ``[x, y, c] * J`` person: keypoints spread over a ``size`` px box."""
    rng = rng or np.random.default_rng(0)
    xy = np.asarray(centre) + (rng.random((J, 2)) - 0.5) * size
    return np.column_stack([xy, np.full(J, conf)]).reshape(-1).tolist()


def _write(path: Path, people: list[list[float]], version: float = 1.3,
           key: str = "pose_keypoints_2d") -> None:
    doc = {"version": version, "people": [{"person_id": [-1], key: p} for p in people]}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc))


# ------------------------------------------------------------------------- file names, frames


def test_pose2sim_excerpt_frame_numbers_and_shape() -> None:
    points, conf, numbers = read_openpose_camera(DATA / "cam1_json", "BODY_25B")
    assert_array_equal(numbers, [36, 37, 38])
    assert points.shape == (3, 25, 2) and conf.shape == (3, 25)
    missing = conf == 0
    assert np.isnan(points[missing]).all() and np.isfinite(points[~missing]).all()


def test_openpose_names_missing_frames_are_filled(tmp_path: Path) -> None:
    J = 17
    for f in (0, 1, 3):
        _write(tmp_path / "a" / f"take_{f:012d}_keypoints.json", [_person(J, (100, 100), 80)])
    for f in (1, 2, 3):
        _write(tmp_path / "b" / f"cam02.{f:04d}.json", [_person(J, (300, 100), 80)])
    views = read_openpose_views({"a": tmp_path / "a", "b": tmp_path / "b"}, "COCO_17")
    assert views.frame_numbers is not None
    assert_array_equal(views.frame_numbers, [0, 1, 2, 3])
    seen = views.confidence.max(axis=2) > 0
    assert_array_equal(seen, [[True, True, False, True], [False, True, True, True]])
    assert np.isnan(views.points[0, 2]).all()


def test_duplicate_frame_numbers_name_both_files(tmp_path: Path) -> None:
    _write(tmp_path / "cam1" / "x_0004.json", [])
    _write(tmp_path / "cam1" / "y_0004.json", [])
    with pytest.raises(InputError, match=r"cam1: frame 4 appears twice: x_0004.json and y_0004"):
        read_openpose_camera(tmp_path / "cam1", "BODY_25")


@pytest.mark.parametrize(
    ("version", "key", "person_id"),
    [(1.0, "pose_keypoints", False), (1.1, "pose_keypoints", False),
     (1.2, "pose_keypoints_2d", False), (1.3, "pose_keypoints_2d", True)],
    ids=["v1.0", "v1.1", "v1.2", "v1.3"],
)
def test_versions(tmp_path: Path, version: float, key: str, person_id: bool) -> None:
    flat = _person(25, (200, 300), 100)
    flat[3 * 4 + 2] = 0.0  # keypoint 4 not found
    person: dict[str, object] = {key: flat}
    if person_id:
        person["person_id"] = [-1]
    (tmp_path / "f_000000000007_keypoints.json").write_text(
        json.dumps({"version": version, "people": [person]}))
    points, conf, numbers = read_openpose_camera(tmp_path, "BODY_25")
    assert_array_equal(numbers, [7])
    assert_allclose(points[0, 0], flat[:2])
    assert np.isnan(points[0, 4]).all() and conf[0, 4] == 0
    assert_allclose(conf[0, 5], 0.8)


def test_write_read_round_trip(tmp_path: Path, rng: np.random.Generator) -> None:
    F, J = 6, 25
    pts = rng.random((F, J, 2)) * 1000
    conf = rng.uniform(0.1, 1.0, (F, J))
    conf[2, 3] = 0.0
    pts[4, 7] = np.nan
    write_openpose_camera(tmp_path / "cam7", pts, conf, prefix="walk_cam7", start_frame=10)
    back, back_conf, numbers = read_openpose_camera(tmp_path / "cam7", BODY_25)
    assert_array_equal(numbers, np.arange(10, 16))
    ok = back_conf > 0
    assert not ok[2, 3] and not ok[4, 7] and ok.sum() == F * J - 2
    assert_allclose(back[ok], pts[ok], atol=1e-4)
    assert_allclose(back_conf[ok], conf[ok], atol=1e-4)


def test_write_multiview_reads_back(tmp_path: Path, rng: np.random.Generator) -> None:
    pts = rng.random((2, 4, 17, 2)) * 500
    mv = MultiViewKeypoints(("c1", "c2"), pts, np.full((2, 4, 17), 0.9), COCO_17, take="t")
    folders = write_multiview(tmp_path, mv)
    back = read_openpose_views(dict(zip(mv.camera_names, folders, strict=True)), COCO_17)
    assert_allclose(back.points, pts, atol=1e-4)


# ------------------------------------------------------------------------------------ layouts


@pytest.mark.parametrize(("J", "expected"), [(17, COCO_17), (25, BODY_25), (26, HALPE_26)],
                         ids=["17-COCO", "25-BODY_25", "26-HALPE"])
def test_layout_guessed_from_count(tmp_path: Path, J: int, expected, caplog) -> None:
    _write(tmp_path / "c" / "c.0000.json", [_person(J, (100, 100), 50)])
    with caplog.at_level(logging.INFO, logger="fvvgraph.io.keypoints"):
        views = read_openpose_views({"c": tmp_path / "c"})
    assert views.layout is expected
    assert ("assuming layout BODY_25" in caplog.text) == (J == 25)


def test_body25b_data_without_layout_warns(caplog) -> None:
    with caplog.at_level(logging.WARNING, logger="fvvgraph.io.keypoints"):
        views = read_openpose_views({"cam1": DATA / "cam1_json", "cam3": DATA / "cam3_json"})
    assert views.layout is BODY_25
    assert "look like BODY_25B" in caplog.text


def test_expected_joints_must_agree_with_layout(tmp_path: Path) -> None:
    _write(tmp_path / "c" / "c.0000.json", [_person(25, (100, 100), 50)])
    with pytest.raises(InputError, match="'expected_joints' is 17 but layout 'BODY_25' has 25"):
        read_openpose_camera(tmp_path / "c", "BODY_25", expected_joints=17)
    with pytest.raises(InputError, match=r"expected 51 values \(17 keypoints x 3\) as asked"):
        read_openpose_camera(tmp_path / "c", expected_joints=17)


# ------------------------------------------------------------------------------- bad input


def _copy_excerpt(tmp_path: Path) -> Path:
    folder = tmp_path / "cam1"
    shutil.copytree(DATA / "cam1_json", folder)
    return folder


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (lambda text: text[: len(text) // 2], r"cam1/cam01.0037.json: not valid JSON \(line 1"),
        (lambda text: "garbage", r"cam1/cam01.0037.json: not valid JSON"),
        (lambda text: "[1, 2]", r"cam1/cam01.0037.json: expected a JSON object with 'people'"),
        (lambda text: '{"version": 1.3}', r"cam1/cam01.0037.json: 'people' is missing"),
        (lambda text: '{"version": 1.3, "people": [{"person_id": [-1]}]}',
         r"cam1/cam01.0037.json: 'people\[0\].pose_keypoints_2d' is missing"),
        (lambda text: '{"version": 1.3, "people": [{"pose_keypoints_2d": ["a", 1, 2]}]}',
         r"cam1/cam01.0037.json: 'people\[0\].pose_keypoints_2d' must be a flat list of numbers"),
        (lambda text: '{"version": 2.5, "people": []}',
         r"cam1/cam01.0037.json: 'version' must be one of \[1.0, 1.1, 1.2, 1.3\], got 2.5"),
    ],
    ids=["truncated", "not-json", "not-object", "no-people", "no-keypoints", "not-numbers",
         "version"],
)
def test_bad_file_names_file_and_field(tmp_path: Path, content, expected: str) -> None:
    folder = _copy_excerpt(tmp_path)
    path = folder / "cam01.0037.json"
    path.write_text(content(path.read_text()))
    with pytest.raises(InputError, match=expected):
        read_openpose_camera(folder, "BODY_25B")


def test_wrong_keypoint_count_for_layout(tmp_path: Path) -> None:
    folder = _copy_excerpt(tmp_path)
    path = folder / "cam01.0038.json"
    doc = json.loads(path.read_text())
    doc["people"][1]["pose_keypoints_2d"] = doc["people"][1]["pose_keypoints_2d"][:54]
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError) as info:
        read_openpose_camera(folder, "BODY_25")
    assert str(info.value) == (
        f"{folder}/cam01.0038.json: 'people[1].pose_keypoints_2d': expected 75 values "
        "(25 keypoints x 3) for layout BODY_25, got 54"
    )


def test_unknown_count_without_layout(tmp_path: Path) -> None:
    _write(tmp_path / "c" / "c.0000.json", [_person(18, (100, 100), 50)])
    with pytest.raises(InputError, match=r"c.0000.json: 'people\[0\].pose_keypoints_2d': "
                       r"expected 51 \(COCO_17\), 75 \(BODY_25\), 78 \(HALPE_26\) values, got 54"):
        read_openpose_camera(tmp_path / "c")


def test_inconsistent_counts_without_layout(tmp_path: Path) -> None:
    _write(tmp_path / "c" / "c.0000.json", [_person(17, (100, 100), 50)])
    _write(tmp_path / "c" / "c.0001.json", [_person(25, (100, 100), 50)])
    with pytest.raises(InputError, match=r"c.0001.json: .* expected 51 values \(17 keypoints x 3\)"
                       r" as in c.0000.json, got 75"):
        read_openpose_camera(tmp_path / "c")


@pytest.mark.parametrize(
    ("files", "expected"),
    [([], "no OpenPose \\*.json keypoint files"), (["nodigits.json"], "holds no frame number")],
    ids=["empty", "no-digits"],
)
def test_bad_folders(tmp_path: Path, files: list[str], expected: str) -> None:
    (tmp_path / "c").mkdir()
    for name in files:
        _write(tmp_path / "c" / name, [])
    with pytest.raises(InputError, match=expected):
        read_openpose_camera(tmp_path / "c", "BODY_25")


def test_nobody_anywhere_needs_a_layout(tmp_path: Path) -> None:
    _write(tmp_path / "c" / "c.0000.json", [])
    with pytest.raises(InputError, match="nobody is detected in any file"):
        read_openpose_camera(tmp_path / "c")
    points, conf, _ = read_openpose_camera(tmp_path / "c", "COCO_17")
    assert points.shape == (1, 17, 2) and not conf.any()


# ------------------------------------------------------------------------ choosing the person


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_frames=st.integers(3, 12))
def test_performer_is_the_big_person_whatever_the_order(tmp_path_factory, seed: int,
                                                        n_frames: int) -> None:
    """A bystander (small, lower confidence) listed first or second: the performer is kept."""
    rng = np.random.default_rng(seed)
    folder = tmp_path_factory.mktemp("cam")
    big, small = [], []
    for f in range(n_frames):
        big.append(_person(17, (500 + 3 * f, 400), 400, 0.8, rng))
        small.append(_person(17, (60, 300 - 2 * f), 150, 0.5, rng))
        people = [big[-1], small[-1]] if rng.random() < 0.5 else [small[-1], big[-1]]
        _write(folder / f"c.{f:04d}.json", people)
    points, _, _ = read_openpose_camera(folder, "COCO_17")
    expected = np.array(big).reshape(n_frames, 17, 3)[..., :2]
    assert_allclose(points, expected)


def test_split_body_is_merged_back() -> None:
    # frame 37 of camera 1: OpenPose found the performer as two partial skeletons
    _, conf, numbers = read_openpose_camera(DATA / "cam1_json", "BODY_25B")
    f = int(np.flatnonzero(numbers == 37)[0])
    doc = json.loads((DATA / "cam1_json" / "cam01.0037.json").read_text())
    upper, lower = (np.array(p["pose_keypoints_2d"]).reshape(25, 3) for p in doc["people"][:2])
    for part in (upper, lower):
        seen = part[:, 2] > 0
        assert (conf[f, seen] > 0).all()
    assert (conf[f] > 0).sum() == 25


def _triangulate(points: np.ndarray, conf: np.ndarray, cams) -> np.ndarray:
    """Plain DLT of ``(C, J, 2)`` undistorted pixels → ``(J, 3)`` (NaN with < 2 views)."""
    out = np.full((points.shape[1], 3), np.nan)
    for j in range(points.shape[1]):
        rows = []
        for c, cam in enumerate(cams):
            if conf[c, j] > 0:
                x, y = cam.undistort_pixels(points[c, j])
                P = cam.projection
                rows += [x * P[2] - P[0], y * P[2] - P[1]]
        if len(rows) >= 4:
            X = np.linalg.svd(np.array(rows))[2][-1]
            out[j] = X[:3] / X[3]
    return out


@pytest.mark.parametrize("use_calibration", [True, False], ids=["calibrated", "score-only"])
def test_real_trial_one_performer_in_every_frame(pose2sim_demo: Path,
                                                  use_calibration: bool) -> None:
    cams = read_calibration(pose2sim_demo / "calibration" / "Calib_qualisys.toml")
    folders = {f"cam{c}": pose2sim_demo / "pose" / f"cam{c}_json" for c in range(1, 5)}
    views = read_openpose_views(folders, "BODY_25B", cameras=cams if use_calibration else None,
                                take="balancing", fps=60.0)
    assert views.points.shape == (4, 100, 25, 2)
    assert views.layout is BODY_25B and views.fps == 60.0
    order = cams.ordered(list(views.camera_names))
    for f in range(views.n_frames):
        X = _triangulate(views.points[:, f], views.confidence[:, f], order)
        for c, cam in enumerate(order):
            seen = (views.confidence[c, f] > 0) & np.isfinite(X[:, 0])
            error = np.linalg.norm(cam.project(X[seen]) - views.points[c, f, seen], axis=1)
            # her points agree across the 4 cameras; the bystander's would be metres off
            assert np.median(error) < 40, (f, cam.name, np.median(error))
        # and, camera by camera, the chosen person is the biggest detection of the file
        for c in range(4):
            path = folders[f"cam{c + 1}"] / f"cam0{c + 1}.{f:04d}.json"
            sizes = []
            for person in json.loads(path.read_text())["people"]:
                k = np.array(person["pose_keypoints_2d"]).reshape(25, 3)
                k = k[k[:, 2] > 0, :2]
                sizes.append(np.hypot(*(k.max(axis=0) - k.min(axis=0))))
            chosen = views.points[c, f][views.confidence[c, f] > 0]
            size = np.hypot(*(chosen.max(axis=0) - chosen.min(axis=0)))
            assert size >= max(sizes) - 1e-6, (f, c)


def test_calibration_overrules_a_bigger_bystander(pose2sim_demo: Path, tmp_path: Path) -> None:
    """Blow the camera-1 bystander up to 4x (it then outscores the performer): only the calibration
    can tell that it is not the performer (its points do not agree with cameras 2-4)."""
    cams = read_calibration(pose2sim_demo / "calibration" / "Calib_qualisys.toml")
    folders = {f"cam{c}": pose2sim_demo / "pose" / f"cam{c}_json" for c in range(1, 5)}
    reference = read_openpose_views(folders, "BODY_25B", cameras=cams)
    cam1 = tmp_path / "cam1_json"
    cam1.mkdir()
    for path in sorted(folders["cam1"].glob("*.json")):
        doc = json.loads(path.read_text())
        for person in doc["people"]:
            k = np.array(person["pose_keypoints_2d"]).reshape(25, 3)
            if np.nanmedian(np.where(k[:, 2] > 0, k[:, 0], np.nan)) < 200:  # the bystander
                k[:, :2] = (k[:, :2] - [60, 500]) * 4 + [60, 500]
                person["pose_keypoints_2d"] = k.reshape(-1).tolist()
        (cam1 / path.name).write_text(json.dumps(doc))
    folders["cam1"] = cam1
    fooled = read_openpose_views(folders, "BODY_25B")
    assert not np.allclose(np.nan_to_num(fooled.points[0]), np.nan_to_num(reference.points[0]))
    chosen = read_openpose_views(folders, "BODY_25B", cameras=cams)
    assert_allclose(chosen.points, reference.points)
