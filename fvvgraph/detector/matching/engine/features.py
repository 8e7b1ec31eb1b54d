"""Per-frame features the engine reuses for every pair a clip takes part in.

Everything here is computed once per clip (linear in the footage) and is all the engine needs to
score any pair: the coordinates exactly as
:func:`fvvgraph.detector.matching.distance.frame_distances` prepares them, the joint validity, and
yaw-invariant cylindrical coordinates (each joint's distance from the frame's vertical centroid
axis, and its height) for the tile lower bounds.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.detector.matching.align import check_translation
from fvvgraph.detector.matching.distance import prepare_frames
from fvvgraph.errors import InputError

__all__ = ["FrameFeatures", "frame_features"]


@dataclass(frozen=True, eq=False)
class FrameFeatures:
    """What the engine knows of one clip's frames.

    Parameters
    ----------
    coords : (3, J, F) float64, metres
        :func:`~fvvgraph.detector.matching.distance.prepare_frames` output: each frame moved by its
        own centroid (height too for ``"centroid"`` alignment); missing joints 0.
    valid : (J, F) bool
        Joint present.
    alignment : {'centroid', 'floor'}
    joints : tuple of str
        Joint names (the layout's), to refuse comparing clips with different layouts.

    Attributes
    ----------
    radius : (J, F) float64, metres
        Each joint's horizontal distance from the frame's centroid axis (yaw-invariant).
    radius_norm : (F,) float64, metres
        ``sqrt(sum_j radius**2)`` per frame (bounds the yaw moments, for degeneracy tests).
    coords32 : (3, J, F) float32
        ``coords`` rounded to single precision, for the screen of complete tiles
        (:mod:`fvvgraph.detector.matching.engine.screen`).
    radius32, height32 : (J, F) float32
        ``radius`` and :attr:`height` in single precision, for the screen's lower bounds
        where a temporal window leaves the clip.
    complete : (F,) bool
        Frames with every joint.
    derived : dict
        Arrays derived for one run's parameters, made on first use and kept with the clip
        (:mod:`fvvgraph.detector.matching.engine.bounds`: the window means and pivots, per
        temporal window, and the ranges of frames the block bound has seen).
    """

    coords: np.ndarray
    valid: np.ndarray
    alignment: str
    joints: tuple[str, ...]
    radius: np.ndarray = field(init=False, repr=False)
    coords32: np.ndarray = field(init=False, repr=False)
    radius_norm: np.ndarray = field(init=False, repr=False)
    radius32: np.ndarray = field(init=False, repr=False)
    height32: np.ndarray = field(init=False, repr=False)
    complete: np.ndarray = field(init=False, repr=False)
    derived: dict[Any, Any] = field(init=False, repr=False)
    _missing_before: np.ndarray = field(init=False, repr=False)
    _extent: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        check_translation(self.alignment)
        coords = np.ascontiguousarray(self.coords, dtype=np.float64)
        valid = np.ascontiguousarray(self.valid, dtype=bool)
        if coords.ndim != 3 or coords.shape[0] != 3 or valid.shape != coords.shape[1:]:
            raise InputError(
                f"FrameFeatures: coords must be (3, J, F) and valid (J, F), got {coords.shape} "
                f"and {valid.shape}"
            )
        if len(self.joints) != coords.shape[1]:
            raise InputError(
                f"FrameFeatures: {len(self.joints)} joint names for {coords.shape[1]} joints"
            )
        radius = np.hypot(coords[0], coords[2])
        complete = valid.all(axis=0)
        coords32 = coords.astype(np.float32)
        radius_norm = np.sqrt((radius**2).sum(axis=0))
        radius32 = radius.astype(np.float32)
        height32 = np.ascontiguousarray(coords32[1])
        for arr in (coords, valid, radius, complete, coords32, radius_norm, radius32, height32):
            arr.flags.writeable = False
        object.__setattr__(self, "radius32", radius32)
        object.__setattr__(self, "height32", height32)
        object.__setattr__(self, "radius_norm", radius_norm)
        object.__setattr__(self, "coords32", coords32)
        object.__setattr__(self, "coords", coords)
        object.__setattr__(self, "valid", valid)
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "complete", complete)
        object.__setattr__(self, "derived", {})
        object.__setattr__(self, "_missing_before",
                           np.concatenate([[0], np.cumsum(~complete)]).astype(np.int64))
        norms = np.sqrt((coords**2).sum(axis=0)).sum(axis=0)
        object.__setattr__(self, "_extent", float(norms.max()) if norms.size else 0.0)
        object.__setattr__(self, "joints", tuple(self.joints))

    @property
    def n_joints(self) -> int:
        return int(self.coords.shape[1])

    @property
    def n_frames(self) -> int:
        return int(self.coords.shape[2])

    @property
    def height(self) -> np.ndarray:
        """``(J, F)`` metres: the joint's height (relative to the centroid for ``"centroid"``)."""
        return np.asarray(self.coords[1])

    @functools.cached_property
    def chunks(self) -> tuple[np.ndarray, ...]:
        """The frames laid out by column chunks for the screen's kernel ``block32`` (made on
        first use): ``(chunks, J, SCREEN_CHUNK)`` x and z in double, x, y, z in single, and
        ``(chunks, SCREEN_CHUNK)`` radius norms; zero padded (a padded column scores finite
        garbage that is never stored)."""
        x64, z64 = (self._by_chunks(self.coords[k]) for k in (0, 2))
        x32, y32, z32 = (self._by_chunks(self.coords32[k]) for k in range(3))
        norm = self._by_chunks(self.radius_norm[None, :])[:, 0]
        out = (x64, z64, x32, y32, z32, np.ascontiguousarray(norm))
        for arr in out:
            arr.flags.writeable = False
        return out

    def _by_chunks(self, values: np.ndarray) -> np.ndarray:
        """``(J, F)`` values as ``(chunks, J, SCREEN_CHUNK)``, zero padded."""
        from fvvgraph.detector.matching.engine.screen_layout import SCREEN_CHUNK

        width = -(-self.n_frames // SCREEN_CHUNK) * SCREEN_CHUNK
        padded = np.zeros((values.shape[0], width), values.dtype)
        padded[:, :self.n_frames] = values
        return np.ascontiguousarray(
            padded.reshape(values.shape[0], -1, SCREEN_CHUNK).transpose(1, 0, 2))

    def all_complete(self, start: int, stop: int) -> bool:
        """Whether every frame of ``[start, stop)`` has every joint (O(1): tiles ask often)."""
        return bool(self._missing_before[stop] == self._missing_before[start])

    def extent(self) -> float:
        """Largest ``sum_j |p_j|`` over frames (metres): the scale of rounding errors."""
        return self._extent


def frame_features(clip: Clip | np.ndarray, alignment: str = "centroid",
                   joints: tuple[str, ...] | None = None) -> FrameFeatures:
    """Features of a clip (or of ``(F, J, 3)`` positions in metres).

    ``joints`` names the joints of a bare array (default ``j0 … j{J-1}``); a clip brings its
    layout's. A clip with no frames or with every joint missing is refused, as by
    :func:`~fvvgraph.detector.matching.distance.frame_distances`.
    """
    if isinstance(clip, Clip):
        pos, where, names = clip.positions, f"clip '{clip.name}'", clip.layout.joints
    else:
        pos = np.asarray(clip, dtype=np.float64)
        where = "positions"
        if pos.ndim != 3 or pos.shape[2] != 3:
            raise InputError(f"{where}: must be (F, J, 3), got {pos.shape}")
        names = joints if joints is not None else tuple(f"j{k}" for k in range(pos.shape[1]))
    if pos.shape[0] == 0 or pos.shape[1] == 0:
        raise InputError(f"{where}: has no frames or no joints (shape {pos.shape})")
    if np.isnan(pos).all():
        raise InputError(f"{where}: every joint of every frame is missing")
    coords, valid = prepare_frames(pos, alignment)
    return FrameFeatures(coords, valid, alignment, tuple(names))
