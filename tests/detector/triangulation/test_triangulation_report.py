"""Triangulation summaries: per-camera rejection, a miscalibrated camera stands out, JSON file."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fvvgraph.cameras import Camera
from fvvgraph.detector.triangulation.robust.solve import triangulate_robust
from fvvgraph.detector.triangulation.summary import (
    SUMMARY_FORMAT,
    reprojection_residuals,
    summarize_triangulation,
    write_summary,
)
from fvvgraph.detector.triangulation.triangulate import triangulate_points
from fvvgraph.detector.triangulation.world import world_transform
from fvvgraph.skeleton import BODY_25
from tests.detector.triangulation._rigs import observe, performer, ring_rig

BAD = 7


@pytest.fixture(scope="module")
def scene():
    cams = ring_rig(24, rng=8)
    truth = performer(40, rng=8)
    det = observe(cams, truth, noise_px=2.0, outlier_rate=0.2, swap_rate=0.05, rng=8)
    wrong = list(cams)
    c = cams[BAD]
    a = 0.05  # a pan of 2.9 degrees: ~70 px at the image centre, beyond the robust gate
    turn = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    wrong[BAD] = Camera(c.name, c.K, turn @ c.R, turn @ c.t, c.dist, c.size)
    return cams, wrong, truth, det


def _names(cams):
    return [c.name for c in cams]


def test_robust_summary_flags_the_miscalibrated_camera(scene):
    _, wrong, _, det = scene
    tri = triangulate_robust(det.points, det.confidence, wrong, layout=BODY_25)
    summary = summarize_triangulation(tri, _names(wrong), BODY_25, take="t", method="robust",
                                      fps=30.0)
    assert summary.flagged == [wrong[BAD].name]
    flagged = summary.cameras[BAD]
    assert "rejected" in flagged.why and flagged.rejection_rate > 0.9
    text = summary.format()
    assert f"{wrong[BAD].name}" in text and "FLAGGED" in text
    assert text.count("FLAGGED") == 1


def test_clean_rig_flags_nothing(scene):
    cams, _, _, det = scene
    tri = triangulate_robust(det.points, det.confidence, cams, layout=BODY_25)
    summary = summarize_triangulation(tri, _names(cams), BODY_25, take="t", method="robust",
                                      fps=30.0)
    assert summary.flagged == []
    rates = [c.rejection_rate for c in summary.cameras]
    assert_allclose(np.median(rates), 0.2, atol=0.05)  # the injected outliers, nothing more
    assert sum(c.swapped for c in summary.cameras) > 0
    truth = scene[2]
    cvs = [np.std(length) / np.median(length) for length in
           (np.linalg.norm(truth[:, a] - truth[:, b], axis=-1) for a, b in BODY_25.bones)]
    # the synthetic performer's bones stretch by design; triangulation adds little to that
    assert summary.bone_cv_median == pytest.approx(np.median(cvs), abs=0.01)
    assert summary.uncertainty_mm["median"] < 5.0


def test_paper_summary_flags_by_reprojection(scene):
    cams, wrong, truth, _ = scene
    clean = observe(cams, truth, noise_px=2.0, rng=3)  # true cameras, no outliers
    tri = triangulate_points(clean.points, clean.confidence, wrong)
    residual = reprojection_residuals(tri.positions, clean.points, wrong, tri.used, distort=False)
    summary = summarize_triangulation(tri, _names(wrong), BODY_25, take="t", method="paper",
                                      fps=30.0, residual_px=residual)
    assert summary.flagged == [wrong[BAD].name]
    assert "median reprojection" in summary.cameras[BAD].why
    assert summary.uncertainty_mm is None


def test_summary_json_is_versioned_and_complete(scene, tmp_path):
    cams, _, _, det = scene
    tri = triangulate_robust(det.points, det.confidence, cams, layout=BODY_25)
    filled = np.zeros(tri.positions.shape[:2], dtype=bool)
    filled[3, 4] = True
    summary = summarize_triangulation(tri, _names(cams), BODY_25, take="walk", method="robust",
                                      fps=29.97, filled=filled, world=world_transform("z"))
    path = write_summary(summary, tmp_path / "walk.summary.json")
    doc = json.loads(path.read_text())
    assert doc["format"] == SUMMARY_FORMAT and doc["version"] == 1
    assert doc["take"] == "walk" and doc["fps"] == 29.97 and doc["filled"] == 1
    assert len(doc["cameras"]) == 24 and len(doc["bones"]) == len(BODY_25.bones)
    assert set(doc["failures"]) == {"no_views", "one_view", "no_parallax", "no_consensus"}
    assert doc["world"]["up"] == "z" and "flag_rule" in doc
    assert "(X, Y, Z) = (y, z, x)" in summary.format()


def test_missing_joints_are_counted_in_the_summary(scene):
    cams, _, _, det = scene
    conf = det.confidence.copy()
    conf[:, :5, 0] = 0.0  # Nose unseen for 5 frames
    tri = triangulate_robust(det.points, conf, cams, layout=BODY_25)
    summary = summarize_triangulation(tri, _names(cams), BODY_25, take="t", method="robust",
                                      fps=30.0)
    assert summary.failures["no_views"] == 5
    assert summary.triangulated == 40 * 25 - 5
    assert "no_views 5" in summary.format()
