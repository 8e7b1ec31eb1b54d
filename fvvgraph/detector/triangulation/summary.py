"""Quality summary of a take's triangulation: per camera, reprojection, failures, bone lengths.

:func:`summarize_triangulation` turns a
:class:`~fvvgraph.detector.triangulation.result.Triangulation` (paper or robust) into a
:class:`TriangulationSummary`, printed with :meth:`~TriangulationSummary.format` and written by
:func:`write_summary` as JSON (``"format": "fvvgraph.triangulation_summary", "version": 1``).

Flagging a camera (the rule, stated in every summary)
    Among cameras with at least :data:`MIN_OBSERVATIONS` observations, and only when there are at
    least three such cameras, a camera is flagged when

    * its **rejection rate** (observations above the confidence cutoff that the method left out)
      exceeds the rig's median rate by more than ``max(0.25, 4 x 1.4826 x MAD)`` of the rates, or
    * its **median reprojection error** over all its observations exceeds
      ``max(3 x the rig's median, the rig's median + 5 px)``.

    The median of all observations (not only inliers) tolerates a minority of bad detections but
    not a wrong calibration, which shifts all of them; the rejection test catches the same camera
    under the robust method, which leaves its observations out. The paper's method rejects
    nothing beyond its confidence cutoff, so only the reprojection test applies to it.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph._io import write_json
from fvvgraph.cameras import Camera
from fvvgraph.detector.triangulation.result import Triangulation
from fvvgraph.skeleton import SkeletonLayout

__all__ = [
    "MIN_OBSERVATIONS",
    "SUMMARY_FORMAT",
    "BoneStats",
    "CameraQuality",
    "TriangulationSummary",
    "reprojection_residuals",
    "summarize_triangulation",
    "write_summary",
]

SUMMARY_FORMAT = "fvvgraph.triangulation_summary"
SUMMARY_VERSION = 1
#: Cameras with fewer observations are reported but neither flagged nor used for the rig medians.
MIN_OBSERVATIONS = 20


@dataclass(frozen=True)
class CameraQuality:
    """How one camera fared: counts of observations and its reprojection errors (pixels)."""

    name: str
    observed: int
    used: int
    swapped: int
    median_px: float | None
    median_used_px: float | None
    flagged: bool = False
    why: str = ""

    @property
    def rejected(self) -> int:
        """Observations above the cutoff that the method left out."""
        return self.observed - self.used

    @property
    def rejection_rate(self) -> float | None:
        """``rejected / observed``, None without observations."""
        return self.rejected / self.observed if self.observed else None


@dataclass(frozen=True)
class BoneStats:
    """Length of one bone over the frames where both its joints exist, metres."""

    name: str
    frames: int
    median_m: float | None
    std_m: float | None

    @property
    def cv(self) -> float | None:
        """Coefficient of variation ``std / median`` (a rigid bone: near 0)."""
        if self.median_m is None or self.std_m is None or self.median_m <= 0:
            return None
        return self.std_m / self.median_m


def _stat(values: np.ndarray, fn: Any) -> float | None:
    values = values[np.isfinite(values)]
    return float(fn(values)) if values.size else None


@dataclass(frozen=True)
class TriangulationSummary:
    """The quality of one take's triangulation (see the module notes for the flagging rule)."""

    take: str
    method: str
    n_frames: int
    n_joints: int
    fps: float
    triangulated: int
    failures: dict[str, int]
    filled: int
    reprojection_px: dict[str, float | None]
    uncertainty_mm: dict[str, float | None] | None
    cameras: tuple[CameraQuality, ...]
    bones: tuple[BoneStats, ...]
    world: dict[str, Any] | None = None
    world_description: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def flagged(self) -> list[str]:
        """Names of the flagged cameras."""
        return [cam.name for cam in self.cameras if cam.flagged]

    @property
    def bone_cv_median(self) -> float | None:
        """Median over bones of the length's coefficient of variation."""
        cvs = np.array([b.cv for b in self.bones if b.cv is not None], dtype=np.float64)
        return float(np.median(cvs)) if cvs.size else None

    def to_dict(self) -> dict[str, Any]:
        """The JSON document written by :func:`write_summary` (NaN written as null)."""
        return {
            "format": SUMMARY_FORMAT,
            "version": SUMMARY_VERSION,
            "take": self.take,
            "method": self.method,
            "frames": self.n_frames,
            "joints": self.n_joints,
            "fps": self.fps,
            "triangulated": self.triangulated,
            "failures": dict(self.failures),
            "filled": self.filled,
            "reprojection_px": dict(self.reprojection_px),
            "uncertainty_mm": None if self.uncertainty_mm is None else dict(self.uncertainty_mm),
            "flag_rule": _RULE,
            "flagged_cameras": self.flagged,
            "cameras": [
                {"name": c.name, "observed": c.observed, "used": c.used, "rejected": c.rejected,
                 "rejection_rate": c.rejection_rate, "swapped": c.swapped,
                 "median_px": c.median_px, "median_used_px": c.median_used_px,
                 "flagged": c.flagged, "why": c.why}
                for c in self.cameras
            ],
            "bones": [{"name": b.name, "frames": b.frames, "median_m": b.median_m,
                       "std_m": b.std_m, "cv": b.cv} for b in self.bones],
            "bone_cv_median": self.bone_cv_median,
            "world": self.world,
            **self.extra,
        }

    def format(self) -> str:
        """A human-readable report of a few dozen lines."""
        total = self.n_frames * self.n_joints
        share = 100.0 * self.triangulated / total if total else 0.0
        lines = [
            f"take '{self.take}': {self.method} triangulation, {self.n_frames} frames x "
            f"{self.n_joints} joints at {self.fps:g} fps",
        ]
        if self.world_description:
            lines.append(f"  world: {self.world_description}")
        missing = ", ".join(f"{k} {v}" for k, v in self.failures.items() if v) or "none"
        lines.append(f"  joints: {self.triangulated} of {total} triangulated ({share:.1f}%); "
                     f"missing: {missing}; filled: {self.filled}")
        rp = self.reprojection_px
        lines.append(f"  reprojection: mean {_fmt(rp['mean'])} px, median {_fmt(rp['median'])} px, "
                     f"95th percentile {_fmt(rp['p95'])} px")
        if self.uncertainty_mm is not None:
            lines.append(f"  uncertainty: median {_fmt(self.uncertainty_mm['median'])} mm, "
                         f"95th percentile {_fmt(self.uncertainty_mm['p95'])} mm")
        width = max([len(c.name) for c in self.cameras] + [6])
        lines.append(f"  {'camera':<{width}}  observed     used  rejected  swapped  "
                     "median px (all / used)")
        for c in self.cameras:
            rate = "-" if c.rejection_rate is None else f"{100 * c.rejection_rate:.1f}%"
            row = (f"  {c.name:<{width}}  {c.observed:8d}  {c.used:7d}  {rate:>8}  {c.swapped:7d}  "
                   f"{_fmt(c.median_px)} / {_fmt(c.median_used_px)}")
            lines.append(row + (f"   <- FLAGGED: {c.why}" if c.flagged else ""))
        flagged = ", ".join(self.flagged) or "none"
        lines.append(f"  flagged cameras: {flagged}")
        cv = self.bone_cv_median
        if cv is not None:
            worst = max((b for b in self.bones if b.cv is not None), key=lambda b: b.cv or 0.0)
            lines.append(
                f"  bone lengths: median variation {100 * cv:.1f}% over {len(self.bones)} bones; "
                f"least steady {worst.name} {100 * (worst.cv or 0.0):.1f}% "
                f"(median {_fmt(worst.median_m, 3)} m, sd {_fmt(worst.std_m, 3)} m)"
            )
        return "\n".join(lines)


_RULE = (
    f"cameras with >= {MIN_OBSERVATIONS} observations, when there are >= 3 such: flagged if the "
    "rejection rate exceeds the rig median by more than max(0.25, 4 x 1.4826 x MAD), or the "
    "median reprojection error over all observations exceeds max(3 x rig median, rig median + 5 px)"
)


def _fmt(value: float | None, digits: int = 1) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def reprojection_residuals(positions: np.ndarray, points: np.ndarray, cameras: Sequence[Camera],
                           observed: np.ndarray, *, distort: bool = True) -> np.ndarray:
    """Pixel distance of every observation to its projected joint.

    Parameters
    ----------
    positions : (F, J, 3) float, metres, calibration world
    points : (C, F, J, 2) float, pixels
    cameras : sequence of Camera, length C
    observed : (C, F, J) bool
        Observations to measure (others come out NaN).
    distort : bool
        Project with lens distortion (compare with raw detections).

    Returns
    -------
    (C, F, J) float, pixels.
    """
    out = np.full(observed.shape, np.nan)
    for c, cam in enumerate(cameras):
        err = np.linalg.norm(cam.project(positions, distort=distort) - points[c], axis=-1)
        out[c] = np.where(observed[c], err, np.nan)
    return out


def _flag(cameras: list[CameraQuality]) -> list[CameraQuality]:
    eligible = [c for c in cameras if c.observed >= MIN_OBSERVATIONS]
    if len(eligible) < 3:
        return cameras
    rates = np.array([c.rejection_rate or 0.0 for c in eligible])
    med = float(np.median(rates))
    spread = max(0.25, 4 * 1.4826 * float(np.median(np.abs(rates - med))))
    errors = np.array([np.nan if c.median_px is None else c.median_px for c in eligible])
    med_err = float(np.nanmedian(errors)) if np.isfinite(errors).any() else float("nan")
    limit_err = max(3 * med_err, med_err + 5.0)
    out = []
    for c in cameras:
        why = []
        if c.observed >= MIN_OBSERVATIONS:
            if (c.rejection_rate or 0.0) > med + spread:
                why.append(f"rejected {100 * (c.rejection_rate or 0.0):.0f}% vs rig median "
                           f"{100 * med:.0f}%")
            if c.median_px is not None and np.isfinite(limit_err) and c.median_px > limit_err:
                why.append(f"median reprojection {c.median_px:.1f} px vs rig median "
                           f"{med_err:.1f} px")
        out.append(CameraQuality(c.name, c.observed, c.used, c.swapped, c.median_px,
                                 c.median_used_px, bool(why), "; ".join(why)))
    return out


def summarize_triangulation(
    triangulation: Triangulation,
    camera_names: Sequence[str],
    layout: SkeletonLayout,
    *,
    take: str,
    method: str,
    fps: float,
    residual_px: np.ndarray | None = None,
    observed: np.ndarray | None = None,
    positions: np.ndarray | None = None,
    filled: np.ndarray | None = None,
    world: Any = None,
) -> TriangulationSummary:
    """Summarise a triangulation.

    Parameters
    ----------
    triangulation : Triangulation
        Paper or robust; a
        :class:`~fvvgraph.detector.triangulation.robust.solve.RobustTriangulation` brings its own
        ``residual_px``, ``observed``, ``swapped``, ``uncertainty_m`` and failure reasons.
    camera_names : sequence of str, length C
    layout : SkeletonLayout
    take, method : str
    fps : float
    residual_px : (C, F, J) float, pixels, optional
        Per-observation reprojection errors (see :func:`reprojection_residuals`); needed for the
        paper's method, taken from the triangulation otherwise.
    observed : (C, F, J) bool, optional
        Observations above the cutoff; defaults to the triangulation's (``used`` for the paper).
    positions : (F, J, 3) float, metres, optional
        Final positions (after gap filling / filtering) for the bone statistics; defaults to the
        triangulation's.
    filled : (F, J) bool, optional
        Joints filled by gap interpolation.
    world : WorldTransform, optional
        The transform to fvvgraph's world, recorded.
    """
    tri = triangulation
    residual = residual_px if residual_px is not None else getattr(tri, "residual_px", None)
    seen = observed if observed is not None else getattr(tri, "observed", tri.used)
    swapped = getattr(tri, "swapped", np.zeros_like(tri.used))
    cams = []
    for c, name in enumerate(camera_names):
        med_all = med_used = None
        if residual is not None:
            med_all = _stat(residual[c][seen[c]], np.median)
            med_used = _stat(residual[c][tri.used[c]], np.median)
        cams.append(CameraQuality(str(name), int(seen[c].sum()), int(tri.used[c].sum()),
                                  int(swapped[c].sum()), med_all, med_used))
    reproj = tri.reprojection_px
    unc = getattr(tri, "uncertainty_m", None)
    pos = tri.positions if positions is None else np.asarray(positions, dtype=np.float64)
    bones = []
    for a, b in layout.bones:
        length = np.linalg.norm(pos[:, a] - pos[:, b], axis=-1)
        ok = np.isfinite(length)
        bones.append(BoneStats(f"{layout.joints[a]}-{layout.joints[b]}", int(ok.sum()),
                               _stat(length, np.median), _stat(length, np.std)))
    return TriangulationSummary(
        take=take,
        method=method,
        n_frames=int(tri.positions.shape[0]),
        n_joints=int(tri.positions.shape[1]),
        fps=float(fps),
        triangulated=int(tri.valid.sum()),
        failures=tri.failures(),
        filled=0 if filled is None else int(np.asarray(filled).sum()),
        reprojection_px={"mean": _stat(reproj, np.mean), "median": _stat(reproj, np.median),
                         "p95": _stat(reproj, lambda v: np.percentile(v, 95))},
        uncertainty_mm=None if unc is None else {
            "median": _stat(unc * 1e3, np.median),
            "p95": _stat(unc * 1e3, lambda v: np.percentile(v, 95))},
        cameras=tuple(_flag(cams)),
        bones=tuple(bones),
        world=None if world is None else world.to_dict(),
        world_description="" if world is None else world.describe(),
    )


def write_summary(summary: TriangulationSummary, path: str | os.PathLike[str]) -> Path:
    """Write ``summary.to_dict()`` as JSON atomically."""
    return write_json(path, summary.to_dict())
