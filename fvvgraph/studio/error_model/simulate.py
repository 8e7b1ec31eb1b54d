"""Simulated detections: the model's errors drawn on a reference performer seen by a rig, and
measured again as real ones are.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.cameras import Camera
from fvvgraph.skeleton import SkeletonLayout
from fvvgraph.studio.error_model.geometry import camera_views, left_right_pairs, steady_height
from fvvgraph.studio.error_model.measure import ErrorSample, measure_errors
from fvvgraph.studio.error_model.model import ErrorModel

__all__ = ["simulate_points", "simulated_sample"]


def simulate_points(model: ErrorModel, reference: np.ndarray, cameras: list[Camera],
                    layout: SkeletonLayout, rng: np.random.Generator
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Detections of ``reference (F, J, 3)`` seen by ``cameras`` with the model's errors.

    Returns ``points (C, F, J, 2)`` pixels and the views ``(C, F)``; left/right pairs drawn as
    swapped exchange their detections.
    """
    projected = np.stack([cam.project(reference) for cam in cameras])
    view = np.stack([camera_views(reference, layout, cam) for cam in cameras])
    height = np.stack([steady_height(reference, cam, p) for cam, p in zip(cameras, projected,
                                                                          strict=True)])
    errors, swap = model.sample(view, np.nan_to_num(height), layout, rng)
    points = projected + errors
    for k, (a, b) in enumerate(left_right_pairs(layout)):
        flip = swap[:, :, k]
        pa, pb = points[:, :, a].copy(), points[:, :, b].copy()
        points[:, :, a] = np.where(flip[..., None], pb, pa)
        points[:, :, b] = np.where(flip[..., None], pa, pb)
    return points, view


def simulated_sample(model: ErrorModel, reference: np.ndarray, cameras: list[Camera],
                     layout: SkeletonLayout, *, seeds: range, offset: int = 0,
                     confidence: np.ndarray | None = None) -> ErrorSample:
    """Errors simulated on ``reference`` once per seed and measured as the real ones are, the
    runs laid end to end along the frames (so their statistics pool the seeds).

    ``confidence (C, F, J)``: the real detections' confidences, so that the simulated
    observations are those the real ones were (default: every one, confident).
    """
    runs = []
    for s in seeds:
        points, _ = simulate_points(model, reference, cameras, layout,
                                    np.random.default_rng(offset + s))
        conf = np.ones(points.shape[:3]) if confidence is None else confidence
        runs.append(measure_errors(points, conf, cameras, layout))
    def joined(name: str) -> np.ndarray:
        return np.concatenate([getattr(r, name) for r in runs], axis=1)

    return ErrorSample(joined("relative"), joined("swapped"), joined("view"),
                       joined("ray_offset"), layout)
