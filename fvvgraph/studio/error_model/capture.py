"""The error model of a real capture folder: measured, fitted and calibrated on its keypoints,
and its simulated errors compared with the real ones.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.studio.error_model.calibrate import calibrate_error_model
from fvvgraph.studio.error_model.fit import fit_error_model
from fvvgraph.studio.error_model.geometry import VIEWS
from fvvgraph.studio.error_model.measure import ErrorSample, measure_errors
from fvvgraph.studio.error_model.model import ErrorModel
from fvvgraph.studio.error_model.simulate import simulated_sample

__all__ = ["compare_with_capture", "fit_capture_error_model"]


def fit_capture_error_model(path: str | os.PathLike[str], *, layout: str = "BODY_25B",
                            cutoff: float = 0.5, seed: int = 0) -> ErrorModel:
    """Measure, fit and calibrate the error model of a real capture folder's keypoints (the
    Pose2Sim balancing trial: :func:`fvvgraph.samples.pose2sim_demo`)."""
    from fvvgraph import __version__
    from fvvgraph.detector.triangulation.paper import triangulate_points
    from fvvgraph.io.capture import open_capture

    capture = open_capture(path)
    if not capture.take_names:
        raise InputError(f"{path}: no takes to measure")
    take = capture.take_names[0]
    kp = capture.read_take(take, layout=layout)
    cams = capture.cameras.ordered(kp.camera_names)
    sample = measure_errors(kp.points, kp.confidence, cams, kp.layout, cutoff=cutoff)
    provenance = {
        "source": Path(path).name, "take": take, "layout": layout,
        "cameras": len(cams), "frames": int(kp.points.shape[1]), "cutoff": cutoff,
        "reference": "leave one camera out: the paper's ray intersection of the other cameras",
        "fvvgraph": __version__,
    }
    model = fit_error_model(sample, provenance)
    reference = triangulate_points(kp.points, kp.confidence, cams, cutoff=cutoff).positions
    return calibrate_error_model(model, sample, reference, cams, kp.confidence, seed=seed)


def compare_with_capture(model: ErrorModel, path: str | os.PathLike[str], *,
                         layout: str = "BODY_25B", cutoff: float = 0.5,
                         seeds: range = range(100, 104)) -> dict[str, Any]:
    """Real against simulated errors on a capture: the model's errors simulated on the capture's
    own cameras and performer, measured as the real ones are (leave one camera out, the same
    observations), with seeds the fit never used.

    Returns a JSON-ready dict: per view the real and simulated quantiles (10th to 90th) and
    histograms of the error size (fraction of the stature, camera offsets removed, the
    joints the model measured), and both correlations over time and along bones.
    """
    from fvvgraph.detector.triangulation.paper import triangulate_points
    from fvvgraph.io.capture import open_capture

    capture = open_capture(path)
    kp = capture.read_take(capture.take_names[0], layout=layout)
    cams = capture.cameras.ordered(kp.camera_names)
    reference = triangulate_points(kp.points, kp.confidence, cams, cutoff=cutoff).positions
    real = measure_errors(kp.points, kp.confidence, cams, kp.layout, cutoff=cutoff)
    simulated = simulated_sample(model, reference, cams, kp.layout, seeds=seeds,
                                 confidence=kp.confidence)
    joints = [kp.layout.joints.index(name) for name in model.spread]
    edges = np.linspace(0.0, 0.1, 41)

    def sizes(sample: ErrorSample, view: int) -> np.ndarray:
        offsets = sample.camera_offsets()
        mag = np.linalg.norm(sample.relative - offsets[:, None, None], axis=-1)[:, :, joints]
        sel = np.broadcast_to(sample.view[..., None], mag.shape) == view
        return mag[sel & np.isfinite(mag)]

    views = {}
    for k, v in enumerate(VIEWS):
        r, m = sizes(real, k), sizes(simulated, k)
        if r.size < 30:
            continue
        q = [10, 25, 50, 75, 90]
        views[v] = {
            "quantiles": q,
            "real": [round(float(x), 6) for x in np.percentile(r, q)],
            "simulated": [round(float(x), 6) for x in np.percentile(m, q)],
            "histogram_edges": [round(float(e), 6) for e in edges],
            "real_counts": np.histogram(r, edges)[0].tolist(),
            "simulated_counts": np.histogram(m, edges)[0].tolist(),
        }
    fit_real, fit_sim = fit_error_model(real), fit_error_model(simulated)
    return {"source": Path(path).name, "views": views,
            "rho_time": {"real": fit_real.rho_time, "simulated": fit_sim.rho_time},
            "rho_bone": {"real": fit_real.rho_bone, "simulated": fit_sim.rho_bone},
            "swap_rate": {"real": fit_real.swap_rate, "simulated": fit_sim.swap_rate}}
