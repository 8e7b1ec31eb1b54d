"""The simulated OpenPose: noise, confidences, failures, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from fvvgraph.errors import InputError
from fvvgraph.skeleton import BODY_25
from fvvgraph.studio.detections import DetectionNoise, reference_height_px, simulate_detections
from fvvgraph.studio.rig import cylinder_rig

_QUIET = {"sigma_px": 0.0, "dropout": 0.0, "swap": 0.0, "outlier": 0.0, "occluded_detect": 0.0}


def _performer(frames: int = 4) -> np.ndarray:
    """A BODY_25-sized cloud of points around a standing body, metres."""
    rng = np.random.default_rng(1)
    base = np.column_stack(
        [rng.uniform(-0.25, 0.25, 25), rng.uniform(0.05, 1.7, 25), rng.uniform(-0.1, 0.1, 25)]
    )
    return np.repeat(base[None], frames, axis=0)


@pytest.fixture
def rig():
    return cylinder_rig(6)


def test_without_noise_points_are_the_projections(rig):
    lms = _performer()
    vis = np.ones((6, 4, 25), dtype=bool)
    kp = simulate_detections(lms, rig, vis, DetectionNoise(**_QUIET), rng=0)
    for c, cam in enumerate(rig.values()):
        assert_allclose(kp.points[c], cam.project(lms), atol=1e-9)
    assert (kp.confidence >= 0.3).all() and (kp.confidence <= 0.98).all()


def test_hidden_joints_are_dropped_or_guessed_with_low_confidence(rig):
    lms = _performer()
    vis = np.ones((6, 4, 25), dtype=bool)
    vis[:, :, :5] = False
    kp = simulate_detections(lms, rig, vis, DetectionNoise(**_QUIET), rng=0)
    assert np.isnan(kp.points[:, :, :5]).all() and (kp.confidence[:, :, :5] == 0).all()
    guessed = simulate_detections(
        lms, rig, vis, DetectionNoise(**{**_QUIET, "occluded_detect": 1.0}), rng=0
    )
    assert (guessed.confidence[:, :, :5] <= 0.6).all() and (guessed.confidence[:, :, :5] > 0).all()


def test_same_seed_same_detections(rig):
    lms, vis = _performer(), np.ones((6, 4, 25), dtype=bool)
    a = simulate_detections(lms, rig, vis, rng=7)
    b = simulate_detections(lms, rig, vis, rng=7)
    c = simulate_detections(lms, rig, vis, rng=8)
    assert_array_equal(a.points, b.points)
    assert_array_equal(a.confidence, b.confidence)
    assert not np.array_equal(np.nan_to_num(a.points), np.nan_to_num(c.points))


def test_noise_grows_as_the_performer_gets_smaller():
    cam = cylinder_rig(2, heights=(1.0,), target=(0.0, 1.0, 0.0))
    first = next(iter(cam.values()))
    toward = first.center * np.array([1.0, 0.0, 1.0]) / np.linalg.norm(first.center[[0, 2]])
    near = _performer(400) + 1.5 * toward
    far = _performer(400) - 1.5 * toward
    vis = np.ones((2, 400, 25), dtype=bool)
    noise = DetectionNoise(**{**_QUIET, "sigma_px": 5.0})
    errs = []
    for lms in (near, far):
        kp = simulate_detections(lms, [first], vis[:1], noise, rng=3)
        errs.append(np.nanstd(kp.points[0] - first.project(lms)))
    distance = [np.linalg.norm(first.center - lms.mean((0, 1))) for lms in (near, far)]
    # sigma = k * reference / apparent, and apparent height is ~ 1 / depth
    assert errs[1] / errs[0] == pytest.approx(distance[1] / distance[0], rel=0.15)
    ref = reference_height_px([first])
    assert ref == pytest.approx(
        first.K[1, 1] * 1.72 / np.linalg.norm(first.center - [0, 0.9, 0]), rel=0.02
    )


def test_swaps_mirror_left_and_right(rig):
    lms, vis = _performer(2), np.ones((6, 2, 25), dtype=bool)
    plain = simulate_detections(lms, rig, vis, DetectionNoise(**_QUIET), rng=0)
    swapped = simulate_detections(lms, rig, vis, DetectionNoise(**{**_QUIET, "swap": 1.0}), rng=0)
    mirror = list(BODY_25.mirror)
    assert_allclose(swapped.points, plain.points[:, :, mirror])


def test_dropouts_and_outliers_at_their_rates(rig):
    lms, vis = _performer(200), np.ones((6, 200, 25), dtype=bool)
    dropped = simulate_detections(
        lms, rig, vis, DetectionNoise(**{**_QUIET, "dropout": 0.3}), rng=0
    )
    assert np.mean(dropped.confidence == 0) == pytest.approx(0.3, abs=0.02)
    wild = simulate_detections(lms, rig, vis, DetectionNoise(**{**_QUIET, "outlier": 0.2}), rng=0)
    moved = (
        np.linalg.norm(
            wild.points
            - simulate_detections(lms, rig, vis, DetectionNoise(**_QUIET), rng=0).points,
            axis=-1,
        )
        > 1e-6
    )
    assert np.mean(moved) == pytest.approx(0.2, abs=0.02)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"sigma_px": -1.0},
        {"dropout": 1.5},
        {"swap": -0.1},
        {"occluded_sigma_factor": 0.5},
        {"outlier_confidence": (0.9, 0.1)},
    ],
    ids=["sigma", "dropout", "swap", "factor", "confidence-range"],
)
def test_bad_noise_parameters_raise(kwargs):
    with pytest.raises(InputError, match="detection noise"):
        DetectionNoise(**kwargs)


def test_shapes_are_checked(rig):
    with pytest.raises(InputError, match="'visible'"):
        simulate_detections(_performer(), rig, np.ones((5, 4, 25), dtype=bool))
