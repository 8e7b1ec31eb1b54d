"""From a calibration's world frame to fvvgraph's (metres, right-handed, **Y up**).

Calibrations come in whatever frame the studio chose: Qualisys and Pose2Sim are Z up, others Y up
or arbitrary. Triangulation works in the calibration's world; :func:`world_transform` then gives
the proper rotation that brings that world's up axis to +Y, applied with :func:`to_fvvgraph`.

Named axes (``"x"``, ``"-z"`` …) use the *cyclic* axis permutation that brings the axis to +Y, so
``"z"`` maps ``(x, y, z) -> (y, z, x)`` — the TRC/OpenSim convention for a Z-up lab. A negative axis
is its positive twin followed by a half turn about the new X axis.

``"auto"`` estimates up from the cameras: image rows run downwards, so up is minus the mean of the
cameras' image-down axes in the world, ``-mean_c(R_cᵀ [0, 1, 0])`` (cameras are mounted upright,
whatever their height and tilt). When that estimate lies within 15° of a world axis it snaps to the
axis (so a Z-up Qualisys world gives exactly the TRC axes); otherwise the minimal rotation taking
the estimate to +Y is used.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from fvvgraph.cameras import Camera
from fvvgraph.conventions import UP_CHOICES
from fvvgraph.errors import InputError

__all__ = ["SNAP_DEGREES", "UP_CHOICES", "WorldTransform", "estimate_up", "to_fvvgraph",
           "world_transform"]

#: An estimated up within this angle of a world axis snaps to it.
SNAP_DEGREES = 15.0

_CYCLIC = {
    "x": np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),  # (z, x, y)
    "y": np.eye(3),
    "z": np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]),  # (y, z, x)
}
_HALF_TURN_X = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True, eq=False)
class WorldTransform:
    """A rotation from a calibration world to fvvgraph's Y-up world.

    Parameters
    ----------
    matrix : (3, 3) float
        Proper rotation: ``p_fvvgraph = matrix @ p_calibration``.
    up : str
        The axis taken as up (``"z"``, ``"-y"`` …), or ``"estimated"`` when no axis was near.
    requested : str
        What was asked (one of :data:`UP_CHOICES`).
    estimate : (3,) float or None
        The camera-based up estimate (unit vector, calibration world) when ``requested`` is
        ``"auto"``.
    """

    matrix: np.ndarray
    up: str
    requested: str
    estimate: np.ndarray | None = None

    def describe(self) -> str:
        """One line for a clip's ``source`` and the triangulation summary."""
        rows = ", ".join(_row_name(row) for row in self.matrix)
        how = f"up {self.requested}" if self.requested != "auto" else f"up auto -> {self.up}"
        if self.estimate is not None:
            how += " (cameras' up " + ", ".join(f"{v:+.3f}" for v in self.estimate) + ")"
        return f"{how}; (X, Y, Z) = ({rows}) of the calibration world"

    def to_dict(self) -> dict[str, object]:
        """JSON-ready record."""
        return {
            "requested": self.requested,
            "up": self.up,
            "matrix": self.matrix.tolist(),
            "estimate": None if self.estimate is None else self.estimate.tolist(),
        }


def _row_name(row: np.ndarray) -> str:
    k = int(np.argmax(np.abs(row)))
    if np.isclose(abs(row[k]), 1.0) and np.allclose(np.delete(row, k), 0.0):
        return ("-" if row[k] < 0 else "") + "xyz"[k]
    return "[" + " ".join(f"{v:+.3f}" for v in row) + "]"


def estimate_up(cameras: Iterable[Camera]) -> np.ndarray:
    """The world's up direction seen by upright cameras: ``-mean(R.T @ [0, 1, 0])``, unit.

    Raises :class:`InputError` when the cameras' down axes cancel out (no consistent up).
    """
    downs = np.array([cam.R.T @ np.array([0.0, 1.0, 0.0]) for cam in cameras])
    if downs.size == 0:
        raise InputError("world up: no cameras to estimate it from")
    up = -downs.mean(axis=0)
    norm = float(np.linalg.norm(up))
    if norm < 1e-6:
        raise InputError(
            "world up: the cameras' image-down axes cancel out, so 'auto' cannot tell up; "
            f"give it explicitly, one of {list(UP_CHOICES[1:])}"
        )
    return up / norm


def _axis_matrix(axis: str) -> np.ndarray:
    base = _CYCLIC[axis.lstrip("-")]
    return _HALF_TURN_X @ base if axis.startswith("-") else base.copy()


def _minimal_rotation(u: np.ndarray) -> np.ndarray:
    """The rotation of least angle taking unit ``u`` to +Y (Rodrigues)."""
    y = np.array([0.0, 1.0, 0.0])
    axis = np.cross(u, y)
    s, c = float(np.linalg.norm(axis)), float(u @ y)
    if s < 1e-12:
        return np.eye(3) if c > 0 else _HALF_TURN_X.copy()
    k = axis / s
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * kx + (1.0 - c) * (kx @ kx)


def world_transform(up: str, cameras: Iterable[Camera] = ()) -> WorldTransform:
    """The rotation taking the calibration world (whose up is ``up``) to fvvgraph's Y-up world.

    Parameters
    ----------
    up : {'auto', 'x', 'y', 'z', '-x', '-y', '-z'}
        The calibration world's up axis; ``"auto"`` estimates it from ``cameras``.
    cameras : iterable of Camera
        Needed for ``"auto"`` only.
    """
    key = str(up).strip().lower()
    if key not in UP_CHOICES:
        raise InputError(f"up: expected one of {list(UP_CHOICES)}, got {up!r}")
    if key != "auto":
        return WorldTransform(_axis_matrix(key), key, key)
    estimate = estimate_up(cameras)
    k = int(np.argmax(np.abs(estimate)))
    angle = np.degrees(np.arccos(min(1.0, abs(float(estimate[k])))))
    if angle <= SNAP_DEGREES:
        axis = ("-" if estimate[k] < 0 else "") + "xyz"[k]
        return WorldTransform(_axis_matrix(axis), axis, "auto", estimate)
    return WorldTransform(_minimal_rotation(estimate), "estimated", "auto", estimate)


def to_fvvgraph(positions: np.ndarray, transform: WorldTransform) -> np.ndarray:
    """Apply ``transform`` to ``positions (..., 3)`` metres (NaN stays NaN)."""
    return np.asarray(positions, dtype=np.float64) @ transform.matrix.T
