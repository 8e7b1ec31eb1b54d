"""The default 2D noise level is what OpenPose shows on the real Pose2Sim trial."""

from __future__ import annotations

import pytest

from fvvgraph.studio.detections import DetectionNoise, reference_height_px
from fvvgraph.studio.noise import PAPER_NOISE_PX, measure_capture_noise
from fvvgraph.studio.rig import cylinder_rig


def test_paper_noise_matches_the_measurement(pose2sim_demo):
    measured = measure_capture_noise(pose2sim_demo)
    assert 5.0 < measured["sigma_px"] < 30.0
    assert measured["sigma_px"] == pytest.approx(measured["median_residual_px"] / 0.93, rel=0.2)
    here = measured["sigma_relative"] * reference_height_px(cylinder_rig(50))
    assert here == pytest.approx(PAPER_NOISE_PX, abs=0.1)
    assert DetectionNoise().sigma_px == PAPER_NOISE_PX
    assert 0.0 < measured["zero_confidence_rate"] < 0.1
