"""Simulated 2D detections that behave like OpenPose on a studio's cameras.

Each camera sees the avatar's BODY_25 landmarks (:mod:`fvvgraph.studio.avatar`) projected
through its calibration, and reports them the way OpenPose does:

* **pixel noise**, isotropic Gaussian with ``sigma = sigma_px * (reference_px / apparent_px)``:
  ``sigma_px`` at the reference apparent height (the performer at the rig's centre), growing as the
  performer gets smaller in the image (farther from the camera) and shrinking as it gets bigger;
* **confidences** like OpenPose's: visible joints mostly 0.6–0.95, lower as their error grows;
* **occlusion**: a joint hidden behind the body (:func:`~fvvgraph.studio.visibility.visibility`) is
  still guessed with probability ``occluded_detect``, with ``occluded_sigma_factor`` times the noise
  and a low confidence (uniform in ``occluded_confidence``), otherwise not reported;
* **dropouts** (a visible joint not reported) at rate ``dropout``;
* **left/right swaps** of the whole body (OpenPose's typical back-view flip) at rate ``swap`` per
  camera and frame, with the confidences of the unswapped joints;
* **gross outliers**: a joint placed anywhere in the performer's bounding box (grown by 20 %) at
  rate ``outlier``, with a confidence uniform in ``outlier_confidence``;
* joints outside the image or behind the camera are not reported.

With ``error_model`` (``"bundled"``, or a file written by
:func:`~fvvgraph.studio.error_model.write_error_model`) the pixel noise is not independent: it is
drawn from the 2D error model measured on real detections (:mod:`fvvgraph.studio.error_model`),
with per-joint, per-view bias and spread, correlations along bones, over time and between
cameras, and left/right confusions of single joint pairs by view; ``sigma_px`` then scales the
model's spreads (the model as fitted at :data:`~fvvgraph.studio.noise.PAPER_NOISE_PX`).

Rates are probabilities per joint per camera per frame (swaps per camera per frame). Draws come
from one ``numpy.random.Generator`` in a fixed order, so the same seed gives the same detections.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from fvvgraph.cameras import Camera, CameraSet
from fvvgraph.errors import InputError
from fvvgraph.io.keypoints import MultiViewKeypoints
from fvvgraph.skeleton import BODY_25, SkeletonLayout
from fvvgraph.studio.avatar import PERFORMER_HEIGHT
from fvvgraph.studio.rig import DEFAULT_TARGET, apparent_height_px

__all__ = ["DetectionNoise", "reference_height_px", "simulate_detections"]


@dataclass(frozen=True)
class DetectionNoise:
    """Parameters of the simulated OpenPose (see the module docstring).

    Parameters
    ----------
    sigma_px : float, pixels
        Standard deviation of each pixel coordinate at the reference apparent height.
    reference_px : float or None, pixels
        Apparent performer height at which ``sigma_px`` applies; ``None``: the performer at the
        rig's centre (:func:`reference_height_px`).
    dropout, swap, outlier, occluded_detect : float in [0, 1]
    occluded_sigma_factor : float >= 1
    occluded_confidence, outlier_confidence : (low, high) in [0, 1]
    error_model : str or None
        ``"bundled"``, a path to an error model file, or None for independent Gaussian noise.
    """

    sigma_px: float = 15.7
    reference_px: float | None = None
    dropout: float = 0.02
    swap: float = 0.005
    outlier: float = 0.005
    occluded_detect: float = 0.9
    occluded_sigma_factor: float = 3.0
    occluded_confidence: tuple[float, float] = (0.05, 0.6)
    outlier_confidence: tuple[float, float] = (0.2, 0.9)
    error_model: str | None = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.sigma_px) and self.sigma_px >= 0):
            raise InputError(
                f"detection noise: 'sigma_px' must be >= 0 pixels, got {self.sigma_px!r}"
            )
        if self.reference_px is not None and not (self.reference_px > 0):
            raise InputError(
                "detection noise: 'reference_px' must be > 0 pixels or None, "
                f"got {self.reference_px!r}"
            )
        for name in ("dropout", "swap", "outlier", "occluded_detect"):
            value = getattr(self, name)
            if not (0.0 <= value <= 1.0):
                raise InputError(f"detection noise: {name!r} must be in [0, 1], got {value!r}")
        if not (self.occluded_sigma_factor >= 1.0):
            raise InputError(
                "detection noise: 'occluded_sigma_factor' must be >= 1, "
                f"got {self.occluded_sigma_factor!r}"
            )
        for name in ("occluded_confidence", "outlier_confidence"):
            low, high = getattr(self, name)
            if not (0.0 <= low <= high <= 1.0):
                raise InputError(
                    f"detection noise: {name!r} must be (low, high) with 0 <= low <= high <= 1, "
                    f"got {(low, high)!r}"
                )
            object.__setattr__(self, name, (float(low), float(high)))
        if self.error_model not in (None, "bundled") and not os.path.isfile(str(self.error_model)):
            raise InputError(
                "detection noise: 'error_model' must be 'bundled', None or an error model file, "
                f"got {self.error_model!r}"
            )

    def to_dict(self) -> dict[str, Any]:
        """Every parameter, JSON-ready."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def reference_height_px(
    cameras: Sequence[Camera] | CameraSet,
    center: Sequence[float] = DEFAULT_TARGET,
    height_m: float = PERFORMER_HEIGHT,
) -> float:
    """Mean apparent height (pixels) over the cameras of a ``height_m`` performer at ``center``."""
    return float(np.nanmean(apparent_height_px(cameras, np.asarray(center, float), height_m)))


def simulate_detections(
    landmarks: np.ndarray,
    cameras: Sequence[Camera] | CameraSet,
    visible: np.ndarray,
    noise: DetectionNoise | None = None,
    *,
    rng: np.random.Generator | int | None = None,
    layout: SkeletonLayout = BODY_25,
    take: str = "take",
    fps: float | None = None,
    height_m: float = PERFORMER_HEIGHT,
) -> MultiViewKeypoints:
    """OpenPose-like 2D keypoints of ``landmarks`` in every camera.

    Parameters
    ----------
    landmarks : (F, L, 3) float, metres
        True 3D landmark positions (BODY_25 order by default).
    cameras : C cameras
    visible : (C, F, L) bool
        Unobstructed landmarks (:func:`~fvvgraph.studio.visibility.visibility`).
    noise : DetectionNoise, optional
    rng : numpy Generator, int seed or None
    layout : SkeletonLayout
        Layout of the L landmarks (its left/right twins are swapped by ``swap``).
    take : str
    fps : float, optional
    height_m : float, metres
        Performer height, for the apparent size.

    Returns
    -------
    MultiViewKeypoints with ``points (C, F, L, 2)`` pixels and ``confidence (C, F, L)``.
    """
    params = noise or DetectionNoise()
    gen = np.random.default_rng(rng)
    cams = list(cameras.values()) if isinstance(cameras, CameraSet) else list(cameras)
    lms = np.asarray(landmarks, dtype=np.float64)
    vis = np.asarray(visible, dtype=bool)
    if lms.ndim != 3 or lms.shape[2] != 3 or lms.shape[1] != layout.n_joints:
        raise InputError(
            f"simulate_detections: 'landmarks' must be (F, {layout.n_joints}, 3), got {lms.shape}"
        )
    C, F, L = len(cams), lms.shape[0], lms.shape[1]
    if vis.shape != (C, F, L):
        raise InputError(f"simulate_detections: 'visible' must be {(C, F, L)}, got {vis.shape}")
    ref = params.reference_px or reference_height_px(cams, height_m=height_m)
    centroid = np.nanmean(lms, axis=1)  # (F, 3)
    apparent = apparent_height_px(cams, centroid, height_m)  # (C, F)
    sigma = params.sigma_px * ref / apparent  # (C, F), NaN behind a camera

    true_px = np.stack([cam.project(lms) for cam in cams])  # (C, F, L, 2)
    # every draw is made for every cell, whatever the rates, so the stream does not depend on them
    gauss = gen.standard_normal((C, F, L, 2))
    u_conf = gen.random((C, F, L))
    u_detect_occ = gen.random((C, F, L))
    u_drop = gen.random((C, F, L))
    u_outlier = gen.random((C, F, L))
    u_outlier_xy = gen.random((C, F, L, 2))
    u_outlier_conf = gen.random((C, F, L))
    u_swap = gen.random((C, F))

    factor = np.where(vis, 1.0, params.occluded_sigma_factor)
    pair_swaps = None
    if params.error_model is None:
        err = gauss * (np.nan_to_num(sigma, nan=0.0)[..., None, None] * factor[..., None])
        # OpenPose's confidence falls as its peak gets wider: the error in units of sigma
        err_sigmas = np.linalg.norm(gauss, axis=-1)
    else:
        err, pair_swaps, err_sigmas = _model_errors(params, lms, cams, apparent, layout, gen)
        err = err * factor[..., None]
    pts = true_px + err
    conf_visible = np.clip(0.95 - 0.3 * u_conf - 0.05 * err_sigmas, 0.3, 0.98)
    lo, hi = params.occluded_confidence
    conf_occluded = lo + (hi - lo) * u_conf
    conf = np.where(vis, conf_visible, conf_occluded)
    reported = np.where(vis, u_drop >= params.dropout, u_detect_occ < params.occluded_detect)

    # gross outliers anywhere in the performer's (grown) bounding box
    with np.errstate(invalid="ignore"):
        box_lo = np.nanmin(true_px, axis=2)
        box_hi = np.nanmax(true_px, axis=2)
    grow = 0.2 * (box_hi - box_lo)
    box_lo, box_hi = box_lo - grow, box_hi + grow
    outlier_xy = box_lo[:, :, None] + u_outlier_xy * (box_hi - box_lo)[:, :, None]
    is_outlier = u_outlier < params.outlier
    pts = np.where(is_outlier[..., None], outlier_xy, pts)
    olo, ohi = params.outlier_confidence
    conf = np.where(is_outlier, olo + (ohi - olo) * u_outlier_conf, conf)
    reported |= is_outlier

    if pair_swaps is not None:
        from fvvgraph.studio.error_model import left_right_pairs

        for k, (a, b) in enumerate(left_right_pairs(layout)):
            flip = pair_swaps[:, :, k]
            pa, pb = pts[:, :, a].copy(), pts[:, :, b].copy()
            pts[:, :, a] = np.where(flip[..., None], pb, pa)
            pts[:, :, b] = np.where(flip[..., None], pa, pb)
    swapped = u_swap < params.swap
    if swapped.any():
        mirror = np.asarray(layout.mirror)
        pts[swapped] = pts[swapped][:, mirror]
        reported[swapped] = reported[swapped][:, mirror]
        # the confidences stay where they were: OpenPose is as sure of a flipped body

    width = np.array([cam.size[0] for cam in cams], dtype=np.float64)[:, None, None]
    height = np.array([cam.size[1] for cam in cams], dtype=np.float64)[:, None, None]
    inside = (
        (pts[..., 0] >= 0)
        & (pts[..., 0] <= width - 1)
        & (pts[..., 1] >= 0)
        & (pts[..., 1] <= height - 1)
    )
    ok = reported & inside & np.isfinite(pts).all(axis=-1) & np.isfinite(true_px).all(axis=-1)
    pts = np.where(ok[..., None], pts, np.nan)
    conf = np.where(ok, conf, 0.0)
    return MultiViewKeypoints(
        camera_names=tuple(cam.name for cam in cams),
        points=pts,
        confidence=conf,
        layout=layout,
        take=take,
        fps=fps,
    )


def _model_errors(params: DetectionNoise, landmarks: np.ndarray, cameras: list[Camera],
                  apparent: np.ndarray, layout: SkeletonLayout, rng: np.random.Generator
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel errors ``(C, F, L, 2)``, pair swaps and errors in units of their spread, from the
    error model of ``params`` (drawn after every other draw, so the rest of the stream is the
    same with or without it)."""
    from fvvgraph.studio.error_model import bundled_error_model, camera_views, read_error_model
    from fvvgraph.studio.noise import PAPER_NOISE_PX

    path = params.error_model
    model = bundled_error_model() if path == "bundled" else read_error_model(str(path))
    view = np.stack([camera_views(landmarks, layout, cam) for cam in cameras])
    height = np.nan_to_num(apparent, nan=0.0)
    errors, swaps = model.sample(view, height, layout, rng)
    scale = params.sigma_px / PAPER_NOISE_PX
    typical = float(np.median([xy for d in model.spread.values() for xy in d.values()]))
    with np.errstate(invalid="ignore", divide="ignore"):
        in_spreads = np.linalg.norm(errors, axis=-1) / (typical * height[..., None])
    return errors * scale, swaps, np.nan_to_num(in_spreads)
