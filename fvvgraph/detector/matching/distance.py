"""The paper's static score: summed joint distance after the best yaw-only alignment.

``S_s(i, j) = sum_k |a[i, k] - T_ij(b[j, k])|`` where ``T_ij`` is the yaw-only Kabsch transform
(:mod:`fvvgraph.detector.matching.align`) carrying frame ``j`` of ``b`` onto frame ``i`` of ``a``.

The yaw of every pair comes from matrix products of the frames' coordinates (the centred cross
sums of the closed form are ``A_x @ B_x.T`` and friends), then the per-joint distances are summed
in tiles small enough to stay within a memory budget; there is no Python loop over frames.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.detector.matching.align import check_translation
from fvvgraph.detector.matching.canonical import (
    DEGENERATE_RATIO,
    MIN_JOINTS,
    CanonicalScorer,
    centre_frames,
)
from fvvgraph.detector.presets import Preset, get_preset
from fvvgraph.errors import InputError

__all__ = [
    "TILE_BYTES",
    "frame_distances",
    "per_joint_mm",
    "prepare_frames",
    "score_tile",
    "tile_side",
]

log = logging.getLogger(__name__)

#: Default memory budget of one tile's temporaries, bytes.
TILE_BYTES = 8 * 2**20
# Temporaries of shape (J, ti, tj) alive at once inside a tile.
_TEMPORARIES = 4


def per_joint_mm(score: np.ndarray | float, n_joints: int) -> np.ndarray:
    """A summed score (metres over ``n_joints`` joints) as mean millimetres per joint."""
    return np.asarray(score, dtype=np.float64) / n_joints * 1000.0


def _positions(x: Clip | np.ndarray, label: str) -> tuple[np.ndarray, str, Any]:
    """``(F, J, 3)`` positions, a name for messages and the layout (None for arrays)."""
    if isinstance(x, Clip):
        pos, where, layout = x.positions, f"clip '{x.name}'", x.layout
    else:
        pos, where, layout = np.asarray(x, dtype=np.float64), f"array '{label}'", None
        if pos.ndim != 3 or pos.shape[2] != 3:
            raise InputError(f"{where}: positions must be (F, J, 3), got {pos.shape}")
    if pos.shape[0] == 0 or pos.shape[1] == 0:
        raise InputError(f"{where}: has no frames or no joints (shape {pos.shape})")
    if np.isnan(pos).all():
        raise InputError(f"{where}: every joint of every frame is missing")
    return pos, where, layout


def _tile(
    a: np.ndarray, va: np.ndarray, b: np.ndarray, vb: np.ndarray, *, floor: bool,
    rescale: bool, complete: bool,
) -> np.ndarray:
    """Scores of one tile: ``a (3, J, ti)``, ``b (3, J, tj)``, masks ``(J, t)`` -> ``(ti, tj)``.

    Cells whose yaw is ill-conditioned
    (:data:`~fvvgraph.detector.matching.canonical.DEGENERATE_RATIO`) get their canonical score:
    rounding could turn their yaw by far more than the tolerance the decisions allow for.
    """
    n_joints = a.shape[1]
    ax, ay, az = a
    bx, by, bz = b
    fa, fb = va.astype(np.float64), vb.astype(np.float64)
    n = fa.T @ fb
    # Sums over the joints valid in both frames, as matrix products over the joint axis.
    sax, say, saz = ax.T @ fb, ay.T @ fb, az.T @ fb
    sbx, sby, sbz = fa.T @ bx, fa.T @ by, fa.T @ bz
    with np.errstate(invalid="ignore", divide="ignore"):
        inv_n = 1.0 / n
        cos_term = ax.T @ bx + az.T @ bz - (sax * sbx + saz * sbz) * inv_n
        sin_term = ax.T @ bz - az.T @ bx - (sax * sbz - saz * sbx) * inv_n
        yaw = np.arctan2(sin_term, cos_term)
        c, s = np.cos(yaw), np.sin(yaw)
        # The moments' magnitude: radii are 0 at missing joints, so this sums over the joints
        # common to both frames.
        magnitude = np.hypot(ax, az).T @ np.hypot(bx, bz)
        degenerate = (magnitude > 0) & (np.hypot(cos_term, sin_term)
                                        <= DEGENERATE_RATIO * magnitude)
        # Translation T = c_a - R c_b of the pair's own centroids (0 when both frames are
        # complete: they were centred beforehand).
        tx = (sax - c * sbx - s * sbz) * inv_n
        tz = (saz + s * sbx - c * sbz) * inv_n
        ty = np.zeros_like(tx) if floor else (say - sby) * inv_n
    ax3, ay3, az3 = ax[:, :, None], ay[:, :, None], az[:, :, None]
    bx3, by3, bz3 = bx[:, None, :], by[:, None, :], bz[:, None, :]
    # dx = ax - (c bx + s bz) - tx ; dz = az - (-s bx + c bz) - tz ; dy = ay - by - ty
    dx = c * bx3
    tmp = s * bz3
    dx += tmp
    np.subtract(ax3, dx, out=dx)
    dz = np.multiply(s, bx3, out=tmp)
    dz -= c * bz3
    dz += az3
    dy = np.subtract(ay3, by3)
    if not complete:
        dx -= tx
        dy -= ty
        dz -= tz
    dx *= dx
    dy *= dy
    dz *= dz
    dx += dy
    dx += dz
    np.sqrt(dx, out=dx)
    if not complete:
        dx *= fa[:, :, None]
        dx *= fb[:, None, :]
    score = dx.sum(axis=0)
    if rescale:
        with np.errstate(invalid="ignore", divide="ignore"):
            score *= n_joints * inv_n
    score[n < MIN_JOINTS] = np.nan
    rows, cols = np.nonzero(degenerate & (n >= MIN_JOINTS))
    if rows.size:
        score[rows, cols] = CanonicalScorer(a, va, b, vb, floor=floor,
                                            rescale=rescale).static(rows, cols)
    return score


def tile_side(n_joints: int, tile_bytes: int = TILE_BYTES) -> int:
    """Side (frames) of the square tiles :func:`frame_distances` scores at once.

    Tiles start at multiples of the side, from frame 0 of both clips.
    """
    return max(1, int(np.sqrt(tile_bytes / (8 * _TEMPORARIES * n_joints))))


def prepare_frames(positions: np.ndarray, alignment: str) -> tuple[np.ndarray, np.ndarray]:
    """The coordinates :func:`frame_distances` scores, and their validity mask.

    Parameters
    ----------
    positions : (F, J, 3) float, metres
    alignment : {'centroid', 'floor'}

    Returns
    -------
    coords : (3, J, F) float64, metres
        Each frame moved by its own centroid (height too for ``"centroid"``); missing joints 0.
        Canonical (:func:`~fvvgraph.detector.matching.canonical.centre_frames`): the same bits on
        every machine.
    valid : (J, F) bool
    """
    floor = check_translation(alignment) == "floor"
    return centre_frames(positions, centre_height=not floor)


def score_tile(
    a: np.ndarray, va: np.ndarray, b: np.ndarray, vb: np.ndarray, *, floor: bool,
    rescale: bool, complete: bool,
) -> np.ndarray:
    """The static scores of a block of frame pairs, as :func:`frame_distances` computes them.

    ``a (3, J, ti)`` and ``b (3, J, tj)`` are slices of :func:`prepare_frames` coordinates,
    ``va``, ``vb`` their masks; ``complete`` only if every frame of both has every joint.
    Returns ``(ti, tj)`` float64, metres summed over joints, NaN below 3 common joints: within
    :func:`~fvvgraph.detector.matching.canonical.score_tolerance` of the canonical scores (BLAS sums
    in an order that depends on the CPU and on the block's shape).
    """
    return _tile(a, va, b, vb, floor=floor, rescale=rescale, complete=complete)


def frame_distances(
    a: Clip | np.ndarray,
    b: Clip | np.ndarray,
    preset: str | Preset = "paper",
    *,
    alignment: str | None = None,
    progress: Callable[[int], None] | None = None,
    tile_bytes: int = TILE_BYTES,
) -> np.ndarray:
    """Static scores ``S_s(i, j)`` of every frame of ``a`` against every frame of ``b``.

    ``S_s(i, j)`` is the summed Euclidean distance, in metres, between the joints of ``a[i]``
    and those of ``b[j]`` carried onto it by the best yaw-only Kabsch transform
    (:func:`fvvgraph.detector.matching.align.yaw_align` with the preset's translation model).

    **Missing joints.** A joint missing (NaN) in either frame of a pair is left out of the
    alignment and of the sum, and with the preset's ``missing_joints="rescale"`` (both built-in
    presets) the sum is scaled by ``J / J_valid`` so that scores stay comparable with complete
    pairs (``"sum"`` leaves it unscaled). A pair with fewer than 3 joints valid in both frames
    is NaN.

    Parameters
    ----------
    a : Clip or (Fa, J, 3) float array, metres
    b : Clip or (Fb, J, 3) float array, metres
        Same joints as ``a`` (same layout for clips). Passing the same object twice computes a
        clip against itself, exactly symmetric, in half the time.
    preset : str or Preset
        Supplies ``alignment`` and ``missing_joints`` (default ``"paper"``).
    alignment : {'centroid', 'floor'}, optional
        Overrides the preset's translation model.
    progress : callable, optional
        Called with the number of frame pairs just scored (``Fa * Fb`` in all).
    tile_bytes : int
        Memory budget of one tile's temporaries (default 8 MiB: about a core's cache).

    Returns
    -------
    (Fa, Fb) float64, metres summed over joints
        NaN for pairs with fewer than 3 joints in common. Within
        :func:`~fvvgraph.detector.matching.canonical.score_tolerance` of the canonical scores
        (:class:`~fvvgraph.detector.matching.canonical.CanonicalScorer`), the last bits depending on
        the machine's BLAS; decisions on these values go through
        :mod:`fvvgraph.detector.matching.decision`.

    Raises
    ------
    InputError
        A clip with no frames, or whose every joint is missing; different joint layouts.
    """
    p = get_preset(preset)
    translation = check_translation(alignment or p.alignment)
    symmetric = a is b
    pa, where_a, layout_a = _positions(a, "a")
    pb, where_b, layout_b = (pa, where_a, layout_a) if symmetric else _positions(b, "b")
    if pa.shape[1] != pb.shape[1]:
        raise InputError(
            f"{where_b}: has {pb.shape[1]} joints but {where_a} has {pa.shape[1]}; "
            "clips compared must share one joint layout"
        )
    if layout_a is not None and layout_b is not None and layout_a.joints != layout_b.joints:
        raise InputError(
            f"{where_b}: layout '{layout_b.name}' differs from {where_a}'s layout "
            f"'{layout_a.name}'; clips compared must share one joint layout"
        )
    floor = translation == "floor"
    ca, ma = centre_frames(pa, centre_height=not floor)
    cb, mb = (ca, ma) if symmetric else centre_frames(pb, centre_height=not floor)
    n_joints, fa, fb = pa.shape[1], pa.shape[0], pb.shape[0]
    side = tile_side(n_joints, tile_bytes)
    out = np.empty((fa, fb))
    rescale = p.missing_joints == "rescale"
    for i0 in range(0, fa, side):
        i1 = min(fa, i0 + side)
        rows_complete = bool(ma[:, i0:i1].all())
        for j0 in range(i0 if symmetric else 0, fb, side):
            j1 = min(fb, j0 + side)
            complete = rows_complete and bool(mb[:, j0:j1].all())
            tile = _tile(ca[:, :, i0:i1], ma[:, i0:i1], cb[:, :, j0:j1], mb[:, j0:j1],
                         floor=floor, rescale=rescale, complete=complete)
            if symmetric and j0 == i0:
                # Keep the upper triangle and mirror it, so the matrix is exactly symmetric.
                tile = np.where(np.triu(np.ones(tile.shape, dtype=bool)), tile, tile.T)
            out[i0:i1, j0:j1] = tile
            if symmetric and j0 != i0:
                out[j0:j1, i0:i1] = tile.T
            if progress is not None:
                progress(tile.size * (2 if symmetric and j0 != i0 else 1))
    log.debug("scored %d x %d frame pairs in tiles of %d", fa, fb, side)
    return out
