"""The front end on the real Pose2Sim balancing-trial videos, against the shipped OpenPose JSON."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fvvgraph.detector.pose2d import (
    CameraKeypoints,
    PoseEstimator,
    Track,
    estimate_keypoints,
    open_source,
)
from fvvgraph.errors import InputError
from fvvgraph.skeleton import BODY_25, BODY_25B

pytest.importorskip("onnxruntime")
COMMON = BODY_25.common_joints(BODY_25B)
FRAMES = 3  # as in conftest.py
MODELS = ("tfpose_mobilenet_thin", "pose_landmark_full")


@pytest.fixture(scope="module")
def shipped(pose2sim_demo: Path):  # type: ignore[no-untyped-def]
    """The shipped BODY_25B keypoints of the performer (``read_openpose_views``) and cameras."""
    from fvvgraph.io.calibration import read_calibration
    from fvvgraph.io.keypoints import read_openpose_views

    cameras = read_calibration(pose2sim_demo / "calibration" / "Calib_qualisys.toml")
    folders = {f"cam0{c}": pose2sim_demo / "pose" / f"cam{c}_json" for c in range(1, 5)}
    return read_openpose_views(folders, "BODY_25B", cameras=cameras), cameras


def _pixel_errors(cams: list[CameraKeypoints], shipped_views) -> np.ndarray:  # type: ignore[no-untyped-def]
    ours = np.stack([c.points for c in cams])[:, :, [i for i, _ in COMMON]]
    ref = shipped_views.points[:, :FRAMES, [k for _, k in COMMON]]
    return np.linalg.norm(ours - ref, axis=-1)


@pytest.mark.parametrize("model", MODELS, ids=["paf", "blazepose"])
def test_close_to_the_shipped_openpose(model: str, estimates, shipped) -> None:  # type: ignore[no-untyped-def]
    cams = estimates[model]
    assert [c.name for c in cams] == ["cam01", "cam02", "cam03", "cam04"]
    assert all(c.points.shape == (FRAMES, 25, 2) for c in cams)
    assert all((c.confidence.max(axis=1) > 0).all() for c in cams)  # the performer every frame
    errors = _pixel_errors(cams, shipped[0])
    # cam01 also sees a bystander at its left edge: the performer must be the one picked.
    assert np.nanmedian(errors[0]) < 25.0
    # On 1088x1920 images: a median of at most 25 px over the shared joints (the 80-frame
    # figures of benchmarks/bench_pose2d.py are 13.6 px and 17 px).
    assert np.nanmedian(errors) < 25.0
    # cam02 is the hard view (the bottom-up model splits the performer's arms from the body in
    # some crops); the other cameras must be well within the aim.
    assert (np.nanmedian(errors, axis=(1, 2)) < 25.0).sum() >= 3


@pytest.mark.parametrize("model", MODELS, ids=["paf", "blazepose"])
def test_triangulating_our_keypoints_lands_near_the_shipped(model: str, estimates,  # type: ignore[no-untyped-def]
                                                             shipped) -> None:
    from fvvgraph.detector.triangulation.triangulate import triangulate_points

    views, cameras = shipped
    order = cameras.ordered(list(views.camera_names))
    i_ours, i_ref = [i for i, _ in COMMON], [k for _, k in COMMON]
    ref = triangulate_points(views.points[:, :FRAMES, i_ref], views.confidence[:, :FRAMES, i_ref],
                             order).positions
    cams = estimates[model]
    pts = np.stack([c.points for c in cams])[:, :, i_ours]
    conf = np.stack([c.confidence for c in cams])[:, :, i_ours]
    ours = triangulate_points(pts, conf, order, cutoff=0.3).positions
    dist = np.linalg.norm(ours - ref, axis=-1)
    assert np.isfinite(dist).sum() >= 0.5 * np.isfinite(ref[..., 0]).sum()
    assert np.nanmedian(dist) < 0.06  # metres


@pytest.mark.parametrize("model", MODELS, ids=["paf", "blazepose"])
def test_a_frame_with_no_person_yields_no_person(model: str, estimators, first_frames) -> None:  # type: ignore[no-untyped-def]
    est: PoseEstimator = estimators[model]
    empty = np.zeros_like(first_frames[0])
    noise = np.random.default_rng(5).integers(0, 256, first_frames[0].shape, dtype=np.uint8)
    tracks = [Track(), Track(), Track()]
    found = est.estimate_frame([empty, noise, first_frames[0]], tracks)
    assert found[0] is None and found[1] is None
    assert found[2] is not None and not tracks[0].active and tracks[2].active
    # The performer leaves: a tracked camera loses the track instead of crashing.
    assert est.estimate_frame([empty], [tracks[2]]) == [None]
    assert not tracks[2].active


def test_blazepose_sees_the_feet(estimates, shipped) -> None:  # type: ignore[no-untyped-def]
    feet = [k for k, (i, _) in enumerate(COMMON) if "Toe" in BODY_25.joints[i]
            or "Heel" in BODY_25.joints[i]]
    errors = _pixel_errors(estimates["pose_landmark_full"], shipped[0])[:, :, feet]
    assert np.isfinite(errors).mean() > 0.9  # heels, big and little toes in every view
    # a foot is about 60 px long here: its points land on the right foot
    assert np.nanmedian(errors) < 30.0
    assert np.isnan(_pixel_errors(estimates["tfpose_mobilenet_thin"], shipped[0])[:, :, feet]).all()


@pytest.mark.parametrize("model", MODELS, ids=["paf", "blazepose"])
def test_performer_comes_back_after_empty_frames(model: str, tmp_path: Path, estimators,  # type: ignore[no-untyped-def]
                                                 first_frames, write_png) -> None:
    """A lost track (an empty frame) is found again from the whole image (BlazePose: by the
    bootstrap model, then cropped around)."""
    folder = tmp_path / "cam01"
    folder.mkdir()
    frames = [first_frames[0], np.zeros_like(first_frames[0]), first_frames[0]]
    for n, image in enumerate(frames):
        write_png(folder / f"frame_{n:04d}.png", image)
    (cam,) = estimate_keypoints([folder], estimator=estimators[model])
    present = cam.confidence.max(axis=1) > 0
    assert present.tolist() == [True, False, True]
    assert np.isnan(cam.points[1]).all()
    np.testing.assert_allclose(cam.points[2], cam.points[0], atol=1e-6, equal_nan=True)


def test_whole_image_bootstrap_of_the_top_down_model(videos: list[Path], shipped) -> None:  # type: ignore[no-untyped-def]
    est = PoseEstimator("pose_landmark_lite", bootstrap="whole-image")
    assert est.finder is None
    (cam,) = estimate_keypoints([open_source(videos[0])], estimator=est, max_frames=2)
    ref = shipped[0].points[0, :2][:, [k for _, k in COMMON]]
    errors = np.linalg.norm(cam.points[:, [i for i, _ in COMMON]] - ref, axis=-1)
    assert np.nanmedian(errors) < 25.0


def test_bad_options_are_named() -> None:
    with pytest.raises(InputError, match=r"unknown bootstrap 'detector'; expected one of"):
        PoseEstimator(bootstrap="detector")
    with pytest.raises(InputError, match=r"unknown bundled model 'openpose'"):
        from fvvgraph.detector.pose2d import bundled_model

        bundled_model("openpose")
    with pytest.raises(InputError, match="max_frames must be at least 1"):
        estimate_keypoints([Path(__file__)], max_frames=0)


def test_lanes_and_threads_do_not_change_the_keypoints(estimates, videos: list[Path]) -> None:  # type: ignore[no-untyped-def]
    """Two lanes of single-threaded calls give the bytes one lane of two-threaded calls gives."""
    one_lane = PoseEstimator("tfpose_mobilenet_thin", threads=2, lanes=1)
    for cams in (estimate_keypoints(videos, estimator=one_lane, max_frames=FRAMES),
                 estimate_keypoints(videos, model="tfpose_mobilenet_thin", max_frames=FRAMES,
                                    threads=1, lanes=4)):
        for ours, ref in zip(cams, estimates["tfpose_mobilenet_thin"], strict=True):
            assert ours.name == ref.name
            assert np.array_equal(ours.points, ref.points, equal_nan=True)
            assert np.array_equal(ours.confidence, ref.confidence)


def test_a_failing_lane_stops_the_run_with_its_error(tmp_path: Path, estimators, first_frames,  # type: ignore[no-untyped-def]
                                                     write_png) -> None:
    from fvvgraph.detector.pose2d import discover_sources, iter_keypoints

    good = tmp_path / "cam01"
    good.mkdir()
    for n in range(2):
        write_png(good / f"frame_{n:04d}.png", first_frames[0])
    broken = tmp_path / "cam02"
    broken.mkdir()
    (broken / "frame_0000.png").write_bytes(b"not a png")
    est = estimators["tfpose_mobilenet_thin"]
    with pytest.raises(InputError, match="cam02"):
        list(iter_keypoints(discover_sources([good, broken]), est, lanes=2))
    # a caller that stops reading early leaves no lane running
    import threading

    other = tmp_path / "cam03"
    other.mkdir()
    for n in range(2):
        write_png(other / f"frame_{n:04d}.png", first_frames[1])
    stream = iter_keypoints(discover_sources([good, other]), est, group=1, lanes=2)
    next(stream)
    stream.close()
    assert not [t for t in threading.enumerate() if t.name.startswith("pose2d-lane")]


def test_lanes_must_be_positive() -> None:
    with pytest.raises(InputError, match="lanes must be at least 1, got 0"):
        PoseEstimator(lanes=0)
