"""The robust triangulation's inlier gate, adapted to the 2D noise of each take.

A fixed pixel gate (``gate_fraction`` of the image side: 41 px at 2048 px) suits detections a few
pixels off, but once the noise is comparable to it most *good* observations fall outside, and the
robust method ends up worse than the paper's plain least squares (the studio's noise sweep: 115 mm
against 54 mm median error at 62.8 px noise). So the gate follows the data:

1. every point's consensus
   (:func:`~fvvgraph.detector.triangulation.robust.consensus.best_pair_candidates`, found with the
   fixed gate) is refined by one reweighted least-squares pass, and every observation's ray error
   ``e`` (pixels) is measured there — not at the consensus pair's midpoint, which fits its own two
   cameras exactly and so biases a small rig's statistics;
2. per camera, over the whole take, ``sigma_c = q(e) / sqrt(-2 ln(1 - p))`` with ``q`` the
   ``p = 0.25`` quantile (:data:`QUANTILE`): that is the quantile of an isotropic 2D Gaussian
   error's norm (Rayleigh), and it ignores outliers as long as they are fewer than three in four
   (a median would break at one in two: with 50 % outliers the gate flew open to the ceiling);
3. the take's noise is the median over the cameras of ``sigma_c`` relative to each camera's image
   side, so one miscalibrated camera (all of whose errors are large) cannot widen the gate and let
   itself in, and a real rig whose cameras differ (Pose2Sim's trial) keeps one standard;
4. each camera's gate is ``clip(GATE_SIGMAS * sigma, floor, ceiling)`` with ``sigma`` carried back
   to its pixels. The fixed gate is the floor, so low-noise takes keep the outlier resistance of
   the fixed gate; the ceiling bounds what a take drowned in outliers can open up;
5. the Cauchy loss scale is a quarter of the gate or ``LOSS_SIGMAS * sigma``, whichever is larger.
   Below ``sigma = floor / 12`` (3.4 px at 2048 px) both rules give the fixed gate's values, so
   such takes are triangulated exactly as with the fixed gate.

The estimate is a little high — the least-squares point's own error and the occluded joints'
larger errors are in the median — which suits a gate: it must let those through too.
Everything is a deterministic function of the take's errors (medians, no sampling), computed
after all blocks of frames have found their consensus, so the result does not depend on how the
frames are split among threads.
"""

from __future__ import annotations

import numpy as np

__all__ = ["GATE_SIGMAS", "LOSS_SIGMAS", "QUANTILE", "camera_noise_px", "loss_scale", "noise_gate"]

#: Gate in units of the estimated noise sigma. Gaussian errors beyond 5 sigma are rare (Rayleigh:
#: exp(-12.5)). On the studio's noise sweep (7.85 to 62.8 px) 5 beat 3 and 4 and came within 1 %
#: of 6 and 8 in median error; the tightest of those keeps the most outlier resistance.
GATE_SIGMAS = 5.0
#: Least Cauchy loss scale in units of the noise sigma. A quarter of the gate (the fixed gate's
#: rule) is only 1.25 sigma at a 5-sigma gate, which weighs typical inliers unevenly: on a
#: synthetic 50-camera rig with 60 px Gaussian noise it cost 12 % in median error (56.8 against
#: 50.7 mm), on the studio's sweep 3-5 %; 3 sigma was best or near it on both.
LOSS_SIGMAS = 3.0
#: Quantile of the errors the noise is read from: low enough to ignore up to 75 % outliers, high
#: enough to be estimated well from a few hundred observations.
QUANTILE = 0.25
#: Least number of observations for a camera's own estimate.
_MIN_OBSERVATIONS = 20
_RAYLEIGH_QUANTILE = float(np.sqrt(-2.0 * np.log(1.0 - QUANTILE)))


def camera_noise_px(errors_px: np.ndarray) -> np.ndarray:
    """Robust per-camera noise sigma (pixels per coordinate) from the observations' errors.

    Parameters
    ----------
    errors_px : (C, ...) float, pixels
        Each observation's error norm at the first least-squares point; NaN or inf where there
        is none.

    Returns
    -------
    (C,) float, pixels: the errors' :data:`QUANTILE` over the Rayleigh one, per camera; NaN for
    a camera with fewer than 20 errors.
    """
    flat = np.asarray(errors_px, dtype=np.float64).reshape(errors_px.shape[0], -1)
    sigma = np.full(flat.shape[0], np.nan)
    for c, row in enumerate(flat):
        ok = row[np.isfinite(row)]
        if ok.size >= _MIN_OBSERVATIONS:
            sigma[c] = np.quantile(ok, QUANTILE) / _RAYLEIGH_QUANTILE
    return sigma


def noise_gate(errors_px: np.ndarray, floor_px: np.ndarray, ceiling_px: np.ndarray,
               image_px: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The per-camera inlier gate of a take: ``clip(GATE_SIGMAS * sigma, floor, ceiling)``.

    ``sigma`` is the take's noise: the median over the cameras of :func:`camera_noise_px`
    relative to each camera's image side, carried back to each camera's pixels.

    Parameters
    ----------
    errors_px : (C, ...) float, pixels
        Observation errors at the first least-squares points (see :func:`camera_noise_px`).
    floor_px, ceiling_px : (C,) float, pixels
        Least and largest gate per camera.
    image_px : (C,) float, pixels
        Each camera's larger image side.

    Returns
    -------
    gate : (C,) float, pixels; the floor where no noise could be estimated.
    sigma : (C,) float, pixels: the take's noise in each camera's pixels (NaN if unknown).
    camera_sigma : (C,) float, pixels: each camera's own estimate (NaN where none).
    """
    camera_sigma = camera_noise_px(errors_px)
    known = np.isfinite(camera_sigma)
    image = np.asarray(image_px, dtype=np.float64)
    if not known.any():
        return np.asarray(floor_px, dtype=np.float64).copy(), np.full(image.shape, np.nan), \
            camera_sigma
    sigma = float(np.median(camera_sigma[known] / image[known])) * image
    gate = np.clip(GATE_SIGMAS * sigma, floor_px, np.maximum(ceiling_px, floor_px))
    return gate, sigma, camera_sigma


def loss_scale(gate_px: np.ndarray, sigma_px: np.ndarray) -> np.ndarray:
    """Cauchy scale per camera: a quarter of the gate, or ``LOSS_SIGMAS`` sigma if larger.

    Parameters
    ----------
    gate_px, sigma_px : (C,) float, pixels
        The gate and the take's noise (NaN where unknown: then a quarter of the gate).

    Returns
    -------
    (C,) float, pixels.
    """
    return np.fmax(np.asarray(gate_px, dtype=np.float64) / 4.0, LOSS_SIGMAS * sigma_px)
