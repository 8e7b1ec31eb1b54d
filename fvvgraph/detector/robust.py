"""Robust multi-camera triangulation for one performer seen by many cameras (issue #8).

The paper's triangulation (:mod:`fvvgraph.detector.triangulate`) intersects every ray above a
confidence cutoff with equal weight, so a single wrong detection drags the joint away. This method
keeps cost nearly linear in the number of cameras C:

1. **Undistort** each observation and cast its ray (the paper's pipeline does not).
2. **Consensus** (:mod:`~fvvgraph.detector.robust_consensus`): per joint and frame, the pairs of the
   ``seeds`` most confident cameras with at least ``min_parallax_deg`` between their rays propose
   points; the proposal with the largest robust count of agreeing seed cameras wins, and every
   camera within ``gate_px`` of it is an inlier. ``O(seeds²)`` proposals and ``O(C)`` gating per
   point — no subset enumeration.
3. **Left/right swaps**: for each left/right joint pair and camera, the two observations are tried
   the other way round against the consensus of the cameras; a camera whose swapped pair fits
   (both within the gate, capped cost halved) is taken as swapped and its observations exchanged
   (``swapped``).
4. **Refinement** (:mod:`~fvvgraph.detector.robust_refine`): least squares over the inliers with
   weights ``confidence * (focal / distance)²`` — the ray residual in pixels, so far and near
   cameras count by their real pixel error — then iteratively reweighted (Cauchy) with the gate
   re-applied. Optionally (``refine=True``) Levenberg–Marquardt on the reprojection error with
   the full distorted camera model.
5. **Diagnostics** per joint and frame: cameras used, mean reprojection error (pixels, full camera
   model against the raw observations), an uncertainty (metres, see
   :mod:`~fvvgraph.detector.robust_refine`) and, where no point came out, why
   (:data:`REASONS`): no observation, a single camera, no pair of rays with parallax (collinear
   rays), or no two cameras agreeing.

Degenerate input never raises or warns: the point is NaN and its reason counted
(:meth:`RobustTriangulation.failures`).
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from fvvgraph.detector.cameras import Camera
from fvvgraph.detector.robust_consensus import (
    Rig,
    angular_error_sq,
    best_pair_candidates,
    detect_swaps,
    rays_from_pixels,
)
from fvvgraph.detector.robust_refine import irls, lm_refine, uncertainty
from fvvgraph.detector.triangulate import Triangulation
from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout

__all__ = ["REASONS", "RobustTriangulation", "triangulate_robust"]

log = logging.getLogger(__name__)

#: Codes of :attr:`RobustTriangulation.reasons`, by index: why a joint has no position.
REASONS = ("ok", "no_views", "one_view", "no_parallax", "no_consensus")
_OK, _NO_VIEWS, _ONE_VIEW, _NO_PARALLAX, _NO_CONSENSUS = range(len(REASONS))

#: Observations per processing block: keeps the (seed pairs x seeds x points) work arrays small.
_BLOCK_POINTS = 1024
#: A consensus supported by less than this share of the observations' confidence is retried.
_RETRY_SUPPORT = 0.5


@dataclass(frozen=True, eq=False)
class RobustTriangulation(Triangulation):
    """A :class:`~fvvgraph.detector.triangulate.Triangulation` with the robust method's diagnostics.

    Parameters
    ----------
    positions, n_cameras, reprojection_px, used
        As in :class:`~fvvgraph.detector.triangulate.Triangulation`; ``used`` are the inliers.
    uncertainty_m : (F, J) float64, metres
        Standard deviation of each joint (NaN where no point).
    swapped : (C, F, J) bool
        Observations a camera had on the wrong side (both joints of the pair are marked).
    reasons : (F, J) uint8
        Index into :data:`REASONS`; 0 where the joint has a position.
    residual_px : (C, F, J) float64, pixels
        Reprojection error of every observation above the cutoff (NaN elsewhere), inlier or not.
    observed : (C, F, J) bool
        Observations above the confidence cutoff (``observed & ~used`` were rejected).
    """

    uncertainty_m: np.ndarray
    swapped: np.ndarray
    reasons: np.ndarray
    residual_px: np.ndarray
    observed: np.ndarray

    def __post_init__(self) -> None:
        super().__post_init__()
        F, J = self.positions.shape[:2]
        C = self.used.shape[0]
        specs = (("uncertainty_m", np.float64, (F, J)), ("swapped", bool, (C, F, J)),
                 ("reasons", np.uint8, (F, J)), ("residual_px", np.float64, (C, F, J)),
                 ("observed", bool, (C, F, J)))
        for name, dtype, shape in specs:
            arr = np.asarray(getattr(self, name)).astype(dtype)
            if arr.shape != shape:
                raise InputError(f"RobustTriangulation: {name!r} must be {shape}, got {arr.shape}")
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    def failures(self) -> dict[str, int]:
        """Joints without a position, counted by reason (each of :data:`REASONS` but ``ok``)."""
        counts = np.bincount(self.reasons.reshape(-1), minlength=len(REASONS))
        return {name: int(counts[i]) for i, name in enumerate(REASONS) if i != _OK}


def _as_cameras(cameras: Sequence[Camera] | Mapping[str, Camera]) -> list[Camera]:
    if isinstance(cameras, Mapping):
        return list(cameras.values())
    return list(cameras)


def _check(points: np.ndarray, confidence: np.ndarray, cams: list[Camera],
           options: dict[str, float]) -> None:
    if points.ndim != 4 or points.shape[3] != 2:
        raise InputError(
            f"triangulate_robust: 'points' must be (C, F, J, 2) pixels, got {points.shape}"
        )
    if confidence.shape != points.shape[:3]:
        raise InputError(
            f"triangulate_robust: 'confidence' must be (C, F, J) = {points.shape[:3]}, "
            f"got {confidence.shape}"
        )
    if len(cams) != points.shape[0]:
        raise InputError(
            f"triangulate_robust: {points.shape[0]} views of points but {len(cams)} cameras"
        )
    if not 0.0 <= options["cutoff"] <= 1.0:
        raise InputError(
            f"triangulate_robust: 'cutoff' must be in [0, 1], got {options['cutoff']!r}"
        )
    for key in ("gate_fraction", "min_parallax_deg"):
        if not (np.isfinite(options[key]) and options[key] > 0):
            raise InputError(
                f"triangulate_robust: {key!r} must be a positive number, got {options[key]!r}"
            )
    for key in ("seeds", "iterations"):
        if int(options[key]) != options[key] or options[key] < (2 if key == "seeds" else 1):
            least = 2 if key == "seeds" else 1
            raise InputError(
                f"triangulate_robust: {key!r} must be an integer >= {least}, got {options[key]!r}"
            )


def triangulate_robust(
    points: np.ndarray,
    confidence: np.ndarray,
    cameras: Sequence[Camera] | Mapping[str, Camera],
    *,
    cutoff: float = 0.2,
    undistort: bool = True,
    layout: SkeletonLayout | None = None,
    gate_px: float | None = None,
    gate_fraction: float = 0.02,
    seeds: int = 10,
    min_parallax_deg: float = 5.0,
    iterations: int = 3,
    loss_scale_px: float | None = None,
    refine: bool = False,
    workers: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> RobustTriangulation:
    """Triangulate every joint and frame robustly (consensus, swap test, weighted IRLS).

    Parameters
    ----------
    points : (C, F, J, 2) float, pixels
        2D joints per camera (raw, distorted pixels); NaN where missing.
    confidence : (C, F, J) float in [0, 1]
        Detector confidence: a weight, and observations below ``cutoff`` are ignored.
    cameras : sequence of Camera (length C) or CameraSet in the order of ``points``
    cutoff : float
        Confidence below which an observation is ignored. Lower than the paper's 0.5 because
        observations are weighted by confidence and outliers are rejected by consensus.
    undistort : bool
        Remove lens distortion before casting rays.
    layout : SkeletonLayout, optional
        The joints' layout; its left/right twins (:attr:`SkeletonLayout.mirror`) enable the swap
        test. Without it no swap is looked for.
    gate_px : float, optional, pixels
        Inlier gate; default ``gate_fraction`` times each camera's larger image side.
    gate_fraction : float
        Gate as a fraction of the image side (0.02: 41 px at 2048 px).
    seeds : int
        Number of most confident cameras whose pairs propose points (``seeds (seeds - 1) / 2``
        proposals per joint and frame).
    min_parallax_deg : float, degrees
        Least angle between a proposing pair's rays.
    iterations : int
        Reweighted least-squares passes.
    loss_scale_px : float, optional, pixels
        Cauchy scale of the reweighting; default a quarter of the gate.
    refine : bool
        Finish with Levenberg–Marquardt on the reprojection error with the full camera model.
    workers : int, optional
        Threads working on blocks of frames (default: up to 2, the cores of a small machine).
        The result is the same for any number.
    progress : callable, optional
        Called with the number of frames just finished.

    Returns
    -------
    RobustTriangulation
        NaN joints carry their reason in ``reasons``; no warning is raised for them.
    """
    cams = _as_cameras(cameras)
    pts = np.asarray(points, dtype=np.float64)
    conf = np.asarray(confidence, dtype=np.float64)
    _check(pts, conf, cams, {"cutoff": cutoff, "gate_fraction": gate_fraction, "seeds": seeds,
                             "iterations": iterations, "min_parallax_deg": min_parallax_deg})
    C, F, J = pts.shape[:3]
    if layout is not None and layout.n_joints != J:
        raise InputError(
            f"triangulate_robust: layout '{layout.name}' has {layout.n_joints} joints, "
            f"points have {J}"
        )
    rig = Rig.from_cameras(cams)
    if gate_px is not None:
        if not (np.isfinite(gate_px) and gate_px > 0):
            raise InputError(
                f"triangulate_robust: 'gate_px' must be a positive number, got {gate_px!r}"
            )
        gate = np.full(C, float(gate_px))
    else:
        gate = gate_fraction * rig.image_size
    scale = gate / 4.0 if loss_scale_px is None else np.full(C, float(loss_scale_px))
    mirror = layout.mirror if layout is not None else None

    conf = np.where(np.isfinite(conf), conf, 0.0)
    observed = (conf >= cutoff) & (conf > 0) & np.isfinite(pts).all(axis=-1)
    out = {
        "positions": np.full((F, J, 3), np.nan),
        "reproj": np.full((F, J), np.nan),
        "unc": np.full((F, J), np.nan),
        "reasons": np.zeros((F, J), dtype=np.uint8),
        "used": np.zeros((C, F, J), dtype=bool),
        "swapped": np.zeros((C, F, J), dtype=bool),
        "residual": np.full((C, F, J), np.nan),
    }
    block = max(1, _BLOCK_POINTS // max(J, 1))
    n_workers = min(2, os.cpu_count() or 1) if workers is None else int(workers)
    if n_workers < 1:
        raise InputError(f"triangulate_robust: 'workers' must be >= 1, got {workers!r}")

    def run(start: int) -> int:
        stop = min(F, start + block)
        _block(pts[:, start:stop], conf[:, start:stop], observed[:, start:stop], cams, rig,
               out, slice(start, stop), gate=gate, scale=scale, mirror=mirror, seeds=seeds,
               min_parallax_deg=min_parallax_deg, iterations=iterations, undistort=undistort,
               refine=refine)
        return stop - start

    # Blocks write disjoint frame ranges and numpy releases the GIL in its loops, so threads
    # scale on a multi-core machine and the result does not depend on the number of workers.
    with ThreadPoolExecutor(max_workers=n_workers) as pool:
        for done in pool.map(run, range(0, F, block)):
            if progress is not None:
                progress(done)
    used = out["used"]
    log.debug("robust triangulation: %d of %d joints, %d swapped observations",
              int(np.isfinite(out["positions"][..., 0]).sum()), F * J, int(out["swapped"].sum()))
    return RobustTriangulation(
        positions=out["positions"], n_cameras=used.sum(axis=0), reprojection_px=out["reproj"],
        used=used, uncertainty_m=out["unc"], swapped=out["swapped"], reasons=out["reasons"],
        residual_px=out["residual"], observed=observed,
    )


def _block(pts: np.ndarray, conf: np.ndarray, observed: np.ndarray, cams: list[Camera], rig: Rig,
           out: dict[str, np.ndarray], frames: slice, *, gate: np.ndarray, scale: np.ndarray,
           mirror: Sequence[int] | None, seeds: int, min_parallax_deg: float, iterations: int,
           undistort: bool, refine: bool) -> None:
    """Triangulate frames ``frames`` (all joints) into ``out``."""
    C, Fb, J = observed.shape
    n = Fb * J
    pix = np.where(observed[..., None], pts, np.nan).reshape(C, n, 2)
    valid = observed.reshape(C, n)
    w_conf = np.where(valid, conf.reshape(C, n), 0.0)
    with np.errstate(invalid="ignore"):
        dirs = rays_from_pixels(rig, cams, pix, undistort=undistort)
    dirs = np.where(valid[..., None], dirs, 0.0)
    # Undistortion can fail far outside the image (NaN): such an observation takes no part.
    valid &= np.isfinite(dirs).all(axis=-1)
    dirs = np.nan_to_num(dirs)

    X0, has_pair, support, seeded = best_pair_candidates(
        dirs, w_conf, valid, rig, gate_px=gate, seeds=seeds, min_parallax_deg=min_parallax_deg)
    # Seeds can all be outliers or swapped (likelier the more there are): where the winner
    # explains less than half of the confidence, try again with the next most confident cameras.
    weak = (support < _RETRY_SUPPORT * w_conf.sum(axis=0)) & (valid.sum(axis=0) > seeds)
    if weak.any():
        X1, pair1, support1, _ = best_pair_candidates(
            dirs[:, weak], w_conf[:, weak], valid[:, weak], rig, gate_px=gate, seeds=seeds,
            min_parallax_deg=min_parallax_deg, exclude=seeded[:, weak])
        better = support1 > support[weak]
        X0[weak] = np.where(better[:, None], X1, X0[weak])
        has_pair[weak] |= pair1
    swapped = np.zeros((C, Fb, J), dtype=bool)
    if mirror is not None:
        swapped = detect_swaps(X0.reshape(Fb, J, 3), dirs.reshape(C, Fb, J, 3),
                               valid.reshape(C, Fb, J), rig, mirror, gate_px=gate)
        if swapped.any():
            source = np.broadcast_to(np.arange(J), (C, Fb, J)).copy()
            source[swapped] = np.asarray(mirror)[source[swapped]]

            def exchange(a: np.ndarray) -> np.ndarray:
                shaped = a.reshape((C, Fb, J, *a.shape[2:]))
                idx = source.reshape(source.shape + (1,) * (shaped.ndim - 3))
                return np.take_along_axis(shaped, idx, axis=2).reshape(a.shape)

            pix, dirs = exchange(pix), exchange(dirs)
            valid, w_conf = exchange(valid), exchange(w_conf)

    X, _, solvable = irls(X0, dirs, w_conf, valid, rig, gate_px=gate, scale_px=scale,
                          iterations=iterations)
    err2, _ = angular_error_sq(X, rig.centers[:, None, :], dirs, rig.focal[:, None])
    if refine:
        inl = valid & (err2 < (gate ** 2)[:, None])
        w = np.where(inl, w_conf / (1.0 + err2 / (scale ** 2)[:, None]), 0.0)
        X = lm_refine(X, pix, w, rig)
        err2, _ = angular_error_sq(X, rig.centers[:, None, :], dirs, rig.focal[:, None])
    have = np.isfinite(X[:, 0])
    used = valid & (err2 < (gate ** 2)[:, None]) & have[None, :]

    residual = np.linalg.norm(rig.project(np.nan_to_num(X), distort=undistort) - pix, axis=-1)
    residual = np.where(valid & have[None, :], residual, np.nan)
    n_used = used.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        reproj = np.where(used, residual, 0.0).sum(axis=0) / n_used
    reproj = np.where(have & (n_used > 0), reproj, np.nan)
    unc = uncertainty(X, np.where(used[..., None], dirs, 0.0), used, residual, rig)

    n_valid = valid.sum(axis=0)
    reasons = np.full(n, _OK, dtype=np.uint8)
    missing = ~have
    reasons[missing & (n_valid == 0)] = _NO_VIEWS
    reasons[missing & (n_valid == 1)] = _ONE_VIEW
    several = missing & (n_valid >= 2)
    reasons[several & ~has_pair] = _NO_PARALLAX
    reasons[several & has_pair & ~solvable] = _NO_CONSENSUS
    # Two or more agreeing cameras whose final normal matrix is singular: rays collinear after all.
    reasons[several & has_pair & solvable] = _NO_PARALLAX

    out["positions"][frames] = X.reshape(Fb, J, 3)
    out["reproj"][frames] = reproj.reshape(Fb, J)
    out["unc"][frames] = unc.reshape(Fb, J)
    out["reasons"][frames] = reasons.reshape(Fb, J)
    out["used"][:, frames] = used.reshape(C, Fb, J)
    out["swapped"][:, frames] = swapped
    out["residual"][:, frames] = residual.reshape(C, Fb, J)
