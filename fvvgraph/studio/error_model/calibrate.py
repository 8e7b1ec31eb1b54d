"""Calibrating a fitted model (indirect inference): the leave-one-out reference has errors of its
own, which the raw fit counts in the detector's; the model is corrected until errors it
simulates, measured the same way, match the real ones.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.cameras import Camera
from fvvgraph.studio.error_model.geometry import VIEWS
from fvvgraph.studio.error_model.measure import ErrorSample, joint_view_stats, time_correlation
from fvvgraph.studio.error_model.model import ErrorModel
from fvvgraph.studio.error_model.simulate import simulated_sample

__all__ = ["calibrate_error_model"]


def calibrate_error_model(model: ErrorModel, sample: ErrorSample, reference: np.ndarray,
                          cameras: list[Camera], confidence: np.ndarray, *, rounds: int = 8,
                          seed: int = 0) -> ErrorModel:
    """Correct ``model`` so that errors it simulates, *measured the same way* (leave one camera
    out), match the measured ones (indirect inference): the leave-one-out reference has errors
    and biases of its own, which the raw fit counts in the detector's. Each round simulates
    four runs, and moves each joint's bias in each view by the difference of the real and the
    simulated medians, and scales its spread by the ratio of their median error sizes (the
    distance from that median); the temporal correlation moves by the difference of the real
    and simulated ones. The simulated observations are the real ones (``confidence``)."""
    layout = sample.layout
    real = joint_view_stats(sample)
    real_time = time_correlation(sample)
    for r in range(rounds):
        runs = simulated_sample(model, reference, cameras, layout, seeds=range(4 * r, 4 * r + 4),
                                offset=seed, confidence=confidence)
        simulated = joint_view_stats(runs)
        rho_time = float(np.clip(model.rho_time + real_time - time_correlation(runs), 0, 0.99))
        bias: dict[str, dict[str, tuple[float, float]]] = {}
        spread: dict[str, dict[str, tuple[float, float]]] = {}
        for j in model.spread:
            bias[j], spread[j] = {}, {}
            for v in VIEWS:
                b0, s0 = np.asarray(model.bias[j][v]), np.asarray(model.spread[j][v])
                if (j, v) in real and (j, v) in simulated:
                    (rm, rs), (sm, ss) = real[(j, v)], simulated[(j, v)]
                    b0 = b0 + (rm - sm)
                    s0 = s0 * (float(rs) / float(ss) if float(ss) > 0 else 1.0)
                bias[j][v] = (round(float(b0[0]), 6), round(float(b0[1]), 6))
                spread[j][v] = (round(float(s0[0]), 6), round(float(s0[1]), 6))
        model = ErrorModel(bias, spread, model.swap_rate, model.rho_bone, round(rho_time, 6),
                           model.rho_camera, {**model.provenance,
                                              "calibration_rounds": r + 1},
                           model.swap_pairs, model.swap_persistence)
    return model
