"""Robust multi-camera triangulation for one performer seen by many cameras.

The paper's triangulation (:mod:`fvvgraph.detector.triangulation.paper`) intersects every ray above
a confidence cutoff with equal weight, so a single wrong detection drags the joint away. This method
keeps cost nearly linear in the number of cameras C:

1. **Undistort** each observation and cast its ray (the paper's pipeline does not).
2. **Consensus** (:mod:`~fvvgraph.detector.triangulation.robust.consensus`): per joint and frame,
   the pairs of the ``seeds`` most confident cameras with at least ``min_parallax_deg`` between
   their rays propose points; the proposal with the largest robust count of agreeing seed cameras
   (under the fixed gate, ``gate_fraction`` of the image side) wins. ``O(seeds²)`` proposals and
   ``O(C)`` gating per point — no subset enumeration.
3. **Noise-aware gate** (:mod:`~fvvgraph.detector.triangulation.robust.gate`): once every frame has
   its consensus, the take's 2D noise is estimated from the observations' errors (medians), and the
   inlier gate becomes ``5 sigma``, never below the fixed gate nor above ``gate_ceiling_fraction``
   of the image side; every camera within its gate of a point is an inlier. The Cauchy scale grows
   with it (at least ``3 sigma``).
4. **Left/right swaps**: for each left/right joint pair and camera, the two observations are tried
   the other way round against the consensus of the cameras; a camera whose swapped pair fits
   (both within the gate, capped cost halved) is taken as swapped and its observations exchanged
   (``swapped``).
5. **Refinement** (:mod:`~fvvgraph.detector.triangulation.robust.refine`): least squares over the
   inliers with weights ``confidence * (focal / distance)²`` — the ray residual in pixels, so far
   and near cameras count by their real pixel error — then iteratively reweighted (Cauchy) with the
   gate re-applied. Optionally (``refine=True``) Levenberg–Marquardt on the reprojection error with
   the full distorted camera model.
6. **Diagnostics** per joint and frame: cameras used, mean reprojection error (pixels, full camera
   model against the raw observations), an uncertainty (metres, see
   :mod:`~fvvgraph.detector.triangulation.robust.refine`) and, where no point came out, why
   (:data:`REASONS`): no observation, a single camera, no pair of rays with parallax (collinear
   rays), or no two cameras agreeing; per camera the gate used and the noise estimated.

Degenerate input never raises or warns: the point is NaN and its reason counted
(:meth:`RobustTriangulation.failures`).
"""

from __future__ import annotations

import dataclasses
import logging
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from fvvgraph.cameras import Camera, CameraRig
from fvvgraph.detector.triangulation.continuity import exchange_pairs, repair_swaps
from fvvgraph.detector.triangulation.result import Triangulation
from fvvgraph.detector.triangulation.robust.blocks import (
    REASONS,
    Views,
    consensus_block,
    refine_block,
    views,
)
from fvvgraph.detector.triangulation.robust.gate import loss_scale, noise_gate
from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout

__all__ = ["REASONS", "RobustSettings", "RobustTriangulation", "triangulate_robust"]

log = logging.getLogger(__name__)


#: Least accurate point (standard deviation, metres) the left/right continuity judges by.
RELIABLE_M = 0.05
#: Observations per processing block: keeps the (seed pairs x seeds x points) work arrays small.
_BLOCK_POINTS = 1024


@dataclass(frozen=True, eq=False)
class RobustTriangulation(Triangulation):
    """A :class:`~fvvgraph.detector.triangulation.result.Triangulation` with the robust method's
    diagnostics.

    Parameters
    ----------
    positions, n_cameras, reprojection_px, used
        As in :class:`~fvvgraph.detector.triangulation.result.Triangulation`; ``used`` are the
        inliers.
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
    gate_px : (C,) float64, pixels
        The inlier gate each camera's observations had to pass (adapted to the take's noise
        unless a fixed gate was asked for).
    noise_px : (C,) float64, pixels
        Each camera's estimated 2D noise sigma per coordinate
        (:func:`~fvvgraph.detector.triangulation.robust.gate.camera_noise_px`; NaN if it could not
        be).
    """

    uncertainty_m: np.ndarray
    swapped: np.ndarray
    reasons: np.ndarray
    residual_px: np.ndarray
    observed: np.ndarray
    gate_px: np.ndarray
    noise_px: np.ndarray

    def __post_init__(self) -> None:
        super().__post_init__()
        F, J = self.positions.shape[:2]
        C = self.used.shape[0]
        specs = (("uncertainty_m", np.float64, (F, J)), ("swapped", bool, (C, F, J)),
                 ("reasons", np.uint8, (F, J)), ("residual_px", np.float64, (C, F, J)),
                 ("observed", bool, (C, F, J)), ("gate_px", np.float64, (C,)),
                 ("noise_px", np.float64, (C,)))
        for name, dtype, shape in specs:
            arr = np.asarray(getattr(self, name)).astype(dtype)
            if arr.shape != shape:
                raise InputError(f"RobustTriangulation: {name!r} must be {shape}, got {arr.shape}")
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    def failures(self) -> dict[str, int]:
        """Joints without a position, counted by reason (each of :data:`REASONS` but ``ok``)."""
        counts = np.bincount(self.reasons.reshape(-1), minlength=len(REASONS))
        return {name: int(counts[i]) for i, name in enumerate(REASONS) if i != 0}


def _as_cameras(cameras: Sequence[Camera] | Mapping[str, Camera]) -> list[Camera]:
    if isinstance(cameras, Mapping):
        return list(cameras.values())
    return list(cameras)


def _check(points: np.ndarray, confidence: np.ndarray, cams: list[Camera]) -> None:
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


@dataclass(frozen=True)
class RobustSettings:
    """The robust method's parameters, checked once (defaults as measured on real takes).

    Parameters
    ----------
    cutoff : float
        Confidence below which an observation is ignored. Lower than the paper's 0.5 because
        observations are weighted by confidence and outliers are rejected by consensus.
    undistort : bool
        Remove lens distortion before casting rays.
    gate_px : float, optional, pixels
        A fixed inlier gate for every camera. By default the gate adapts to the take's 2D noise
        (:mod:`~fvvgraph.detector.triangulation.robust.gate`), between ``gate_fraction`` and
        ``gate_ceiling_fraction`` of each camera's larger image side.
    gate_fraction : float
        Least gate, as a fraction of the image side (0.02: 41 px at 2048 px); it also gates the
        first consensus.
    gate_ceiling_fraction : float
        Largest adaptive gate, as a fraction of the image side (0.2: 410 px at 2048 px).
    seeds : int
        Number of most confident cameras whose pairs propose points (``seeds (seeds - 1) / 2``
        proposals per joint and frame).
    min_parallax_deg : float, degrees
        Least angle between a proposing pair's rays.
    iterations : int
        Reweighted least-squares passes.
    loss_scale_px : float, optional, pixels
        Cauchy scale of the reweighting; default a quarter of each camera's gate, or three
        times the take's noise if larger
        (:func:`~fvvgraph.detector.triangulation.robust.gate.loss_scale`); with a fixed
        ``gate_px``, a quarter of it.
    refine : bool
        Finish with Levenberg–Marquardt on the reprojection error with the full camera model.
    keep_sides : bool
        With a layout, finish by choosing each left/right pair's sides over the whole take
        (:func:`~fvvgraph.detector.triangulation.continuity.repair_swaps`: legs do not jump to
        the other side between frames, hips and shoulders lie on their own side of the body):
        undoes the frames where most cameras, not just a few, confused the sides.
    """

    cutoff: float = 0.2
    undistort: bool = True
    gate_px: float | None = None
    gate_fraction: float = 0.02
    gate_ceiling_fraction: float = 0.2
    seeds: int = 10
    min_parallax_deg: float = 5.0
    iterations: int = 3
    loss_scale_px: float | None = None
    refine: bool = False
    keep_sides: bool = True

    def __post_init__(self) -> None:
        if not 0.0 <= self.cutoff <= 1.0:
            raise InputError(
                f"triangulate_robust: 'cutoff' must be in [0, 1], got {self.cutoff!r}"
            )
        for key in ("gate_fraction", "gate_ceiling_fraction", "min_parallax_deg"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value > 0):
                raise InputError(
                    f"triangulate_robust: {key!r} must be a positive number, got {value!r}"
                )
        for key, least in (("seeds", 2), ("iterations", 1)):
            value = getattr(self, key)
            if int(value) != value or value < least:
                raise InputError(
                    f"triangulate_robust: {key!r} must be an integer >= {least}, got {value!r}"
                )
        for key in ("gate_px", "loss_scale_px"):
            value = getattr(self, key)
            if value is not None and not (np.isfinite(value) and value > 0):
                raise InputError(
                    f"triangulate_robust: {key!r} must be a positive number, got {value!r}"
                )


def triangulate_robust(
    points: np.ndarray,
    confidence: np.ndarray,
    cameras: Sequence[Camera] | Mapping[str, Camera],
    settings: RobustSettings | None = None,
    *,
    layout: SkeletonLayout | None = None,
    workers: int | None = None,
    progress: Callable[[int], None] | None = None,
    **overrides: Any,
) -> RobustTriangulation:
    """Triangulate every joint and frame robustly (consensus, swap test, weighted IRLS).

    Parameters
    ----------
    points : (C, F, J, 2) float, pixels
        2D joints per camera (raw, distorted pixels); NaN where missing.
    confidence : (C, F, J) float in [0, 1]
        Detector confidence: a weight, and observations below ``cutoff`` are ignored.
    cameras : sequence of Camera (length C) or CameraSet in the order of ``points``
    settings : RobustSettings, optional
        The method's parameters (default :class:`RobustSettings()`).
    layout : SkeletonLayout, optional
        The joints' layout; its left/right twins (:attr:`SkeletonLayout.mirror`) enable the swap
        test. Without it no swap is looked for.
    workers : int, optional
        Threads working on blocks of frames (default: up to 2, the cores of a small machine).
        The result is the same for any number.
    progress : callable, optional
        Called with a number of frames as they progress: half of a block's frames once its
        consensus is found, the rest when it is finished (the calls add up to F).
    **overrides
        Fields of :class:`RobustSettings` to change (``cutoff=0.3``, ``refine=True``, ...).

    Returns
    -------
    RobustTriangulation
        NaN joints carry their reason in ``reasons``; no warning is raised for them.
    """
    try:
        opts = dataclasses.replace(settings or RobustSettings(), **overrides)
    except TypeError:
        known = [f.name for f in dataclasses.fields(RobustSettings)]
        unknown = sorted(set(overrides) - set(known))
        raise InputError(f"triangulate_robust: unknown option(s) {unknown}; expected some of "
                         f"{known}") from None
    cams = _as_cameras(cameras)
    pts = np.asarray(points, dtype=np.float64)
    conf = np.asarray(confidence, dtype=np.float64)
    _check(pts, conf, cams)
    F, J = pts.shape[1:3]
    if layout is not None and layout.n_joints != J:
        raise InputError(
            f"triangulate_robust: layout '{layout.name}' has {layout.n_joints} joints, "
            f"points have {J}"
        )
    rig = CameraRig.from_cameras(cams)
    n_workers = min(2, os.cpu_count() or 1) if workers is None else int(workers)
    if n_workers < 1:
        raise InputError(f"triangulate_robust: 'workers' must be >= 1, got {workers!r}")

    conf = np.where(np.isfinite(conf), conf, 0.0)
    observed = (conf >= opts.cutoff) & (conf > 0) & np.isfinite(pts).all(axis=-1)
    take = _Take(pts, conf, observed, rig, opts, layout.mirror if layout is not None else None)
    starts = range(0, F, take.block)
    # Every block's consensus comes first: the adaptive gate is a statistic of the whole take.
    # Blocks write disjoint frame ranges and numpy releases the GIL in its loops, so threads
    # scale on a multi-core machine and the result does not depend on the number of workers.
    with ThreadPoolExecutor(max_workers=n_workers) as pool:
        for done in pool.map(take.consensus, starts):
            if progress is not None and done:
                progress(done)
        gates = take.gates()
        for done in pool.map(lambda start: take.finish(start, gates), starts):
            if progress is not None:
                progress(done)
    out, used = take.out, take.out["used"]
    log.debug("robust triangulation: %d of %d joints, %d swapped observations, gate %.1f px "
              "(median over cameras)", int(np.isfinite(out["positions"][..., 0]).sum()), F * J,
              int(out["swapped"].sum()), float(np.median(gates.gate)))
    fields = {"positions": out["positions"], "reprojection_px": out["reproj"], "used": used,
              "uncertainty_m": out["unc"], "swapped": out["swapped"], "reasons": out["reasons"],
              "residual_px": out["residual"]}
    if layout is not None and opts.keep_sides:
        fields = _keep_sides(fields, observed, layout)
    return RobustTriangulation(
        n_cameras=fields["used"].sum(axis=0), observed=observed, gate_px=gates.gate,
        noise_px=gates.noise, **fields,
    )


def _keep_sides(fields: dict[str, np.ndarray], observed: np.ndarray,
                layout: SkeletonLayout) -> dict[str, np.ndarray]:
    """The result with the pairs :func:`repair_swaps` finds crossed exchanged, every per-joint
    array with them; a camera that saw both joints of an exchanged pair now counts as having
    seen it the other way round (``swapped`` toggled)."""
    # Judged on points seen by three cameras or more and known to a few centimetres (two rays
    # always meet somewhere; a wide uncertainty is a point as near its twin's place as its own).
    reliable = (fields["used"].sum(axis=0) >= 3) & (fields["uncertainty_m"] < RELIABLE_M)
    positions, repair = repair_swaps(fields["positions"], layout, reliable)
    if not repair.swapped.any():
        return fields
    done = {"positions": positions}
    for name in ("reprojection_px", "uncertainty_m", "reasons"):
        done[name] = exchange_pairs(fields[name], repair)
    for name in ("used", "residual_px", "swapped"):
        done[name] = exchange_pairs(fields[name], repair, frame_axis=1)
    mirror = np.asarray(layout.mirror)
    both = observed & observed[:, :, mirror]
    done["swapped"] = done["swapped"] ^ (both & repair.swapped[None])
    log.debug("robust triangulation: %.2f %% of the pair-frames exchanged to keep the sides",
              100 * repair.fraction)
    return done


@dataclass(frozen=True)
class _Gates:
    """The take's gates, once every consensus is known: per camera ``(C,)`` pixels."""

    gate: np.ndarray
    scale: np.ndarray
    sigma: np.ndarray
    noise: np.ndarray


class _Take:
    """One take's observations and output arrays, worked on a block of frames at a time."""

    def __init__(self, pts: np.ndarray, conf: np.ndarray, observed: np.ndarray, rig: CameraRig,
                 opts: RobustSettings, mirror: Sequence[int] | None) -> None:
        C, F, J = pts.shape[:3]
        self.pts, self.conf, self.observed, self.rig = pts, conf, observed, rig
        self.opts, self.mirror = opts, mirror
        self.block = max(1, _BLOCK_POINTS // max(J, 1))
        self.floor = (np.full(C, float(opts.gate_px)) if opts.gate_px is not None
                      else opts.gate_fraction * rig.image_size)
        self.out = {
            "positions": np.full((F, J, 3), np.nan),
            "has_pair": np.zeros((F, J), dtype=bool),
            "reproj": np.full((F, J), np.nan),
            "unc": np.full((F, J), np.nan),
            "reasons": np.zeros((F, J), dtype=np.uint8),
            "used": np.zeros((C, F, J), dtype=bool),
            "swapped": np.zeros((C, F, J), dtype=bool),
            "residual": np.full((C, F, J), np.nan),
        }

    def _views(self, start: int) -> tuple[slice, Views]:
        frames = slice(start, min(self.pts.shape[1], start + self.block))
        return frames, views(self.pts[:, frames], self.conf[:, frames],
                             self.observed[:, frames], self.rig, undistort=self.opts.undistort)

    def consensus(self, start: int) -> int:
        """Find the block's consensus; returns half its frames (for progress)."""
        frames, v = self._views(start)
        consensus_block(v, self.rig, self.out, frames, gate=self.floor, seeds=self.opts.seeds,
                        min_parallax_deg=self.opts.min_parallax_deg)
        return (frames.stop - frames.start) // 2

    def gates(self) -> _Gates:
        """The gates from every block's consensus residuals."""
        opts, rig = self.opts, self.rig
        ceiling = (self.floor if opts.gate_px is not None
                   else opts.gate_ceiling_fraction * rig.image_size)
        gate, sigma, noise = noise_gate(self.out["residual"], self.floor, ceiling, rig.image_size)
        if opts.loss_scale_px is not None:
            scale = np.full(rig.n_cameras, float(opts.loss_scale_px))
        elif opts.gate_px is None:
            scale = loss_scale(gate, sigma)
        else:
            scale = gate / 4.0
        return _Gates(gate, scale, sigma, noise)

    def finish(self, start: int, gates: _Gates) -> int:
        """Swap test and refinement of the block; returns its remaining frames."""
        frames, v = self._views(start)
        refine_block(v, self.rig, self.out, frames, gate=gates.gate, scale=gates.scale,
                     noise=gates.sigma, mirror=self.mirror, iterations=self.opts.iterations,
                     undistort=self.opts.undistort, refine=self.opts.refine)
        return frames.stop - frames.start - (frames.stop - frames.start) // 2
