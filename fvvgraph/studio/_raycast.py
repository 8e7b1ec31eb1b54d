"""Ray–triangle intersection (Möller–Trumbore), vectorised over rays and triangles.

trimesh's own ray module needs ``rtree`` or ``embree`` for its triangle tree; the avatar is a
few thousand triangles split into convex body pieces, so culling by piece bounding spheres and
testing the survivors exhaustively is fast enough and needs nothing more than numpy.
"""

from __future__ import annotations

import numpy as np

__all__ = ["first_hit", "segment_sphere_overlap"]

_EPS = 1e-12
_CHUNK = 1 << 21  # ray x triangle tests per block: bounds peak memory to ~100 MB


def first_hit(
    origins: np.ndarray, directions: np.ndarray, triangles: np.ndarray, t_min: float = 0.0
) -> np.ndarray:
    """Smallest ray parameter ``t > t_min`` at which each ray meets a triangle.

    Parameters
    ----------
    origins : (R, 3) float, metres
    directions : (R, 3) float, metres
        Not normalised: ``t`` is in units of each direction's length, so with
        ``directions = end - origin`` a hit on the segment has ``0 < t <= 1``.
    triangles : (T, 3, 3) float, metres
        Triangle corners.
    t_min : float
        Hits at ``t <= t_min`` are ignored.

    Returns
    -------
    (R,) float64: ``inf`` where a ray meets no triangle.
    """
    o = np.asarray(origins, dtype=np.float64)
    d = np.asarray(directions, dtype=np.float64)
    tri = np.asarray(triangles, dtype=np.float64)
    best = np.full(o.shape[0], np.inf)
    if o.shape[0] == 0 or tri.shape[0] == 0:
        return best
    v0 = tri[:, 0]
    e1 = tri[:, 1] - v0
    e2 = tri[:, 2] - v0
    step = max(1, _CHUNK // tri.shape[0])
    for start in range(0, o.shape[0], step):
        oo = o[start : start + step, None, :]
        dd = d[start : start + step, None, :]
        p = np.cross(dd, e2[None])
        det = np.einsum("rtk,tk->rt", p, e1)
        ok = np.abs(det) > _EPS
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = oo - v0[None]
        u = np.einsum("rtk,rtk->rt", s, p) * inv
        q = np.cross(s, e1[None])
        v = np.einsum("rtk,rtk->rt", dd, q) * inv
        t = np.einsum("rtk,tk->rt", q, e2) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > t_min)
        t = np.where(hit, t, np.inf)
        best[start : start + step] = t.min(axis=1)
    return best


def segment_sphere_overlap(
    starts: np.ndarray, ends: np.ndarray, center: np.ndarray, radius: float
) -> np.ndarray:
    """``(R,) bool``: whether each segment ``starts[r] → ends[r]`` comes within ``radius`` of
    ``center`` (all in metres)."""
    d = ends - starts
    length2 = np.einsum("rk,rk->r", d, d)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.clip(np.einsum("rk,rk->r", center - starts, d) / length2, 0.0, 1.0)
    s = np.where(length2 > 0, s, 0.0)
    closest = starts + s[:, None] * d
    return np.einsum("rk,rk->r", closest - center, closest - center) <= radius * radius
