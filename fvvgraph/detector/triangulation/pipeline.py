"""A capture folder's takes → 3D clips with their quality summaries (what ``triangulate`` runs).

:func:`triangulate_capture` computes every take before anything is written, so a bad take
leaves no output behind; :func:`write_takes` then writes each clip and summary atomically.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.clip import Clip, save_clip
from fvvgraph.detector.presets import PRESETS, get_preset
from fvvgraph.detector.triangulation.result import METHODS
from fvvgraph.errors import InputError
from fvvgraph.io.capture import Capture, open_capture

__all__ = ["TakeResult", "default_method", "method_cutoff", "triangulate_capture", "write_takes"]

ProgressFactory = Callable[[str, int | None], Any]


@dataclass(frozen=True, eq=False)
class TakeResult:
    """One triangulated take: the clip (fvvgraph's Y-up world) and its quality summary."""

    take: str
    clip: Clip
    summary: Any  # fvvgraph.detector.triangulation.summary.TriangulationSummary


def default_method() -> str:
    """The triangulation method of the ``default`` preset."""
    return get_preset("default").triangulation


def method_cutoff(method: str) -> float:
    """The confidence cutoff of the preset that triangulates with ``method``.

    ``paper`` → the paper preset's 0.5; ``robust`` → the default preset's (lower: robust
    weighting and consensus handle low-confidence joints).
    """
    for name in ("paper", "default"):
        if PRESETS[name].triangulation == method:
            return PRESETS[name].confidence_cutoff
    raise InputError(f"triangulation method: no preset uses {method!r}; methods are "
                     f"{list(METHODS)}")


def _ignore(description: str, total: int | None) -> Any:
    from contextlib import nullcontext

    return nullcontext(lambda n=1: None)


def triangulate_capture(
    capture: Capture | str | os.PathLike[str],
    *,
    method: str | None = None,
    layout: str | None = None,
    fps: float | None = None,
    up: str | None = None,
    max_gap: int = 0,
    lowpass_hz: float | None = None,
    takes: Sequence[str] | None = None,
    refine: bool = False,
    progress: ProgressFactory | None = None,
) -> list[TakeResult]:
    """Triangulate the takes of a capture folder.

    Parameters
    ----------
    capture : Capture or path
        An opened capture or its folder (layout in ``docs/formats.md``).
    method : {'paper', 'robust'}, optional
        Default: :func:`default_method`.
    layout : str, optional
        Keypoint layout where the files cannot tell (default: ``capture.toml``'s, else guessed).
    fps : float, optional
        Frame rate (default: ``capture.toml``'s, else 30).
    up : str, optional
        The calibration world's up axis (default: ``capture.toml``'s, else ``"auto"``).
    max_gap : int, frames
        Fill gaps of at most this many frames (0: none); longer gaps stay missing.
    lowpass_hz : float, optional
        Zero-phase Butterworth low-pass cutoff.
    takes : sequence of str, optional
        Only these takes (default: all).
    refine : bool
        Robust only: Levenberg–Marquardt refinement with the full camera model.
    progress : callable, optional
        ``progress(description, total)`` → context manager yielding ``advance(n)``.
    """
    from fvvgraph.detector.triangulation.smoothing import smooth_clip
    from fvvgraph.detector.triangulation.summary import (
        reprojection_residuals,
        summarize_triangulation,
    )
    from fvvgraph.detector.triangulation.triangulate import triangulate_keypoints
    from fvvgraph.detector.triangulation.world import to_fvvgraph, world_transform

    cap = capture if isinstance(capture, Capture) else open_capture(capture)
    method = method or default_method()
    if method not in METHODS:
        raise InputError(f"triangulation method: expected one of {list(METHODS)}, got {method!r}")
    if max_gap < 0:
        raise InputError(f"max_gap: expected an integer >= 0 frames, got {max_gap}")
    if fps is not None and not (np.isfinite(fps) and fps > 0):
        raise InputError(f"fps: expected a positive number, got {fps}")
    if refine and method != "robust":
        raise InputError(f"refine: only the 'robust' method refines, the method is {method!r}")
    rate = float(fps or cap.fps)
    if lowpass_hz is not None and not (0 < lowpass_hz < rate / 2):
        raise InputError(
            f"--lowpass: expected a cutoff in (0, {rate / 2:g}) Hz at {rate:g} fps, "
            f"got {lowpass_hz}"
        )
    names = list(takes or cap.take_names)
    unknown = [t for t in names if t not in cap.takes]
    if unknown:
        raise InputError(f"{cap.root}: no take {unknown[0]!r}; takes are {cap.take_names}")
    make_progress = progress or _ignore

    results = []
    for take in names:
        with make_progress(f"reading {take}", None) as advance:
            keypoints = cap.read_take(take, layout, progress=advance)
        cameras = cap.cameras.ordered(keypoints.camera_names)
        transform = world_transform(up or cap.up, cameras)
        options: dict[str, Any] = {"cutoff": method_cutoff(method)}
        if method == "robust":
            options.update(layout=keypoints.layout, refine=refine)
        with make_progress(f"triangulating {take}", keypoints.n_frames) as advance:
            if method == "robust":
                options["progress"] = advance
            clip, tri = triangulate_keypoints(keypoints, cap.cameras, method=method, fps=rate,
                                              name=take, **options)
        extras = dict(clip.extras)
        for name in ("uncertainty_m", "reasons"):
            if hasattr(tri, name):
                extras[name] = getattr(tri, name)
        clip = clip.with_(positions=to_fvvgraph(clip.positions, transform), extras=extras,
                          labels=cap.labels.labels_for(take),
                          source=f"{cap.root}: {clip.source}; {transform.describe()}")
        clip = smooth_clip(clip, max_gap=max_gap, cutoff_hz=lowpass_hz)
        residual = None
        if method == "paper":
            residual = reprojection_residuals(tri.positions, keypoints.points, cameras, tri.used,
                                              distort=False)
        summary = summarize_triangulation(
            tri, keypoints.camera_names, keypoints.layout, take=take, method=method, fps=rate,
            residual_px=residual, positions=clip.positions, filled=clip.extras["filled"],
            world=transform,
        )
        results.append(TakeResult(take, clip, summary))
    return results


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_.") or "take"


def write_takes(results: Sequence[TakeResult], out: str | os.PathLike[str]) -> list[Path]:
    """Write ``<take>.npz`` and ``<take>.summary.json`` per result into ``out`` (atomically)."""
    from fvvgraph.detector.triangulation.summary import write_summary

    folder = Path(out)
    written = []
    for result in results:
        base = _safe(result.take)
        written.append(save_clip(result.clip, folder / f"{base}.npz"))
        written.append(write_summary(result.summary, folder / f"{base}.summary.json"))
    return written
