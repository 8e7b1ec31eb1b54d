"""Robust triangulation: outliers, swaps, the noise-aware gate, degenerate geometry, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from fvvgraph.cameras import Camera, CameraSet
from fvvgraph.detector.triangulation.robust.gate import GATE_SIGMAS, noise_gate
from fvvgraph.detector.triangulation.robust.solve import (
    REASONS,
    RobustTriangulation,
    triangulate_robust,
)
from fvvgraph.detector.triangulation.triangulate import triangulate_keypoints, triangulate_points
from fvvgraph.errors import InputError
from fvvgraph.io.keypoints import MultiViewKeypoints
from fvvgraph.skeleton import BODY_25
from tests.detector.triangulation._rigs import look_at_camera, observe, performer, ring_rig


@pytest.fixture(scope="module")
def rig50() -> list[Camera]:
    return ring_rig(50, rng=3)


@pytest.fixture(scope="module")
def truth() -> np.ndarray:
    return performer(48, rng=4)


def _errors(positions: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.linalg.norm(positions - truth, axis=-1)


def test_noise_free_observations_are_reproduced_exactly(rig50, truth):
    det = observe(rig50, truth, noise_px=0.0, rng=1)
    tri = triangulate_robust(det.points, det.confidence, rig50, layout=BODY_25)
    assert isinstance(tri, RobustTriangulation)
    assert_allclose(tri.positions, truth, atol=1e-7)
    assert_array_equal(tri.n_cameras, 50)
    assert np.nanmax(tri.reprojection_px) < 1e-4
    assert tri.failures() == {name: 0 for name in REASONS[1:]}


@pytest.mark.parametrize("rate", [0.0, 0.1, 0.2, 0.3], ids=lambda r: f"outliers{int(r * 100)}")
def test_robust_median_stays_below_1cm_while_paper_grows(rig50, truth, rate):
    det = observe(rig50, truth, noise_px=2.0, outlier_rate=rate, swap_rate=0.05, rng=7)
    robust = triangulate_robust(det.points, det.confidence, rig50, layout=BODY_25)
    paper = triangulate_points(det.points, det.confidence, rig50)
    err_r, err_p = _errors(robust.positions, truth), _errors(paper.positions, truth)
    assert np.isfinite(err_r).all()
    assert np.median(err_r) <= 0.01
    assert np.percentile(err_r, 99.9) <= 0.02  # no joint lands on the wrong limb
    # 5% swaps alone already pull the paper's joints by centimetres; outliers by decimetres.
    assert np.nanmedian(err_p) > 3 * np.median(err_r)
    if rate >= 0.2:
        assert np.nanmedian(err_p) > 0.1


@pytest.mark.parametrize(
    ("outliers", "swaps", "ratio"),
    # Pure Gaussian noise with confidences that say nothing about it is least squares' home
    # ground: robust may lose a little there (its Cauchy loss and confidence weights), never much.
    [(0.0, 0.0, 1.1), (0.02, 0.01, 1.0)],
    ids=["gaussian", "detector-like"],
)
def test_robust_holds_up_at_high_noise(rig50, truth, outliers, swaps, ratio):
    # 60 px at 2048 px: the noise is larger than the fixed gate (41 px), which used to reject
    # most good observations (median error ~180 mm against the paper's ~49 mm).
    det = observe(rig50, truth, noise_px=60.0, outlier_rate=outliers, swap_rate=swaps, rng=7)
    robust = triangulate_robust(det.points, det.confidence, rig50, layout=BODY_25)
    paper = triangulate_points(det.points, det.confidence, rig50)
    err_r = np.median(_errors(robust.positions, truth))
    err_p = np.nanmedian(_errors(paper.positions, truth))
    assert err_r <= ratio * err_p, f"robust {1e3 * err_r:.1f} mm vs paper {1e3 * err_p:.1f} mm"
    assert robust.used.sum() > 0.9 * robust.observed.sum() * (1 - outliers - 2 * swaps)


def test_gate_follows_the_noise_between_floor_and_ceiling(rig50, truth):
    floor, ceiling = 0.02 * 2048, 0.2 * 2048
    low = observe(rig50, truth, noise_px=2.0, outlier_rate=0.2, swap_rate=0.05, rng=7)
    adaptive = triangulate_robust(low.points, low.confidence, rig50, layout=BODY_25)
    fixed = triangulate_robust(low.points, low.confidence, rig50, layout=BODY_25, gate_px=floor)
    # Low noise: the floor holds, and the result is exactly the fixed gate's.
    assert_allclose(adaptive.gate_px, floor)
    assert_array_equal(adaptive.positions, fixed.positions)
    assert_array_equal(adaptive.used, fixed.used)
    assert_allclose(np.median(adaptive.noise_px), 2.0, rtol=0.3)
    high = observe(rig50, truth, noise_px=60.0, rng=7)
    tri = triangulate_robust(high.points, high.confidence, rig50, layout=BODY_25)
    # The estimate runs a little high (the first point's own error is in it), never low.
    assert 1.0 <= np.median(tri.noise_px) / 60.0 < 1.3
    assert_allclose(tri.gate_px, GATE_SIGMAS * np.median(tri.noise_px), rtol=0.1)
    extreme = observe(rig50, truth, noise_px=300.0, rng=7)
    assert_allclose(triangulate_robust(extreme.points, extreme.confidence, rig50).gate_px, ceiling)


def test_noise_estimate_ignores_a_majority_of_outliers(rig50, truth):
    # 60% outliers: a median of the errors would read them as noise and open the gate wide.
    det = observe(rig50, truth, noise_px=2.0, outlier_rate=0.6, swap_rate=0.05, rng=7)
    tri = triangulate_robust(det.points, det.confidence, rig50, layout=BODY_25)
    assert_allclose(tri.gate_px, 0.02 * 2048)
    assert np.median(tri.noise_px) < 8.0
    assert np.median(_errors(tri.positions, truth)) <= 0.01


def test_wrong_extrinsic_camera_is_rejected_at_moderate_noise(rig50, truth):
    # 10 px noise widens the gate to ~50 px; the camera turned by 0.05 rad is ~70 px off.
    det = observe(rig50, truth, noise_px=10.0, outlier_rate=0.1, rng=9)
    bad = rig50[17]
    turn = np.array([[np.cos(0.05), 0, np.sin(0.05)], [0, 1, 0], [-np.sin(0.05), 0, np.cos(0.05)]])
    cams = list(rig50)
    cams[17] = Camera(bad.name, bad.K, turn @ bad.R, turn @ bad.t, bad.dist, bad.size)
    tri = triangulate_robust(det.points, det.confidence, cams, layout=BODY_25)
    assert np.median(tri.gate_px) > 0.02 * 2048
    assert tri.noise_px[17] > 3 * np.median(tri.noise_px)  # its own errors give it away
    rejected = 1 - tri.used.sum(axis=(1, 2)) / tri.observed.sum(axis=(1, 2))
    assert rejected[17] > 0.8
    assert np.median(np.delete(rejected, 17)) < 0.2


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), factor=st.floats(0.1, 10.0),
       n_cameras=st.integers(1, 8), missing=st.floats(0.0, 1.0))
def test_noise_gate_stays_in_bounds_and_scales_with_the_errors(seed, factor, n_cameras, missing):
    gen = np.random.default_rng(seed)
    errors = gen.rayleigh(gen.uniform(0.5, 80.0), (n_cameras, 60))
    errors[gen.random(errors.shape) < missing] = np.nan
    image = gen.choice([1080.0, 1920.0, 2048.0], n_cameras)
    floor, ceiling = 0.02 * image, 0.2 * image
    gate, sigma, own = noise_gate(errors, floor, ceiling, image)
    assert (gate >= floor).all() and (gate <= ceiling).all()
    scaled, sigma_k, own_k = noise_gate(errors * factor, floor * factor, ceiling * factor, image)
    assert_allclose(scaled, gate * factor, rtol=1e-9)  # pixels are pixels: no hidden scale
    assert_allclose(sigma_k, sigma * factor, rtol=1e-9)
    assert_allclose(own_k, own * factor, rtol=1e-9)


def test_studio_noise_sweep_robust_at_least_as_good_as_paper(mocap_takes):
    """The evaluation's noise sweep in small: a real walk, skinned, in the 50-camera studio."""
    from fvvgraph.io.bvh import read_bvh
    from fvvgraph.studio.avatar import build_avatar
    from fvvgraph.studio.detections import DetectionNoise, simulate_detections
    from fvvgraph.studio.noise import PAPER_NOISE_PX
    from fvvgraph.studio.rig import cylinder_rig
    from fvvgraph.studio.skinning import landmark_positions, scale_positions, skin
    from fvvgraph.studio.visibility import visibility

    take = read_bvh(mocap_takes[0])
    avatar = build_avatar(take.layout, take.positions[0], resolution=10)
    pos = scale_positions(take.positions[2242:2266], avatar.scale)
    pos = pos - np.array([pos[:, 0, 0].mean(), 0.0, pos[:, 0, 2].mean()])
    cams = cylinder_rig(50)
    landmarks = landmark_positions(avatar, pos)
    seen = visibility(avatar, skin(avatar, pos), landmarks, cams)
    for factor in (1, 2, 4):  # 15.7, 31.4 and 62.8 px, as the evaluation's sweep
        noise = DetectionNoise(sigma_px=factor * PAPER_NOISE_PX)
        kp = simulate_detections(landmarks, cams, seen, noise, rng=factor)
        paper = triangulate_points(kp.points, kp.confidence, list(cams.values()))
        robust = triangulate_robust(kp.points, kp.confidence, cams)
        err_p = np.nanmedian(_errors(paper.positions, landmarks))
        err_r = np.nanmedian(_errors(robust.positions, landmarks))
        assert err_r <= err_p, f"x{factor}: robust {1e3 * err_r:.1f} vs paper {1e3 * err_p:.1f} mm"


def test_paper_error_grows_with_outlier_rate(rig50, truth):
    medians = []
    for rate in (0.0, 0.1, 0.2):
        det = observe(rig50, truth, noise_px=2.0, outlier_rate=rate, swap_rate=0.05, rng=7)
        medians.append(np.nanmedian(_errors(
            triangulate_points(det.points, det.confidence, rig50).positions, truth)))
    assert medians[0] < medians[1] < medians[2]


def test_swapped_observations_are_found_and_undone(rig50, truth):
    det = observe(rig50, truth, noise_px=2.0, outlier_rate=0.0, swap_rate=0.05, rng=11)
    tri = triangulate_robust(det.points, det.confidence, rig50, layout=BODY_25)
    found, actual = tri.swapped, det.swapped
    assert actual.sum() > 100
    assert (found & actual).sum() >= 0.95 * actual.sum()
    assert (found & ~actual).sum() <= 0.02 * found.sum()
    # The undone swaps take part again: almost every observation is used.
    assert tri.used.mean() > 0.98


def test_without_layout_no_swap_is_looked_for(rig50, truth):
    det = observe(rig50, truth, noise_px=2.0, swap_rate=0.05, rng=11)
    tri = triangulate_robust(det.points, det.confidence, rig50)
    assert not tri.swapped.any()
    assert np.median(_errors(tri.positions, truth)) < 0.01  # swaps are then merely outliers


def test_uncertainty_tracks_the_actual_error(rig50, truth):
    spreads = []
    for noise in (1.0, 4.0):
        det = observe(rig50[:12], truth, noise_px=noise, rng=5)
        tri = triangulate_robust(det.points, det.confidence, rig50[:12], layout=BODY_25)
        rms = np.sqrt(np.mean(_errors(tri.positions, truth) ** 2))
        predicted = np.median(tri.uncertainty_m)
        assert 0.5 * rms < predicted < 2.0 * rms
        spreads.append(predicted)
    assert_allclose(spreads[1] / spreads[0], 4.0, rtol=0.25)


def test_distortion_is_removed_before_casting_rays(truth):
    cams = ring_rig(16, rng=2, dist=(-0.25, 0.08, 0.001, -0.001, 0.0))
    det = observe(cams, truth, noise_px=1.0, rng=3)
    plain = triangulate_robust(det.points, det.confidence, cams, undistort=False)
    undistorted = triangulate_robust(det.points, det.confidence, cams)
    refined = triangulate_robust(det.points, det.confidence, cams, refine=True)
    e_plain = np.median(_errors(plain.positions, truth))
    e_und = np.median(_errors(undistorted.positions, truth))
    e_ref = np.median(_errors(refined.positions, truth))
    assert e_und < 0.005 < e_plain
    assert e_ref <= e_und * 1.05
    assert np.nanmean(refined.reprojection_px) <= np.nanmean(undistorted.reprojection_px) + 1e-6


def test_wrong_extrinsic_camera_is_rejected(rig50, truth):
    det = observe(rig50, truth, noise_px=2.0, outlier_rate=0.2, rng=9)
    bad = rig50[17]
    turn = np.array([[np.cos(0.05), 0, np.sin(0.05)], [0, 1, 0], [-np.sin(0.05), 0, np.cos(0.05)]])
    cams = list(rig50)
    cams[17] = Camera(bad.name, bad.K, turn @ bad.R, turn @ bad.t, bad.dist, bad.size)
    tri = triangulate_robust(det.points, det.confidence, cams, layout=BODY_25)
    rejected = 1 - tri.used.sum(axis=(1, 2)) / tri.observed.sum(axis=(1, 2))
    assert rejected[17] > 0.95
    assert np.median(np.delete(rejected, 17)) < 0.3
    assert np.median(_errors(tri.positions, truth)) < 0.01


def _two_cameras_on_a_line() -> list[Camera]:
    target = np.array([0.0, 1.0, 0.0])
    up = np.array([0.0, 1.0, 0.0])
    return [look_at_camera(f"c{k}", np.array([0.0, 1.0, -d]), target, up, focal=1000.0,
                           size=(1000, 1000)) for k, d in enumerate((3.0, 5.0))]


def test_degenerate_geometry_gives_nan_and_counts_why():
    cams = _two_cameras_on_a_line() + ring_rig(3, rng=1)
    point = np.array([[[0.0, 1.0, 0.0], [0.3, 1.2, 0.1], [0.1, 0.9, -0.1], [0.0, 1.1, 0.2]]])
    det = observe(cams, point, noise_px=0.0, rng=0, layout=_LAYOUT4)
    conf = np.zeros_like(det.confidence)
    conf[:2, 0, 0] = 1.0  # joint 0: two collinear rays only
    conf[2, 0, 1] = 1.0  # joint 1: a single camera
    conf[2:, 0, 3] = 1.0  # joint 3: three good cameras
    tri = triangulate_robust(det.points, conf, cams)
    assert np.isnan(tri.positions[0, :3]).all()
    assert_allclose(tri.positions[0, 3], point[0, 3], atol=1e-7)
    assert [REASONS[r] for r in tri.reasons[0]] == ["no_parallax", "one_view", "no_views", "ok"]
    assert tri.failures() == {"no_views": 1, "one_view": 1, "no_parallax": 1, "no_consensus": 0}
    assert np.isnan(tri.uncertainty_m[0, :3]).all() and np.isnan(tri.reprojection_px[0, :3]).all()


_LAYOUT4 = BODY_25.subset(["Nose", "Neck", "MidHip", "RHip"], name="four")


def test_single_camera_rig_gives_nan_without_warnings(truth):
    cams = ring_rig(1)
    det = observe(cams, truth[:5], rng=0)
    tri = triangulate_robust(det.points, det.confidence, cams, layout=BODY_25)
    assert np.isnan(tri.positions).all()
    assert tri.failures()["one_view"] == 5 * 25


def test_all_confidences_zero_give_nan(rig50, truth):
    det = observe(rig50[:6], truth[:3], rng=0)
    tri = triangulate_robust(det.points, np.zeros_like(det.confidence), rig50[:6])
    assert np.isnan(tri.positions).all()
    assert tri.failures()["no_views"] == 3 * 25
    assert not tri.used.any()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"cutoff": 1.5}, "'cutoff' must be in [0, 1]"),
     ({"seeds": 1}, "'seeds' must be an integer >= 2"),
     ({"iterations": 0}, "'iterations' must be an integer >= 1"),
     ({"gate_px": -3.0}, "'gate_px' must be a positive number"),
     ({"min_parallax_deg": 0.0}, "'min_parallax_deg' must be a positive number"),
     ({"workers": 0}, "'workers' must be >= 1")],
    ids=["cutoff", "seeds", "iterations", "gate", "parallax", "workers"],
)
def test_bad_options_raise_input_error(rig50, truth, kwargs, message):
    det = observe(rig50[:4], truth[:2], rng=0)
    with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]")):
        triangulate_robust(det.points, det.confidence, rig50[:4], **kwargs)


def test_bad_shapes_raise_input_error(rig50, truth):
    det = observe(rig50[:4], truth[:2], rng=0)
    with pytest.raises(InputError, match="4 views of points but 3 cameras"):
        triangulate_robust(det.points, det.confidence, rig50[:3])
    with pytest.raises(InputError, match="'confidence' must be"):
        triangulate_robust(det.points, det.confidence[:, :1], rig50[:4])
    with pytest.raises(InputError, match="layout 'COCO_17' has 17 joints"):
        from fvvgraph.skeleton import COCO_17

        triangulate_robust(det.points, det.confidence, rig50[:4], layout=COCO_17)


def test_result_does_not_depend_on_workers_or_blocks(rig50, truth):
    det = observe(rig50, truth, outlier_rate=0.2, swap_rate=0.05, rng=2)
    one = triangulate_robust(det.points, det.confidence, rig50, layout=BODY_25, workers=1)
    two = triangulate_robust(det.points, det.confidence, rig50, layout=BODY_25, workers=2)
    assert_array_equal(one.positions, two.positions)
    assert_array_equal(one.used, two.used)
    steps: list[int] = []
    triangulate_robust(det.points, det.confidence, rig50, layout=BODY_25, progress=steps.append)
    assert sum(steps) == truth.shape[0] and len(steps) > 1


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_camera_order_does_not_matter(seed):
    gen = np.random.default_rng(seed)
    cams = ring_rig(12, rng=seed)
    pos = performer(3, rng=seed)
    det = observe(cams, pos, outlier_rate=0.2, swap_rate=0.05, rng=seed)
    order = gen.permutation(12)
    a = triangulate_robust(det.points, det.confidence, cams, layout=BODY_25)
    b = triangulate_robust(det.points[order], det.confidence[order], [cams[i] for i in order],
                           layout=BODY_25)
    assert_allclose(a.positions, b.positions, atol=1e-6)
    assert_array_equal(a.used[order], b.used)


def test_triangulate_keypoints_robust_returns_the_robust_result(rig50, truth):
    det = observe(rig50[:10], truth[:6], outlier_rate=0.1, rng=1)
    keypoints = MultiViewKeypoints(tuple(c.name for c in rig50[:10]), det.points, det.confidence,
                                   BODY_25, take="t", fps=25.0)
    clip, tri = triangulate_keypoints(keypoints, CameraSet(rig50[:10]), method="robust",
                                      layout=BODY_25)
    assert isinstance(tri, RobustTriangulation)
    assert clip.fps == 25.0
    assert np.median(_errors(clip.positions, truth[:6])) < 0.01
