"""The studio's 2D error model: measured on real detections, and its simulation reproduces them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fvvgraph.errors import InputError
from fvvgraph.skeleton import BODY_25, BODY_25B
from fvvgraph.studio.error_model import (
    VIEWS,
    ErrorModel,
    bundled_error_model,
    fit_capture_error_model,
    fit_error_model,
    measure_errors,
    read_error_model,
    simulated_sample,
    view_of,
    write_error_model,
)
from fvvgraph.studio.error_model.measure import joint_view_stats


def _trial(pose2sim_demo: Path):  # type: ignore[no-untyped-def]
    from fvvgraph.detector.triangulation.paper import triangulate_points
    from fvvgraph.io.capture import open_capture

    capture = open_capture(pose2sim_demo)
    kp = capture.read_take(capture.take_names[0], layout="BODY_25B")
    cams = capture.cameras.ordered(kp.camera_names)
    reference = triangulate_points(kp.points, kp.confidence, cams, cutoff=0.5).positions
    return kp, cams, reference


def test_the_shipped_model_is_what_the_trial_gives(pose2sim_demo: Path) -> None:
    fitted = fit_capture_error_model(pose2sim_demo)
    shipped = bundled_error_model()
    assert fitted.to_dict() == shipped.to_dict()


def test_simulated_errors_reproduce_the_real_ones(pose2sim_demo: Path) -> None:
    """Simulated on the trial's own cameras and performer, then measured the same way (leave one
    camera out), the errors match the real ones: per view the median of their size within 10 %
    and the 90th percentile within 20 % (the model's Gaussian tails are heavier than the
    trial's: +9 % in front, +13 to +17 % behind, as measured), temporal and along-bone
    correlations within 0.05 and 0.1."""
    kp, cams, reference = _trial(pose2sim_demo)
    real = measure_errors(kp.points, kp.confidence, cams, BODY_25B)
    model = bundled_error_model()
    # four runs with seeds the fit never used, pooled: the simulation's own sampling noise is
    # then well inside the tolerances (100 frames of strongly correlated errors are few)
    simulated = simulated_sample(model, reference, cams, BODY_25B, seeds=range(100, 104),
                                 confidence=kp.confidence)

    # the joints the real detections measure (the trial's face joints are never confident)
    joints = [BODY_25B.joints.index(name) for name in model.spread]

    def sizes(sample, view):  # type: ignore[no-untyped-def]
        offsets = sample.camera_offsets()
        mag = np.linalg.norm(sample.relative - offsets[:, None, None], axis=-1)[:, :, joints]
        sel = np.broadcast_to(sample.view[..., None], mag.shape) == view
        x = mag[sel & np.isfinite(mag)]
        return np.percentile(x, [50, 90])

    measured = {v for _, v in joint_view_stats(real)}
    assert measured == {"front", "back"}  # the trial's cameras: two in front, two behind
    for k, view in enumerate(VIEWS):
        if view not in measured:
            continue
        median, p90 = sizes(simulated, k)
        real_median, real_p90 = sizes(real, k)
        assert median == pytest.approx(real_median, rel=0.10)
        assert p90 == pytest.approx(real_p90, rel=0.20)
    refit, fit_real = fit_error_model(simulated), fit_error_model(real)
    assert refit.rho_time == pytest.approx(fit_real.rho_time, abs=0.05)
    assert refit.rho_bone == pytest.approx(fit_real.rho_bone, abs=0.1)
    assert fit_real.rho_time > 0.5  # real errors persist over frames: independence is wrong


def test_the_model_round_trips_and_bad_files_are_named(tmp_path: Path) -> None:
    model = bundled_error_model()
    path = write_error_model(model, tmp_path / "m.json")
    assert read_error_model(path).to_dict() == model.to_dict()
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "fvvgraph.error_model", "version": 1, "bias": {}}')
    with pytest.raises(InputError, match=r"bad\.json"):
        read_error_model(bad)
    bad.write_text('{"format": "fvvgraph.graph", "version": 1}')
    with pytest.raises(InputError, match="'format'"):
        read_error_model(bad)


def test_sampled_errors_have_the_model_structure() -> None:
    """Errors drawn for a layout the model was not fitted on (BODY_25: Neck, MidHip) are
    correlated over time and along bones as the model says, and biased as its joints are."""
    model = ErrorModel(
        bias={"LWrist": dict.fromkeys(VIEWS, (0.01, 0.0))},
        spread={"LWrist": dict.fromkeys(VIEWS, (0.02, 0.02))},
        swap_rate={"front": 0.0, "side": 0.0, "back": 0.5},
        rho_bone=0.6, rho_time=0.8, rho_camera=0.0)
    C, F = 3, 4000
    view = np.zeros((C, F), dtype=np.int64)
    view[2] = 2
    errors, swaps = model.sample(view, np.full((C, F), 500.0), BODY_25, np.random.default_rng(0))
    assert errors.shape == (C, F, BODY_25.n_joints, 2)
    wrist = BODY_25.joints.index("LWrist")
    assert errors[:, :, wrist, 0].mean() == pytest.approx(5.0, abs=0.5)
    e = errors[0, :, wrist, 1]
    assert np.corrcoef(e[1:], e[:-1])[0, 1] == pytest.approx(0.8, abs=0.05)
    elbow = BODY_25.joints.index("LElbow")
    bone = np.corrcoef(errors[0, :, wrist, 1], errors[0, :, elbow, 1])[0, 1]
    assert bone == pytest.approx(0.6, abs=0.1)
    assert swaps[:2].mean() == 0.0 and swaps[2].mean() == pytest.approx(0.5, abs=0.05)
    assert list(view_of(np.array([10.0, 90.0, 170.0]))) == [0, 1, 2]


def test_swaps_last_as_long_as_measured_and_strike_their_own_pairs() -> None:
    """Per-pair rates: only the pair given a rate swaps, at that rate, in its view; with a
    persistence, a swap holds into the next frame that often, and the share of swapped frames
    stays the rate; a file round trip keeps both."""
    from fvvgraph.studio.error_model import left_right_pairs, pair_name

    names = BODY_25.joints
    ears = pair_name("REar", "LEar")
    model = ErrorModel(
        bias={"LWrist": dict.fromkeys(VIEWS, (0.0, 0.0))},
        spread={"LWrist": dict.fromkeys(VIEWS, (0.01, 0.01))},
        swap_rate=dict.fromkeys(VIEWS, 0.0), rho_bone=0.0, rho_time=0.0, rho_camera=0.0,
        swap_pairs={ears: {"front": 0.1, "side": 0.3, "back": 0.0}}, swap_persistence=0.9)
    C, F = 4, 20000
    view = np.zeros((C, F), dtype=np.int64)
    view[1] = 1
    _, swaps = model.sample(view, np.full((C, F), 500.0), BODY_25, np.random.default_rng(3))
    k = [pair_name(names[a], names[b]) for a, b in left_right_pairs(BODY_25)].index(ears)
    others = np.delete(swaps, k, axis=2)
    assert not others.any()
    ear = swaps[..., k]
    assert ear[0].mean() == pytest.approx(0.1, abs=0.02)
    assert ear[1].mean() == pytest.approx(0.3, abs=0.04)
    held = (ear[:, 1:] & ear[:, :-1]).sum() / ear[:, :-1].sum()
    assert held == pytest.approx(0.9, abs=0.02)
    # independent frames hold a swap only as often as they start one
    loose = ErrorModel(model.bias, model.spread, model.swap_rate, 0.0, 0.0, 0.0,
                       swap_pairs=model.swap_pairs)
    _, swaps = loose.sample(view, np.full((C, F), 500.0), BODY_25, np.random.default_rng(3))
    ear = swaps[0, :, k]
    assert (ear[1:] & ear[:-1]).sum() / ear[:-1].sum() == pytest.approx(0.1, abs=0.03)


def test_a_model_file_keeps_pair_rates_and_persistence(tmp_path: Path) -> None:
    model = ErrorModel(
        bias={"LWrist": dict.fromkeys(VIEWS, (0.0, 0.0))},
        spread={"LWrist": dict.fromkeys(VIEWS, (0.01, 0.01))},
        swap_rate=dict.fromkeys(VIEWS, 0.05), rho_bone=0.1, rho_time=0.2, rho_camera=0.0,
        swap_pairs={"LEar|REar": dict.fromkeys(VIEWS, 0.2)}, swap_persistence=0.75)
    back = read_error_model(write_error_model(model, tmp_path / "m.json"))
    assert back.swap_pairs == model.swap_pairs and back.swap_persistence == 0.75
    # a file from before these were measured: every pair at its view's rate, frames independent
    doc = model.to_dict()
    del doc["swap_pairs"], doc["swap_persistence"]
    (tmp_path / "old.json").write_text(json.dumps(doc))
    old = read_error_model(tmp_path / "old.json")
    assert old.swap_pairs == {} and old.swap_persistence is None
    assert (old.pair_rates(BODY_25) == 0.05).all()
    doc["swap_persistence"] = 1.5
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(InputError, match="swap_persistence"):
        read_error_model(tmp_path / "bad.json")


def test_the_studio_draws_correlated_errors_with_the_model() -> None:
    from fvvgraph.studio.detections import DetectionNoise, simulate_detections
    from fvvgraph.studio.rig import cylinder_rig

    cams = cylinder_rig(8)
    rng = np.random.default_rng(4)
    F = 300
    base = np.zeros((F, BODY_25.n_joints, 3))
    base[..., 1] = np.linspace(0.1, 1.7, BODY_25.n_joints)
    base[..., 0] = np.where(np.char.startswith(np.array(BODY_25.joints), "L"), 0.15, -0.15)
    base += rng.normal(0, 0.001, base.shape)
    visible = np.ones((8, F, BODY_25.n_joints), dtype=bool)
    quiet = dict(dropout=0.0, swap=0.0, outlier=0.0)
    truth = np.stack([c.project(base) for c in cams.values()])
    plain = simulate_detections(base, cams, visible, DetectionNoise(**quiet), rng=1)
    model = simulate_detections(base, cams, visible,
                                DetectionNoise(**quiet, error_model="bundled"), rng=1)

    def lag1(kp):  # type: ignore[no-untyped-def]
        e = (kp.points - truth)[0, :, BODY_25.joints.index("RKnee"), 0]
        return np.corrcoef(e[1:], e[:-1])[0, 1]

    assert abs(lag1(plain)) < 0.2 and lag1(model) > 0.6
    with pytest.raises(InputError, match="'error_model'"):
        DetectionNoise(error_model="/nowhere.json")
