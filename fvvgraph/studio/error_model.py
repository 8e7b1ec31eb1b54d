"""A 2D error model of OpenPose estimated from real detections, and its simulation.

Independent per-camera, per-frame Gaussian noise averages out over fifty cameras, so a detector
evaluated with it looks better than it will be. Real detections err systematically. This module
measures how, on a real capture with several calibrated cameras (the Pose2Sim balancing trial's
shipped OpenPose JSON, or the bundled pose model's keypoints on its videos), and simulates errors
with the same structure.

**Measuring** (:func:`measure_errors`). A camera's detection is compared with the joint
triangulated from the *other* cameras only (leave one camera out, the paper's ray intersection),
reprojected into it: the reference never contains the detection it judges. Each error is divided
by the performer's apparent height in that camera and frame (the extent of the reprojected
reference joints over :data:`~fvvgraph.studio.noise.KEYPOINT_EXTENT_FRACTION`, taken from the
frames that show the whole body and carried to the others by the performer's depth), so it
carries to any rig. Each observation has a *view*: the angle between the performer's facing (the
normal of the hips' line and the spine, from the reference) and the direction to the camera —
``front`` below 60°, ``back`` above 120°, ``side`` between. Measured:

* per joint and view: the bias (median error, image x and y) and the spread (1.4826 × the median
  absolute deviation per coordinate, so gross errors do not inflate it);
* per view: the rate at which a left/right pair of joints is seen the wrong way round (each
  detection closer to its twin's reference than to its own), and the rate of each pair by view
  (confusions differ by pair — on the trial's videos the bundled pose model confused shoulders
  and elbows, never hips or ankles — and a confused limb moves far more than a confused eye);
  how long a confusion lasts: the chance that a pair seen the wrong way round is still so in
  the next frame;
* the correlation of errors along a bone (parent and child joint, same camera and frame), over
  time (lag one frame, same camera and joint) and between cameras (same joint and frame, errors
  expressed in 3D as offsets of the ray at the reference point, pairs of cameras less than 90°
  apart in view).

**Simulating** (:meth:`ErrorModel.sample`). Errors are Gaussian with the measured bias and
spread of the joint and view, correlated along the kinematic tree (``e_child = rho_bone e_parent
+ sqrt(1 - rho_bone²) z``), over time (first-order autoregressive with ``rho_time``) and, between
cameras, through a shared 3D offset of weight ``rho_camera``; left/right pairs are swapped at the
measured rate of their pair and view (of the view, where the pair was seen too seldom), as a
two-state chain over frames that holds a swap with the measured persistence (independent frames
for a model that measured none).

Parameters are written to a versioned JSON file with their provenance
(:func:`write_error_model`, :func:`read_error_model`); the one fitted on the trial ships as
:data:`BUNDLED_ERROR_MODEL`.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph._io import read_json, write_json
from fvvgraph.cameras import Camera
from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout
from fvvgraph.studio.noise import KEYPOINT_EXTENT_FRACTION

__all__ = [
    "BUNDLED_ERROR_MODEL",
    "ERROR_MODEL_FORMAT",
    "VIEWS",
    "ErrorModel",
    "ErrorSample",
    "bundled_error_model",
    "calibrate_error_model",
    "camera_views",
    "compare_with_capture",
    "fit_capture_error_model",
    "fit_error_model",
    "measure_errors",
    "pair_name",
    "read_error_model",
    "simulate_points",
    "simulated_sample",
    "view_of",
    "write_error_model",
]

ERROR_MODEL_FORMAT = "fvvgraph.error_model"
_VERSION = 1
#: Views by the angle between the performer's facing and the direction to the camera.
VIEWS = ("front", "side", "back")
_FRONT_BELOW, _BACK_ABOVE = 60.0, 120.0
#: The model fitted on the Pose2Sim balancing trial's shipped OpenPose JSON.
BUNDLED_ERROR_MODEL = Path(__file__).with_name("error_model.json")
_MAD = 1.4826


def view_of(angle_deg: np.ndarray) -> np.ndarray:
    """View index (0 front, 1 side, 2 back) of angles between facing and camera, degrees."""
    a = np.asarray(angle_deg, dtype=np.float64)
    return np.where(a < _FRONT_BELOW, 0, np.where(a > _BACK_ABOVE, 2, 1))


def _facing(positions: np.ndarray, layout: SkeletonLayout) -> np.ndarray:
    """``(F, 3)`` unit facing of the performer: (left hip − right hip) × (neck − mid-hip)."""
    names = layout.joints
    left, right = positions[:, names.index("LHip")], positions[:, names.index("RHip")]
    neck_name = "Neck" if "Neck" in names else "UpperNeck"
    spine = positions[:, names.index(neck_name)] - 0.5 * (left + right)
    f = np.cross(left - right, spine)
    with np.errstate(invalid="ignore", divide="ignore"):
        return f / np.linalg.norm(f, axis=1, keepdims=True)


def camera_views(positions: np.ndarray, layout: SkeletonLayout, camera: Camera) -> np.ndarray:
    """``(F,)`` view index of ``camera`` on the performer in every frame (-1: unknown)."""
    names = layout.joints
    hips = 0.5 * (positions[:, names.index("LHip")] + positions[:, names.index("RHip")])
    to_camera = camera.center[None] - hips
    to_camera /= np.linalg.norm(to_camera, axis=1, keepdims=True)
    facing = _facing(positions, layout)
    with np.errstate(invalid="ignore"):
        angle = np.degrees(np.arccos(np.clip((facing * to_camera).sum(axis=1), -1, 1)))
    return np.where(np.isfinite(angle), view_of(np.nan_to_num(angle)), -1)


def _apparent_height(pixels: np.ndarray) -> np.ndarray:
    """``(F,)`` apparent stature (pixels) from reprojected joints ``(F, J, 2)``; NaN for a frame
    that gives no scale (fewer than two reference joints, or all at one height): its errors
    are not measured."""
    ys = pixels[..., 1]
    extent = np.full(ys.shape[0], np.nan)
    some = np.isfinite(ys).sum(axis=1) >= 2
    extent[some] = np.nanmax(ys[some], axis=1) - np.nanmin(ys[some], axis=1)
    extent[~(extent > 0)] = np.nan
    return extent / KEYPOINT_EXTENT_FRACTION


#: Frames whose reference holds at least this share of the take's joints set a camera's scale.
_WHOLE_BODY = 0.8


def _steady_height(reference: np.ndarray, camera: Camera,
                   projected: np.ndarray | None = None) -> np.ndarray:
    """``(F,)`` apparent stature (pixels) of the performer in ``camera``, steady over frames.

    The extent of the reprojected joints (:func:`_apparent_height`) is a stature only when the
    whole body is there: a detector that misses the legs in some frames would shrink it there,
    and every error of those frames would grow by the same factor. So the stature times the
    depth — constant for a body of constant size — is taken as the median over the frames that
    hold most joints (:data:`_WHOLE_BODY`), and divided by each frame's depth (of the joints'
    centroid). Frames with no reference joint are NaN; without a whole-body frame, the extent
    of each frame is used as it is. ``projected``: ``camera.project(reference)``, if made."""
    extent = _apparent_height(camera.project(reference) if projected is None else projected)
    present = np.isfinite(reference).all(axis=-1)
    count = present.sum(axis=1)
    centroid = np.where(present[..., None], reference, 0.0).sum(axis=1) / np.maximum(
        count, 1)[:, None]
    depth = np.where(count > 0, centroid @ camera.R[2] + camera.t[2], np.nan)
    whole = (count >= _WHOLE_BODY * max(int(present.any(axis=0).sum()), 1)) & np.isfinite(
        extent) & (depth > 0)
    if not whole.any():
        return extent
    size = float(np.median(extent[whole] * depth[whole]))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(depth > 0, size / depth, np.nan)


@dataclass(frozen=True, eq=False)
class ErrorSample:
    """Relative 2D errors of a capture, cameras-first.

    Parameters
    ----------
    relative : (C, F, J, 2) float
        Detection minus leave-one-out reference, over the apparent height (NaN where unknown).
    swapped : (C, F, J) bool
        The joint's detection is nearer its left/right twin's reference than its own (and the
        twin's nearer this one's); only meaningful for joints with a twin.
    view : (C, F) int
        0 front, 1 side, 2 back, -1 unknown.
    ray_offset : (C, F, J, 3) float
        The error as a 3D offset at the reference point, over the apparent height (for the
        correlation between cameras).
    layout : SkeletonLayout
    """

    relative: np.ndarray
    swapped: np.ndarray
    view: np.ndarray
    ray_offset: np.ndarray
    layout: SkeletonLayout

    def camera_offsets(self) -> np.ndarray:
        """``(C, 2)`` each camera's median error over its joints and frames (swaps left out):
        common to every joint, it is the calibration's error, not the detector's."""
        clean = np.where(self.swapped[..., None], np.nan, self.relative)
        return np.asarray(np.nanmedian(clean.reshape(clean.shape[0], -1, 2), axis=1))


def measure_errors(points: np.ndarray, confidence: np.ndarray, cameras: list[Camera],
                   layout: SkeletonLayout, *, cutoff: float = 0.5,
                   reference: np.ndarray | None = None) -> ErrorSample:
    """Measure relative detection errors against leave-one-camera-out references.

    Parameters
    ----------
    points : (C, F, J, 2) float, pixels
    confidence : (C, F, J) float
    cameras : list of Camera, length C
    layout : SkeletonLayout
        Needs ``LHip``, ``RHip`` and ``Neck`` or ``UpperNeck`` (for the view).
    cutoff : float
        Detections below this confidence are neither judged nor used in a reference.
    reference : (F, J, 3) float, metres, optional
        A known reference (the virtual studio's truth) instead of the leave-one-out triangulation.

    Returns
    -------
    ErrorSample
    """
    from fvvgraph.detector.triangulation.paper import triangulate_points

    C, F, J = points.shape[:3]
    if C < 3 and reference is None:
        raise InputError(f"error model: leave-one-out references need 3 cameras or more, got {C}")
    for name in ("LHip", "RHip"):
        if name not in layout.joints:
            raise InputError(f"error model: layout '{layout.name}' has no {name!r} joint")
    full = (reference if reference is not None else
            triangulate_points(points, confidence, cameras, cutoff=cutoff).positions)
    relative = np.full((C, F, J, 2), np.nan)
    swapped = np.zeros((C, F, J), dtype=bool)
    ray_offset = np.full((C, F, J, 3), np.nan)
    view = np.full((C, F), -1, dtype=np.int64)
    mirror = np.asarray(layout.mirror)
    for c, cam in enumerate(cameras):
        if reference is None:
            others = [k for k in range(C) if k != c]
            ref = triangulate_points(points[others], confidence[others],
                                     [cameras[k] for k in others], cutoff=cutoff).positions
        else:
            ref = reference
        projected = cam.project(ref)
        height = _steady_height(full, cam)
        seen = (confidence[c] >= cutoff) & np.isfinite(points[c]).all(axis=-1)
        err = np.where(seen[..., None], points[c] - projected, np.nan)
        relative[c] = err / height[:, None, None]
        own = np.linalg.norm(err, axis=-1)
        twin = np.linalg.norm(points[c] - projected[:, mirror], axis=-1)
        swapped[c] = (twin < own) & (twin[:, mirror] < own[:, mirror]) & (mirror != np.arange(J))
        view[c] = camera_views(full, layout, cam)
        # the pixel error as an offset at the reference point's depth, in world axes
        depth = (ref @ cam.R.T + cam.t)[..., 2]
        focal = 0.5 * (cam.K[0, 0] + cam.K[1, 1])
        offset_cam = np.concatenate([err * (depth / focal)[..., None], np.zeros((F, J, 1))],
                                    axis=-1)
        ray_offset[c] = (offset_cam @ cam.R) / (height * depth.mean(axis=1) / focal)[:, None,
                                                                                      None]
    return ErrorSample(relative, swapped, view, ray_offset, layout)


def _pearson(x: np.ndarray, y: np.ndarray) -> float | None:
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 20:
        return None
    x, y = x[ok] - x[ok].mean(), y[ok] - y[ok].mean()
    denom = np.sqrt((x * x).sum() * (y * y).sum())
    return float((x * y).sum() / denom) if denom > 0 else None


def _robust_centre(x: np.ndarray) -> np.ndarray:
    """Median-centred values: correlations of errors, not of biases."""
    return x - np.nanmedian(x, axis=1, keepdims=True)


@dataclass(frozen=True)
class ErrorModel:
    """The fitted structure of 2D detection errors (module docstring).

    Parameters
    ----------
    bias : dict joint -> view -> (x, y)
        Median relative error (fraction of the apparent height).
    spread : dict joint -> view -> (x, y)
        Robust standard deviation of the relative error, per coordinate.
    swap_rate : dict view -> float
        Probability that a left/right pair is seen the wrong way round, per pair, camera, frame.
    rho_bone, rho_time, rho_camera : float
        Correlations along a bone, over one frame, and between cameras.
    provenance : dict
        What it was fitted on and how.
    swap_pairs : dict pair -> view -> float
        The swap rate of each left/right pair (named by :func:`pair_name`, ``"LHip|RHip"``) by
        view; pairs it lacks take ``swap_rate``.
    swap_persistence : float, optional
        Probability that a swapped pair is still swapped in the next frame (None: frames drawn
        independently).
    """

    bias: dict[str, dict[str, tuple[float, float]]]
    spread: dict[str, dict[str, tuple[float, float]]]
    swap_rate: dict[str, float]
    rho_bone: float
    rho_time: float
    rho_camera: float
    provenance: dict[str, Any] = field(default_factory=dict)
    swap_pairs: dict[str, dict[str, float]] = field(default_factory=dict)
    swap_persistence: float | None = None

    def pair_rates(self, layout: SkeletonLayout) -> np.ndarray:
        """``(P, 3 views)`` swap rate of each of ``layout``'s left/right pairs."""
        names = layout.joints
        out = np.empty((len(left_right_pairs(layout)), len(VIEWS)))
        for k, (a, b) in enumerate(left_right_pairs(layout)):
            rates = self.swap_pairs.get(pair_name(names[a], names[b]), self.swap_rate)
            out[k] = [rates[v] for v in VIEWS]
        return out

    def _table(self, table: dict[str, dict[str, tuple[float, float]]],
               layout: SkeletonLayout) -> np.ndarray:
        """``(J, 3 views, 2)`` for ``layout``; joints the model lacks take the median joint."""
        known = np.array([[table[j][v] for v in VIEWS] for j in sorted(table)])
        fallback = np.median(known, axis=0)
        out = np.empty((layout.n_joints, len(VIEWS), 2))
        for k, name in enumerate(layout.joints):
            out[k] = [table[name][v] for v in VIEWS] if name in table else fallback
        return out

    def sample(self, view: np.ndarray, height_px: np.ndarray, layout: SkeletonLayout,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Draw errors for ``C`` cameras, ``F`` frames of ``layout``.

        Parameters
        ----------
        view : (C, F) int
            View index per camera and frame (-1 taken as side).
        height_px : (C, F) float
            Apparent height of the performer, pixels.
        layout : SkeletonLayout
        rng : numpy.random.Generator

        Returns
        -------
        errors : (C, F, J, 2) float, pixels
        swap : (C, F, P) bool
            Which of ``layout``'s left/right pairs (:meth:`left_right_pairs`) are swapped.
        """
        C, F = view.shape
        J = layout.n_joints
        v = np.where(view < 0, 1, view)
        bias = self._table(self.bias, layout)[:, v]      # (J, C, F, 2)
        spread = self._table(self.spread, layout)[:, v]
        # unit Gaussian field correlated between cameras (shared part), over time and along bones
        shared = rng.standard_normal((F, J, 2))
        own = rng.standard_normal((C, F, J, 2))
        rc = float(np.clip(self.rho_camera, 0.0, 0.99))
        z = np.sqrt(rc) * shared[None] + np.sqrt(1.0 - rc) * own
        rt = float(np.clip(self.rho_time, 0.0, 0.99))
        for f in range(1, F):
            z[:, f] = rt * z[:, f - 1] + np.sqrt(1.0 - rt * rt) * z[:, f]
        rb = float(np.clip(self.rho_bone, 0.0, 0.99))
        parent = _parents(layout)
        for j in _tree_order(layout):
            if parent[j] >= 0:
                z[:, :, j] = rb * z[:, :, parent[j]] + np.sqrt(1.0 - rb * rb) * z[:, :, j]
        rel = np.moveaxis(bias, 0, 2) + np.moveaxis(spread, 0, 2) * z
        errors = rel * height_px[..., None, None]
        rate = np.moveaxis(self.pair_rates(layout)[:, v], 0, -1)  # (C, F, P)
        draw = rng.random(rate.shape)
        if self.swap_persistence is None:
            return errors, draw < rate
        # A two-state chain per camera and pair whose share of swapped frames stays ``rate``:
        # a swap holds with probability ``hold`` and begins with ``(1 - hold) rate / (1 - rate)``.
        hold = float(np.clip(self.swap_persistence, 0.0, 1.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            begin = np.clip(np.where(rate < 1.0, (1.0 - hold) * rate / (1.0 - rate), 1.0),
                            0.0, 1.0)
        swap = np.empty(rate.shape, dtype=bool)
        swap[:, 0] = draw[:, 0] < rate[:, 0]
        for f in range(1, F):
            swap[:, f] = draw[:, f] < np.where(swap[:, f - 1], hold, begin[:, f])
        return errors, swap

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": ERROR_MODEL_FORMAT, "version": _VERSION,
            "views": {"front": f"< {_FRONT_BELOW:g} deg", "back": f"> {_BACK_ABOVE:g} deg",
                      "side": "between"},
            "bias": {j: {v: list(xy) for v, xy in d.items()} for j, d in self.bias.items()},
            "spread": {j: {v: list(xy) for v, xy in d.items()} for j, d in self.spread.items()},
            "swap_rate": self.swap_rate, "rho_bone": self.rho_bone, "rho_time": self.rho_time,
            "rho_camera": self.rho_camera, "provenance": self.provenance,
            **({"swap_pairs": self.swap_pairs} if self.swap_pairs else {}),
            **({"swap_persistence": self.swap_persistence}
               if self.swap_persistence is not None else {}),
        }


def left_right_pairs(layout: SkeletonLayout) -> list[tuple[int, int]]:
    """``(left, right)`` joint pairs of ``layout`` (its mirror), each once."""
    return [(j, int(m)) for j, m in enumerate(layout.mirror) if m > j]


def pair_name(a: str, b: str) -> str:
    """A left/right pair's name in a model file, its joints sorted: ``"LHip|RHip"``."""
    return "|".join(sorted((a, b)))


def _parents(layout: SkeletonLayout) -> np.ndarray:
    parent = np.full(layout.n_joints, -1)
    for a, b in layout.bones:
        if parent[b] < 0 and b != a:
            parent[b] = a
    return parent


def _tree_order(layout: SkeletonLayout) -> list[int]:
    parent = _parents(layout)
    order: list[int] = []
    placed = np.zeros(layout.n_joints, dtype=bool)
    while len(order) < layout.n_joints:
        progress = False
        for j in range(layout.n_joints):
            if not placed[j] and (parent[j] < 0 or placed[parent[j]]):
                order.append(j)
                placed[j] = True
                progress = True
        if not progress:  # a cycle in the bones: the rest without a parent
            order += [j for j in range(layout.n_joints) if not placed[j]]
            break
    return order


def _time_correlation(sample: ErrorSample) -> float:
    """Lag-one correlation of the median-centred errors (swaps and camera offsets left out)."""
    C, F, J = sample.relative.shape[:3]
    clean = np.where(sample.swapped[..., None], np.nan, sample.relative)
    centred = _robust_centre(clean.reshape(C, F * J, 2)).reshape(C, F, J, 2)
    return _pearson(centred[:, 1:], centred[:, :-1]) or 0.0


def fit_error_model(sample: ErrorSample, provenance: dict[str, Any] | None = None) -> ErrorModel:
    """Fit an :class:`ErrorModel` to measured errors (module docstring)."""
    rel, layout = sample.relative, sample.layout
    C, F, J = rel.shape[:3]
    camera_offsets = sample.camera_offsets()
    rel = rel - camera_offsets[:, None, None, :]
    view = np.broadcast_to(sample.view[..., None], (C, F, J))
    pairs = left_right_pairs(layout)
    paired = np.zeros(J, dtype=bool)
    for a, b in pairs:
        paired[a] = paired[b] = True
    # swaps are their own phenomenon: keep them out of bias and spread
    clean = np.where(sample.swapped[..., None], np.nan, rel)
    bias: dict[str, dict[str, tuple[float, float]]] = {}
    spread: dict[str, dict[str, tuple[float, float]]] = {}
    for j, name in enumerate(layout.joints):
        everywhere = clean[:, :, j].reshape(-1, 2)
        if np.isfinite(everywhere).all(axis=1).sum() < 10:
            continue  # never measured: the model gives it the median joint
        bias[name], spread[name] = {}, {}
        for k, v in enumerate(VIEWS):
            x = clean[:, :, j][view[:, :, j] == k]
            if np.isfinite(x).all(axis=1).sum() < 10:
                x = everywhere  # too few observations in this view: the joint's overall figures
            x = x[np.isfinite(x).all(axis=1)]
            med = np.median(x, axis=0)
            mad = _MAD * np.median(np.abs(x - med), axis=0)
            bias[name][v] = (round(float(med[0]), 6), round(float(med[1]), 6))
            spread[name][v] = (round(float(mad[0]), 6), round(float(mad[1]), 6))
    seen = np.isfinite(rel).all(axis=-1)
    swap_rate = {}
    for k, v in enumerate(VIEWS):
        sel = (view == k) & paired[None, None] & seen
        swap_rate[v] = round(float(sample.swapped[sel].mean()) if sel.any() else 0.0, 6)
    swap_pairs: dict[str, dict[str, float]] = {}
    held, swapped_then = 0, 0
    for a, b in pairs:
        both = seen[..., a] & seen[..., b]  # (C, F): the pair judged in that frame
        pair_swapped = sample.swapped[..., a] & both
        rates = {}
        for k, v in enumerate(VIEWS):
            sel = both & (sample.view == k)
            # too few observations: the view's rate over every pair
            rates[v] = (round(float(pair_swapped[sel].mean()), 6) if sel.sum() >= 10
                        else swap_rate[v])
        swap_pairs[pair_name(layout.joints[a], layout.joints[b])] = rates
        then = pair_swapped[:, :-1] & both[:, 1:]
        swapped_then += int(then.sum())
        held += int((then & pair_swapped[:, 1:]).sum())
    centred = _robust_centre(clean.reshape(C, F * J, 2)).reshape(C, F, J, 2)
    parent = _parents(layout)
    bone = [_pearson(centred[:, :, j], centred[:, :, parent[j]]) for j in range(J)
            if parent[j] >= 0]
    time = _pearson(centred[:, 1:], centred[:, :-1])
    offsets = np.where(sample.swapped[..., None], np.nan, sample.ray_offset)
    camera = []
    for a in range(C):
        for b in range(a + 1, C):
            near = np.abs(sample.view[a] - sample.view[b]) <= 1
            value = _pearson(offsets[a][near], offsets[b][near])
            if value is not None:
                camera.append(value)
    return ErrorModel(
        bias=bias, spread=spread, swap_rate=swap_rate, swap_pairs=swap_pairs,
        # persistence needs swaps seen twice over: with fewer, frames are drawn independently
        swap_persistence=round(held / swapped_then, 6) if swapped_then >= 10 else None,
        rho_bone=round(float(np.median([b for b in bone if b is not None])) if bone else 0.0, 6),
        rho_time=round(time or 0.0, 6),
        rho_camera=round(max(0.0, float(np.median(camera))) if camera else 0.0, 6),
        provenance={**(provenance or {}),
                    "camera_offsets_removed": [[round(float(v), 6) for v in o]
                                               for o in camera_offsets],
                    "views_measured": {v: int((sample.view == k).sum())
                                       for k, v in enumerate(VIEWS)}},
    )


def simulate_points(model: ErrorModel, reference: np.ndarray, cameras: list[Camera],
                    layout: SkeletonLayout, rng: np.random.Generator
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Detections of ``reference (F, J, 3)`` seen by ``cameras`` with the model's errors.

    Returns ``points (C, F, J, 2)`` pixels and the views ``(C, F)``; left/right pairs drawn as
    swapped exchange their detections.
    """
    projected = np.stack([cam.project(reference) for cam in cameras])
    view = np.stack([camera_views(reference, layout, cam) for cam in cameras])
    height = np.stack([_steady_height(reference, cam, p) for cam, p in zip(cameras, projected,
                                                                          strict=True)])
    errors, swap = model.sample(view, np.nan_to_num(height), layout, rng)
    points = projected + errors
    for k, (a, b) in enumerate(left_right_pairs(layout)):
        flip = swap[:, :, k]
        pa, pb = points[:, :, a].copy(), points[:, :, b].copy()
        points[:, :, a] = np.where(flip[..., None], pb, pa)
        points[:, :, b] = np.where(flip[..., None], pa, pb)
    return points, view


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
    real = _joint_view_stats(sample)
    real_time = _time_correlation(sample)
    for r in range(rounds):
        runs = simulated_sample(model, reference, cameras, layout, seeds=range(4 * r, 4 * r + 4),
                                offset=seed, confidence=confidence)
        simulated = _joint_view_stats(runs)
        rho_time = float(np.clip(model.rho_time + real_time - _time_correlation(runs), 0, 0.99))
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


def _joint_view_stats(sample: ErrorSample) -> dict[tuple[str, str], tuple[np.ndarray, float]]:
    """Median ``(2,)`` of the relative errors per joint and view, and the median distance from
    it (at least 30 observations), each camera's common offset removed (as
    :func:`fit_error_model` does)."""
    clean = np.where(sample.swapped[..., None], np.nan, sample.relative)
    clean = clean - sample.camera_offsets()[:, None, None, :]
    view = sample.view
    out = {}
    for j, name in enumerate(sample.layout.joints):
        for k, v in enumerate(VIEWS):
            x = clean[:, :, j][view == k]
            x = x[np.isfinite(x).all(axis=1)]
            if len(x) >= 30:
                med = np.median(x, axis=0)
                out[(name, v)] = (med, float(np.median(np.linalg.norm(x - med, axis=1))))
    return out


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


def write_error_model(model: ErrorModel, path: str | os.PathLike[str]) -> Path:
    """Write ``model`` as versioned JSON (atomically)."""
    return write_json(path, model.to_dict())


def read_error_model(path: str | os.PathLike[str]) -> ErrorModel:
    """Read a model written by :func:`write_error_model` (raises naming the file and field)."""
    doc = read_json(path)
    where = str(path)
    if not isinstance(doc, dict) or doc.get("format") != ERROR_MODEL_FORMAT:
        raise InputError(f"{where}: 'format' must be {ERROR_MODEL_FORMAT!r}")
    if doc.get("version") != _VERSION:
        raise InputError(f"{where}: 'version' must be {_VERSION}, got {doc.get('version')!r}")
    try:
        tables = {key: {j: {v: (float(xy[0]), float(xy[1])) for v, xy in d.items()}
                        for j, d in doc[key].items()} for key in ("bias", "spread")}
        for key, table in tables.items():
            for j, d in table.items():
                if set(d) != set(VIEWS):
                    raise InputError(f"{where}: '{key}.{j}' must have the views {list(VIEWS)}")
        swap = {v: float(doc["swap_rate"][v]) for v in VIEWS}
        rhos = {k: float(doc[k]) for k in ("rho_bone", "rho_time", "rho_camera")}
        # optional: files fitted before per-pair rates and persistence were measured
        swap_pairs = {str(p): {v: float(d[v]) for v in VIEWS}
                      for p, d in doc.get("swap_pairs", {}).items()}
        persistence = doc.get("swap_persistence")
        persistence = None if persistence is None else float(persistence)
        if persistence is not None and not 0.0 <= persistence <= 1.0:
            raise InputError(f"{where}: 'swap_persistence' must be in [0, 1], got {persistence}")
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise InputError(f"{where}: malformed error model ({exc!r})") from None
    return ErrorModel(bias=tables["bias"], spread=tables["spread"], swap_rate=swap,
                      provenance=dict(doc.get("provenance", {})), swap_pairs=swap_pairs,
                      swap_persistence=persistence, **rhos)


@functools.cache
def bundled_error_model() -> ErrorModel:
    """The model fitted on the Pose2Sim balancing trial (shipped with fvvgraph; read once a
    process, as every simulated clip and seed draws from it)."""
    return read_error_model(BUNDLED_ERROR_MODEL)
