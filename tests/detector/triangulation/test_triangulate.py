"""The paper's triangulation: exact on noiseless rays, NaN (never a warning) when degenerate."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from fvvgraph.cameras import Camera, CameraSet
from fvvgraph.detector.triangulation.triangulate import (
    Triangulation,
    triangulate_keypoints,
    triangulate_points,
)
from fvvgraph.errors import InputError
from fvvgraph.io.keypoints import MultiViewKeypoints
from fvvgraph.skeleton import SkeletonLayout


def _camera(name: str, centre: np.ndarray, rng: np.random.Generator,
            dist: tuple[float, ...] = (0, 0, 0, 0, 0)) -> Camera:
    """A camera at ``centre`` looking near the origin, with random intrinsics and roll."""
    forward = -centre + rng.normal(size=3) * 0.2
    forward /= np.linalg.norm(forward)
    helper = rng.normal(size=3)
    right = np.cross(helper, forward)
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    R = np.stack([right, down, forward])
    f = rng.uniform(800, 2500)
    K = np.array([[f, 0, rng.uniform(900, 1100)], [0, f * rng.uniform(0.98, 1.02),
                                                    rng.uniform(900, 1100)], [0, 0, 1]])
    return Camera(name, K, R, -R @ centre, np.asarray(dist, dtype=float), (2048, 2048))


def _rig(n: int, rng: np.random.Generator, **kwargs: tuple[float, ...]) -> list[Camera]:
    dirs = rng.normal(size=(n, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    return [_camera(f"cam{k + 1:02d}", d * rng.uniform(3, 6), rng, **kwargs)
            for k, d in enumerate(dirs)]


def _observe(cams: list[Camera], points: np.ndarray, *, distort: bool = False) -> np.ndarray:
    return np.stack([c.project(points, distort=distort) for c in cams])


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_cameras=st.integers(2, 12),
       frames=st.integers(1, 5), joints=st.integers(1, 6))
def test_noiseless_rays_triangulate_exactly(seed: int, n_cameras: int, frames: int,
                                            joints: int) -> None:
    rng = np.random.default_rng(seed)
    cams = _rig(n_cameras, rng)
    truth = rng.uniform(-1, 1, size=(frames, joints, 3))
    pts = _observe(cams, truth)
    tri = triangulate_points(pts, np.ones(pts.shape[:3]), cams)
    assert_allclose(tri.positions, truth, atol=1e-9)
    assert (tri.n_cameras == n_cameras).all()
    assert tri.used.all()
    assert_allclose(tri.reprojection_px, 0.0, atol=1e-6)


def _reference(pts: np.ndarray, conf: np.ndarray, cams: list[Camera], cutoff: float,
               undistort: bool) -> np.ndarray:
    """The paper's normal equations written plainly: per camera ``I - d d^T``, one solve each."""
    used = (conf >= cutoff) & np.isfinite(pts).all(axis=-1)
    normal = np.zeros((*pts.shape[1:3], 3, 3))
    rhs = np.zeros((*pts.shape[1:3], 3))
    for c, cam in enumerate(cams):
        origin, d = cam.rays(np.where(used[c][..., None], pts[c], 0.0), undistort=undistort)
        proj = np.eye(3) - d[..., :, None] * d[..., None, :]
        normal += np.where(used[c][..., None, None], proj, 0.0)
        rhs += np.where(used[c][..., None], proj @ origin, 0.0)
    out = np.full(rhs.shape, np.nan)
    ok = (used.sum(axis=0) >= 2) & (np.linalg.eigvalsh(normal)[..., 0]
                                    > 1e-10 * np.trace(normal, axis1=-2, axis2=-1))
    out[ok] = np.linalg.solve(normal[ok], rhs[ok][..., None])[..., 0]
    return out


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_cameras=st.integers(2, 16), frames=st.integers(1, 90),
       cutoff=st.floats(0.0, 0.9), undistort=st.booleans())
def test_matches_the_plain_normal_equations(seed: int, n_cameras: int, frames: int,
                                            cutoff: float, undistort: bool) -> None:
    rng = np.random.default_rng(seed)
    cams = _rig(n_cameras, rng, dist=(-0.04, 0.01, 0.001, -0.001, 0.0))
    truth = rng.uniform(-1, 1, size=(frames, 7, 3))
    pts = _observe(cams, truth, distort=True) + rng.normal(0, 20, (n_cameras, frames, 7, 2))
    wild = rng.random(pts.shape[:3]) < 0.2
    pts[wild] = rng.uniform(0, 2048, (int(wild.sum()), 2))  # wild detections: long lever arms
    pts[rng.random(pts.shape[:3]) < 0.05] = np.nan
    conf = rng.uniform(0, 1, pts.shape[:3])
    tri = triangulate_points(pts, conf, cams, cutoff=cutoff, undistort=undistort)
    ref = _reference(pts, conf, cams, cutoff, undistort)
    assert_array_equal(np.isnan(tri.positions), np.isnan(ref))
    assert_allclose(tri.positions, ref, atol=1e-9, rtol=1e-9)  # far points: ill-conditioned


def test_threads_and_blocks_do_not_change_the_result(rng: np.random.Generator) -> None:
    cams = _rig(9, rng)
    truth = rng.uniform(-1, 1, size=(300, 25, 3))
    pts = _observe(cams, truth) + rng.normal(0, 3, (9, 300, 25, 2))
    conf = rng.uniform(0.3, 1, pts.shape[:3])
    steps: list[int] = []
    one = triangulate_points(pts, conf, cams, workers=1)
    two = triangulate_points(pts, conf, cams, workers=2, progress=steps.append)
    for name in ("positions", "reprojection_px", "n_cameras", "used"):
        assert_array_equal(getattr(one, name), getattr(two, name))
    assert sum(steps) == 300 and len(steps) > 1
    with pytest.raises(InputError, match="'workers' must be >= 1"):
        triangulate_points(pts, conf, cams, workers=0)


def test_undistorts_when_asked(rng: np.random.Generator) -> None:
    cams = _rig(6, rng, dist=(-0.05, 0.01, 0.001, -0.001, 0.0))
    truth = rng.uniform(-0.8, 0.8, size=(4, 5, 3))
    pts = _observe(cams, truth, distort=True)
    raw = triangulate_points(pts, np.ones(pts.shape[:3]), cams)
    fixed = triangulate_points(pts, np.ones(pts.shape[:3]), cams, undistort=True)
    assert_allclose(fixed.positions, truth, atol=1e-6)
    assert np.abs(raw.positions - truth).max() > 1e-3  # the distortion matters here
    assert np.nanmax(fixed.reprojection_px) < 1e-3


def test_low_confidence_views_are_ignored(rng: np.random.Generator) -> None:
    cams = _rig(4, rng)
    truth = rng.uniform(-1, 1, size=(3, 4, 3))
    pts = _observe(cams, truth)
    conf = np.ones(pts.shape[:3])
    pts[0, 1, 2] += 300.0  # a wrong detection the detector was unsure of
    conf[0, 1, 2] = 0.49
    tri = triangulate_points(pts, conf, cams, cutoff=0.5)
    assert_allclose(tri.positions, truth, atol=1e-9)
    assert tri.n_cameras[1, 2] == 3 and not tri.used[0, 1, 2]
    kept = triangulate_points(pts, conf, cams, cutoff=0.4)
    assert np.linalg.norm(kept.positions[1, 2] - truth[1, 2]) > 1e-3
    assert kept.reprojection_px[1, 2] > 10


def test_degenerate_inputs_are_nan_without_warnings(rng: np.random.Generator) -> None:
    # pytest turns warnings into errors, so a numpy warning would fail this test.
    cams = _rig(3, rng)
    twin = Camera("twin", cams[0].K, cams[0].R, cams[0].t)  # same centre: parallel rays
    rig = [*cams, twin]
    truth = rng.uniform(-1, 1, size=(1, 4, 3))
    pts = _observe(rig, truth)
    conf = np.ones(pts.shape[:3])
    conf[1:3, 0, 0] = 0.0  # joint 0: cam 0 and its twin only -> parallel rays
    conf[1:, 0, 1] = 0.0  # joint 1: one camera
    conf[:, 0, 2] = 0.0  # joint 2: nobody
    pts[:, 0, 3] = np.nan  # joint 3: NaN pixels everywhere
    tri = triangulate_points(pts, conf, rig)
    assert np.isnan(tri.positions[0, :4]).all()
    assert np.isnan(tri.reprojection_px[0]).all()
    assert list(tri.n_cameras[0]) == [2, 1, 0, 0]
    assert tri.failures() == {"too_few_cameras": 3, "degenerate_rays": 1}


@pytest.mark.parametrize(
    ("shape_pts", "shape_conf", "n_cams", "message"),
    [
        ((2, 3, 4, 3), (2, 3, 4), 2, r"\(C, F, J, 2\)"),
        ((2, 3, 4, 2), (2, 3), 2, "'confidence' must be"),
        ((2, 3, 4, 2), (2, 3, 4), 3, "2 views of points but 3 cameras"),
    ],
    ids=["points-shape", "confidence-shape", "camera-count"],
)
def test_bad_shapes_raise(shape_pts: tuple, shape_conf: tuple, n_cams: int, message: str,
                          rng: np.random.Generator) -> None:
    with pytest.raises(InputError, match=message):
        triangulate_points(np.zeros(shape_pts), np.ones(shape_conf), _rig(n_cams, rng))


def test_bad_cutoff_raises(rng: np.random.Generator) -> None:
    with pytest.raises(InputError, match="'cutoff' must be in \\[0, 1\\]"):
        triangulate_points(np.zeros((2, 1, 1, 2)), np.ones((2, 1, 1)), _rig(2, rng), cutoff=2)


def _keypoints(rng: np.random.Generator, cams: list[Camera]) -> tuple[MultiViewKeypoints,
                                                                       np.ndarray]:
    layout = SkeletonLayout("test", ("a", "b", "c"), (-1, 0, 1))
    truth = rng.uniform(-1, 1, size=(5, 3, 3))
    pts = _observe(cams, truth)
    order = [2, 0, 3, 1]  # keypoint folders in another order than the calibration
    kp = MultiViewKeypoints(tuple(f"cam_{k + 1}" for k in order), pts[order],
                            np.full((4, 5, 3), 0.9), layout, take="walk_01", fps=60.0)
    return kp, truth


def test_triangulate_keypoints_matches_cameras_by_name(rng: np.random.Generator) -> None:
    cams = _rig(4, rng)
    rig = CameraSet(cams)
    kp, truth = _keypoints(rng, cams)
    clip, tri = triangulate_keypoints(kp, rig)
    assert isinstance(tri, Triangulation)
    assert clip.name == "walk_01" and clip.fps == 60.0
    assert_allclose(clip.positions, truth, atol=1e-9)
    assert_allclose(clip.confidence, 0.9)
    assert set(clip.extras) == {"n_cameras", "reprojection_px"}
    assert (clip.extras["n_cameras"] == 4).all()
    renamed, _ = triangulate_keypoints(kp, rig, fps=30.0, name="other", cutoff=0.95)
    assert renamed.name == "other" and renamed.fps == 30.0
    assert np.isnan(renamed.positions).all()  # 0.9 < cutoff: nothing used
    assert (renamed.confidence == 0).all()


def test_unknown_method_lists_methods(rng: np.random.Generator) -> None:
    cams = _rig(4, rng)
    kp, _ = _keypoints(rng, cams)
    with pytest.raises(InputError, match=r"expected one of \['paper', 'robust'\], got 'dlt'"):
        triangulate_keypoints(kp, CameraSet(cams), method="dlt")


def test_camera_missing_from_calibration_raises(rng: np.random.Generator) -> None:
    cams = _rig(4, rng)
    kp, _ = _keypoints(rng, cams)
    with pytest.raises(InputError, match="no camera 'cam_1'"):
        triangulate_keypoints(kp, CameraSet(cams[1:]))


def test_real_pose2sim_trial_agrees_with_its_reference(pose2sim_demo: Path) -> None:
    """Pose2Sim's balancing trial: our rays land within centimetres of Pose2Sim's own TRC."""
    from fvvgraph.io.capture import open_capture

    capture = open_capture(pose2sim_demo)
    keypoints = capture.read_take(capture.take_names[0], "BODY_25B")
    clip, tri = triangulate_keypoints(keypoints, capture.cameras)
    assert tri.valid.mean() > 0.8
    assert 3.0 < np.nanmean(tri.reprojection_px) < 20.0  # DATA.md: a plain DLT gets ~14 px
    lines = (pose2sim_demo / "opensim" / "Balancing_for_IK.trc").read_text().splitlines()
    names = [n for n in lines[3].split("\t")[2:] if n]
    rows = [[float(v) for v in line.split("\t")[2:] if v] for line in lines[5:] if line.strip()]
    trc = np.array(rows).reshape(len(rows), len(names), 3)[..., [2, 0, 1]]  # TRC (X,Y,Z)=(y,z,x)
    frames = min(len(trc), clip.n_frames)
    errors = []
    for k, name in enumerate(names):
        if name in clip.layout.joints:
            ours = clip.positions[:frames, clip.layout.index(name)]
            errors.append(np.nanmedian(np.linalg.norm(ours - trc[:frames, k], axis=1)))
    assert len(errors) >= 15
    assert np.median(errors) < 0.04
    assert max(errors) < 0.08
