"""Temporal handling of triangulated joints: fill short gaps, zero-phase low-pass filtering.

Two rules keep the data honest:

* Only gaps of at most ``max_gap`` frames *inside* a joint's track are filled (both ends known);
  longer gaps and gaps at the start or end stay NaN — nothing is frozen, zero-filled or
  extrapolated — and every filled value is marked in the returned mask.
* The low-pass filter (Butterworth, run forwards and backwards with
  :func:`scipy.signal.sosfiltfilt`, so it adds no lag) is designed at the clip's real frame rate, so
  a cutoff of 6.5 Hz is 6.5 Hz at 29.97 or 60 fps alike, and runs over each NaN-free stretch of a
  joint separately (a gap is never filtered across).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError

__all__ = ["FILL_METHODS", "fill_gaps", "lowpass", "nan_runs", "smooth_clip"]

#: Valid ``method`` values of :func:`fill_gaps`.
FILL_METHODS = ("cubic", "linear")


def nan_runs(missing: np.ndarray) -> list[tuple[int, int]]:
    """Half-open ``[start, stop)`` runs of True in a 1-D bool array."""
    m = np.concatenate([[False], np.asarray(missing, dtype=bool), [False]])
    edges = np.flatnonzero(m[1:] != m[:-1])
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def _check_positions(positions: np.ndarray, name: str) -> np.ndarray:
    pos = np.array(positions, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[2] != 3:
        raise InputError(f"{name}: 'positions' must be (F, J, 3) metres, got {pos.shape}")
    return pos


def fill_gaps(positions: np.ndarray, max_gap: int, *,
              method: str = "cubic") -> tuple[np.ndarray, np.ndarray]:
    """Interpolate each joint across its interior gaps of at most ``max_gap`` frames.

    Parameters
    ----------
    positions : (F, J, 3) float, metres
        NaN where a joint is missing (a joint is missing when any coordinate is NaN).
    max_gap : int, frames
        Longest gap to fill; 0 fills nothing.
    method : {'cubic', 'linear'}
        ``"cubic"``: a cubic spline through the joint's known frames (linear where the joint has
        fewer than 4 known frames); ``"linear"``: straight lines across the gap.

    Returns
    -------
    positions : (F, J, 3) float, metres
        A new array; known values are unchanged.
    filled : (F, J) bool
        The values that were filled.
    """
    from scipy.interpolate import CubicSpline

    pos = _check_positions(positions, "fill_gaps")
    if int(max_gap) != max_gap or max_gap < 0:
        raise InputError(f"fill_gaps: 'max_gap' must be an integer >= 0 frames, got {max_gap!r}")
    if method not in FILL_METHODS:
        raise InputError(f"fill_gaps: 'method' must be one of {list(FILL_METHODS)}, got {method!r}")
    F, J = pos.shape[:2]
    missing = np.isnan(pos).any(axis=2)
    pos[missing] = np.nan
    filled = np.zeros((F, J), dtype=bool)
    frames = np.arange(F)
    for j in range(J):
        gaps = [(a, b) for a, b in nan_runs(missing[:, j])
                if a > 0 and b < F and b - a <= max_gap]
        if not gaps:
            continue
        known = ~missing[:, j]
        where = np.concatenate([frames[a:b] for a, b in gaps])
        if method == "cubic" and known.sum() >= 4:
            spline = CubicSpline(frames[known], pos[known, j], axis=0)
            pos[where, j] = spline(where)
        else:
            for k in range(3):
                pos[where, j, k] = np.interp(where, frames[known], pos[known, j, k])
        filled[where, j] = True
    return pos, filled


def lowpass(positions: np.ndarray, fps: float, cutoff_hz: float, *, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth low-pass of every joint, over its NaN-free stretches only.

    Parameters
    ----------
    positions : (F, J, 3) float, metres
    fps : float, frames per second
        The clip's real frame rate (29.97 is not 30).
    cutoff_hz : float, Hz
        Cutoff frequency (fractional values honoured), ``0 < cutoff_hz < fps / 2``.
    order : int
        Filter order of the design (the forward-backward pass doubles the attenuation).

    Returns
    -------
    (F, J, 3) float, metres: a new array; NaN stay NaN. Stretches of fewer than 2 frames are
    left as they are; stretches shorter than the filter's padding use the longest padding they
    allow.
    """
    from scipy.signal import butter, sosfiltfilt

    pos = _check_positions(positions, "lowpass")
    if not (np.isfinite(fps) and fps > 0):
        raise InputError(f"lowpass: 'fps' must be a positive number, got {fps!r}")
    nyquist = fps / 2.0
    if not (np.isfinite(cutoff_hz) and 0 < cutoff_hz < nyquist):
        raise InputError(
            f"lowpass: 'cutoff_hz' must be in (0, {nyquist:g}) Hz at {fps:g} fps, got {cutoff_hz!r}"
        )
    if int(order) != order or order < 1:
        raise InputError(f"lowpass: 'order' must be an integer >= 1, got {order!r}")
    sos = butter(int(order), float(cutoff_hz), btype="low", fs=float(fps), output="sos")
    # scipy's own default padding (sosfiltfilt's padlen), shortened for short stretches below
    zeros = min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    default_pad = 3 * (2 * len(sos) + 1 - zeros)
    out = pos.copy()
    missing = np.isnan(pos).any(axis=2)
    F, J = missing.shape
    if not missing.any():  # the common case: one stretch for every joint, filtered at once
        if F >= 2:
            out = sosfiltfilt(sos, pos, axis=0, padlen=min(default_pad, F - 1))
        return out
    for j in range(J):
        for a, b in nan_runs(~missing[:, j]):
            if b - a >= 2:
                out[a:b, j] = sosfiltfilt(sos, pos[a:b, j], axis=0,
                                          padlen=min(default_pad, b - a - 1))
    return out


def smooth_clip(clip: Clip, *, max_gap: int = 0, cutoff_hz: float | None = None,
                method: str = "cubic", order: int = 4) -> Clip:
    """Fill short gaps, then low-pass, a clip at its own frame rate.

    Filled joints get the confidence interpolated linearly between the ends of their gap and are
    marked in the extra ``filled (F, J) bool``. The clip's other extras are kept as they are (a
    filled joint's ``reprojection_px`` stays NaN: it was not observed).
    """
    pos, filled = fill_gaps(clip.positions, max_gap, method=method)
    conf = clip.confidence.copy()
    if filled.any():
        frames = np.arange(clip.n_frames)
        for j in np.flatnonzero(filled.any(axis=0)):
            known = ~np.isnan(clip.positions[:, j, 0])
            conf[filled[:, j], j] = np.interp(frames[filled[:, j]], frames[known], conf[known, j])
    if cutoff_hz is not None:
        pos = lowpass(pos, clip.fps, cutoff_hz, order=order)
    extras = dict(clip.extras)
    extras["filled"] = filled
    notes = [f"filled gaps <= {max_gap} frames ({method})"] if max_gap else []
    if cutoff_hz is not None:
        notes.append(f"low-pass {cutoff_hz:g} Hz (order {order}, zero-phase)")
    source = clip.source + ("; " + ", ".join(notes) if notes else "")
    return replace(clip, positions=pos, confidence=conf, extras=extras, source=source)
