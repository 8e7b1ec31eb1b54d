"""The paper's temporal ground truth (TGT) between frames of fixed-topology meshes.

For frames ``i`` of mesh sequence A and ``j`` of B (Section 5.1, after Huang et al. 2010):

1. align B's frame ``j`` onto A's frame ``i`` with the yaw-only Kabsch over **all vertices**
   (rotation about +Y, full 3D centroid translation — as the paper aligns skeletons,
   :mod:`fvvgraph.detector.matching.align`);
2. ``D_pos(i, j)`` = mean over vertices of ``|a_i - T_ij(b_j)|`` (metres);
3. ``D_vel(i, j)`` = mean over vertices of ``|va_i - R_ij vb_j|`` with the velocity taken from the
   **next** frame, ``v_i = x_{i+1} - x_i`` (metres per frame), rotated by the same alignment.
   The last frame has no next one: it repeats the velocity of the one before
   (``v_{F-1} = v_{F-2}``; a one-frame sequence has zero velocity);
4. ``D(i, j) = 0.5 D_pos + 0.5 D_vel`` (the paper's weights; units mixed as the paper mixes them:
   metres and metres per frame at the clip's fps).

:func:`normalise` divides each clip pair's matrix by its largest ``D`` (the maximum over the frame
pairs compared; or, with ``scope="global"``, by the largest over every pair of the evaluation), so
``GT`` lies in ``[0, 1]`` with 0 for identical frames; :func:`binary_classification` marks
cells with ``GT < 0.3`` as similar (the
paper's and Huang et al.'s threshold). Nothing here is tuned to the detector.

All pairs are computed with matrix products for the yaw and tiled loops for the distances, so
memory stays bounded (``tile_bytes``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TypeVar

import numpy as np

from fvvgraph.errors import InputError

__all__ = [
    "NORMALISATIONS",
    "POSITION_WEIGHT",
    "SIMILAR_BELOW",
    "VELOCITY_WEIGHT",
    "binary_classification",
    "ground_truth_distances",
    "ground_truth_terms",
    "normalise",
    "vertex_velocities",
]

#: Weight of the mean vertex position difference (the paper's 0.5).
POSITION_WEIGHT = 0.5
#: Weight of the mean vertex velocity difference (the paper's 0.5).
VELOCITY_WEIGHT = 0.5
#: Normalised ground truth below this is "similar" (the paper's 0.3, after Huang et al. 2010).
SIMILAR_BELOW = 0.3

#: Valid ``scope`` values of :func:`normalise`.
NORMALISATIONS = ("pair", "global")

_TILE_BYTES = 32 * 2**20

K = TypeVar("K")


def vertex_velocities(meshes: np.ndarray) -> np.ndarray:
    """Per-frame vertex velocity from the next frame.

    Parameters
    ----------
    meshes : (F, V, 3) float, metres

    Returns
    -------
    (F, V, 3) float64, metres per frame: ``v_i = x_{i+1} - x_i``; the last frame repeats the
    previous velocity; a single frame has velocity 0.
    """
    x = _check_meshes(meshes, "meshes")
    v = np.zeros_like(x)
    if x.shape[0] > 1:
        v[:-1] = x[1:] - x[:-1]
        v[-1] = v[-2]
    return v


def _check_meshes(meshes: np.ndarray, name: str) -> np.ndarray:
    x = np.asarray(meshes, dtype=np.float64)
    if x.ndim != 3 or x.shape[2] != 3 or x.shape[0] == 0 or x.shape[1] == 0:
        raise InputError(f"ground truth: {name!r} must be (F, V, 3) with F, V > 0, got {x.shape}")
    if not np.isfinite(x).all():
        raise InputError(f"ground truth: {name!r} must be finite (a mesh has every vertex)")
    return x


def ground_truth_distances(
    a: np.ndarray,
    b: np.ndarray,
    *,
    position_weight: float = POSITION_WEIGHT,
    velocity_weight: float = VELOCITY_WEIGHT,
    tile_bytes: int = _TILE_BYTES,
    progress: Callable[[int], None] | None = None,
) -> np.ndarray:
    """Unnormalised ground truth ``D(i, j)`` between every frame of ``a`` and of ``b``.

    Parameters
    ----------
    a : (Fa, V, 3) float, metres
    b : (Fb, V, 3) float, metres
        Mesh sequences of one fixed topology (same V, vertex k the same point of the body).
    position_weight, velocity_weight : float
        Weights of the two terms (the paper: 0.5 and 0.5).
    tile_bytes : int
        Memory budget of one tile's temporaries.
    progress : callable, optional
        Called with the number of frame pairs just done (``Fa * Fb`` in all).

    Returns
    -------
    (Fa, Fb) float64: ``position_weight * D_pos + velocity_weight * D_vel``
    (:func:`ground_truth_terms`).
    """
    d_pos, d_vel = ground_truth_terms(a, b, tile_bytes=tile_bytes, progress=progress)
    return position_weight * d_pos + velocity_weight * d_vel


def ground_truth_terms(
    a: np.ndarray,
    b: np.ndarray,
    *,
    tile_bytes: int = _TILE_BYTES,
    progress: Callable[[int], None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The two terms of the ground truth between every frame of ``a`` and of ``b``.

    Parameters are those of :func:`ground_truth_distances`.

    Returns
    -------
    D_pos : (Fa, Fb) float64, metres
        Mean vertex position difference after the vertex yaw-Kabsch.
    D_vel : (Fa, Fb) float64, metres per frame
        Mean vertex velocity difference, velocities rotated by the same yaw.
    """
    xa = _check_meshes(a, "a")
    xb = _check_meshes(b, "b")
    if xa.shape[1] != xb.shape[1]:
        raise InputError(
            f"ground truth: meshes must share one topology, got {xa.shape[1]} and "
            f"{xb.shape[1]} vertices"
        )
    va, vb = vertex_velocities(xa), vertex_velocities(xb)
    qa = xa - xa.mean(axis=1, keepdims=True)
    pb = xb - xb.mean(axis=1, keepdims=True)
    # closed-form yaw of every pair (see fvvgraph.detector.matching.align): two matrix products each
    sin_term = qa[..., 0] @ pb[..., 2].T - qa[..., 2] @ pb[..., 0].T
    cos_term = qa[..., 0] @ pb[..., 0].T + qa[..., 2] @ pb[..., 2].T
    yaw = np.arctan2(sin_term, cos_term)
    c, s = np.cos(yaw), np.sin(yaw)
    fa, fb, n_v = xa.shape[0], xb.shape[0], xa.shape[1]
    side = max(1, int(np.sqrt(tile_bytes / (8 * 8 * n_v))))
    d_pos = np.empty((fa, fb))
    d_vel = np.empty((fa, fb))
    for i0 in range(0, fa, side):
        i1 = min(fa, i0 + side)
        for j0 in range(0, fb, side):
            j1 = min(fb, j0 + side)
            cc = c[i0:i1, j0:j1, None]
            ss = s[i0:i1, j0:j1, None]
            d_pos[i0:i1, j0:j1] = _mean_rotated_distance(qa[i0:i1], pb[j0:j1], cc, ss)
            d_vel[i0:i1, j0:j1] = _mean_rotated_distance(va[i0:i1], vb[j0:j1], cc, ss)
            if progress is not None:
                progress((i1 - i0) * (j1 - j0))
    return d_pos, d_vel


def _mean_rotated_distance(
    q: np.ndarray, p: np.ndarray, c: np.ndarray, s: np.ndarray
) -> np.ndarray:
    """``mean_v |q[i, v] - R_y(yaw_ij) p[j, v]|`` for a tile; ``c, s`` are ``(ti, tj, 1)``."""
    qx, qy, qz = q[:, None, :, 0], q[:, None, :, 1], q[:, None, :, 2]
    px, py, pz = p[None, :, :, 0], p[None, :, :, 1], p[None, :, :, 2]
    dx = qx - (c * px + s * pz)
    dz = qz - (c * pz - s * px)
    dy = qy - py
    return np.sqrt(dx * dx + dy * dy + dz * dz).mean(axis=2)


def normalise(
    matrices: Mapping[K, np.ndarray], scope: str = "pair"
) -> tuple[dict[K, np.ndarray], dict[K, float]]:
    """Normalise ground-truth matrices into ``[0, 1]`` by a maximum.

    Parameters
    ----------
    matrices : mapping of key to (Fa, Fb) float
        Unnormalised ground truth of every clip pair compared.
    scope : {'pair', 'global'}
        ``"pair"`` (default): each pair's matrix by the maximum over the frame pairs it compares
        — a pair then lacks similar cells only when none of its frames come within 30 % of its
        own range, which is the pattern of blanks in the paper's Table 1 (two of 21);
        ``"global"``: every matrix by the maximum over all pairs of the evaluation, so 0.3 is one
        distance everywhere (then pairs of different actions mostly have no similar cell).

    Returns
    -------
    normalised : dict of key to (Fa, Fb) float64 in [0, 1]
    scale : dict of key to float
        The divisor of each matrix, in the unit of the inputs.
    """
    if scope not in NORMALISATIONS:
        raise InputError(
            f"ground truth: 'scope' must be one of {list(NORMALISATIONS)}, got {scope!r}"
        )
    if not matrices:
        raise InputError("ground truth: nothing to normalise (no pairs compared)")
    peaks = {k: float(np.nanmax(m)) for k, m in matrices.items()}
    if scope == "global":
        top = max(peaks.values())
        peaks = dict.fromkeys(peaks, top)
    for k, peak in peaks.items():
        if not peak > 0:
            raise InputError(
                f"ground truth: pair {k!r} compares identical frames only; cannot normalise"
            )
    return {k: np.asarray(m, dtype=np.float64) / peaks[k] for k, m in matrices.items()}, peaks


def binary_classification(
    gt: np.ndarray | Sequence[Sequence[float]], threshold: float = SIMILAR_BELOW
) -> np.ndarray:
    """``BC(i, j) = GT(i, j) < threshold`` as a bool matrix (the paper's 0.3)."""
    return np.asarray(gt, dtype=np.float64) < threshold
