"""What a triangulation returns, whichever method made it, and the checks on its inputs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fvvgraph.errors import InputError

__all__ = ["METHODS", "Triangulation", "check_inputs"]

#: Triangulation methods: the paper's ray intersection and the robust consensus.
METHODS = ("paper", "robust")


@dataclass(frozen=True, eq=False)
class Triangulation:
    """3D joints triangulated from several cameras, with per-joint diagnostics.

    Parameters
    ----------
    positions : (F, J, 3) float64, metres
        NaN where not triangulated.
    n_cameras : (F, J) int
        Cameras (rays) used for each joint, whether or not they gave a point.
    reprojection_px : (F, J) float64, pixels
        Mean reprojection error over the cameras used; NaN where no point.
    used : (C, F, J) bool
        Which observations were used.
    """

    positions: np.ndarray
    n_cameras: np.ndarray
    reprojection_px: np.ndarray
    used: np.ndarray

    def __post_init__(self) -> None:
        pos = np.asarray(self.positions, dtype=np.float64)
        if pos.ndim != 3 or pos.shape[2] != 3:
            raise InputError(f"Triangulation: 'positions' must be (F, J, 3), got {pos.shape}")
        n_cam = np.asarray(self.n_cameras).astype(np.int64)
        reproj = np.asarray(self.reprojection_px, dtype=np.float64)
        used = np.asarray(self.used, dtype=bool)
        for name, arr in (("n_cameras", n_cam), ("reprojection_px", reproj)):
            if arr.shape != pos.shape[:2]:
                raise InputError(
                    f"Triangulation: {name!r} must be {pos.shape[:2]}, got {arr.shape}"
                )
        if used.ndim != 3 or used.shape[1:] != pos.shape[:2]:
            raise InputError(
                f"Triangulation: 'used' must be (C, {pos.shape[0]}, {pos.shape[1]}), "
                f"got {used.shape}"
            )
        for name, arr in (("positions", pos), ("n_cameras", n_cam),
                          ("reprojection_px", reproj), ("used", used)):
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    @property
    def valid(self) -> np.ndarray:
        """``(F, J) bool``: joints with a position."""
        return ~np.isnan(self.positions[..., 0])

    def failures(self) -> dict[str, int]:
        """Why joints are missing: ``{"too_few_cameras": n, "degenerate_rays": m}``."""
        missing = ~self.valid
        few = missing & (self.n_cameras < 2)
        return {
            "too_few_cameras": int(few.sum()),
            "degenerate_rays": int((missing & ~few).sum()),
        }


def check_inputs(points: np.ndarray, confidence: np.ndarray, n_cameras: int,
                 cutoff: float) -> None:
    """Raise naming the argument unless ``points (C, F, J, 2)``, ``confidence (C, F, J)`` and
    ``cutoff`` in [0, 1] fit ``n_cameras`` cameras."""
    if points.ndim != 4 or points.shape[3] != 2:
        raise InputError(f"triangulate: 'points' must be (C, F, J, 2) pixels, got {points.shape}")
    if confidence.shape != points.shape[:3]:
        raise InputError(
            f"triangulate: 'confidence' must be (C, F, J) = {points.shape[:3]}, "
            f"got {confidence.shape}"
        )
    if n_cameras != points.shape[0]:
        raise InputError(
            f"triangulate: {points.shape[0]} views of points but {n_cameras} cameras"
        )
    if not (0.0 <= cutoff <= 1.0):
        raise InputError(f"triangulate: 'cutoff' must be in [0, 1], got {cutoff!r}")
