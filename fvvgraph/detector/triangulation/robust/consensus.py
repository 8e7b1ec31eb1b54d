"""Camera-pair consensus for robust triangulation: candidates, gating and left/right swaps.

The robust triangulation (:mod:`fvvgraph.detector.triangulation.robust.solve`) works on
*observations*: one per camera and point (a point is one joint in one frame), each an undistorted
viewing ray with a confidence. This module holds the consensus steps that decide which observations
agree:

1. For every point, the ``K`` most confident cameras give ``K (K - 1) / 2`` ray pairs; each pair
   with enough parallax proposes the midpoint of its rays' closest approach (O(K²) per point
   whatever the number of cameras, never a subset enumeration).
2. Each proposal is scored by a truncated-quadratic robust count over those ``K`` cameras
   (``conf * max(0, 1 - (e / gate)²)``, ``e`` the angular error in pixels), and the best proposal
   decides the inliers among *all* cameras: observations within ``gate`` pixels.
3. For each left/right joint pair, each camera's two observations are tried swapped: if both
   swapped observations agree with the consensus of the cameras and the pair's capped cost falls
   below half the unswapped cost, the camera is taken to have confused the sides.

Errors are measured along the ray (:mod:`~fvvgraph.detector.triangulation.robust.rays`). """

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations
from typing import cast

import numpy as np

from fvvgraph.cameras import CameraRig
from fvvgraph.detector.triangulation.robust.rays import dot_centers, ray_errors_sq

__all__ = ["SWAP_MARGIN", "best_pair_candidates", "detect_swaps"]

#: Least fall of a swap's cost, in noise variances (px²), for a camera to count as swapped.
SWAP_MARGIN = 8.0


def _basis_table(directions: np.ndarray, origins: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per observation an orthonormal frame ``(e1, e2, d)`` as a matmul-ready table.

    Returns ``table (N, 3, 3C)`` and ``offset (N, 3C)`` such that ``X @ table - offset`` gives, for
    each camera, the point's coordinates ``(e1·v, e2·v, d·v)`` with ``v = X - o``: two
    perpendicular components and the distance along the ray, for all cameras in one batched
    matrix product (far faster than broadcasting ``v``).
    """
    d = directions
    helper = np.zeros_like(d)
    use_x = np.abs(d[..., 0]) < 0.9
    helper[..., 0] = use_x
    helper[..., 1] = ~use_x
    e1 = np.cross(helper, d)
    e1 /= np.maximum(np.linalg.norm(e1, axis=-1, keepdims=True), np.finfo(e1.dtype).tiny)
    e2 = np.cross(d, e1)
    basis = np.stack([e1, e2, d], axis=2)  # (C, N, 3 rows, 3)
    C, N = d.shape[:2]
    table = basis.transpose(1, 3, 0, 2).reshape(N, 3, 3 * C)
    offset = np.einsum("cnix,cnx->nci", basis, origins).reshape(N, 3 * C)
    return table, offset


def _errors_sq(points: np.ndarray, table: np.ndarray, offset: np.ndarray,
               focal2: np.ndarray) -> np.ndarray:
    """``(N, M, C)`` squared ray errors in pixels of ``points (N, M, 3)`` (inf behind a camera)."""
    N, M = points.shape[:2]
    r = (np.matmul(points, table) - offset[:, None, :]).reshape(N, M, -1, 3)
    along = r[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        err2 = focal2[:, None, :] * (r[..., 0] ** 2 + r[..., 1] ** 2) / (along * along)
    return np.where(along > 0, err2, np.inf)


def best_pair_candidates(
    directions: np.ndarray,
    confidence: np.ndarray,
    valid: np.ndarray,
    rig: CameraRig,
    *,
    gate_px: np.ndarray,
    seeds: int,
    min_parallax_deg: float,
    finalists: int = 3,
    exclude: np.ndarray | None = None,
    dir_dot_center: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The best two-ray proposal per point among the ``seeds`` most confident cameras' pairs.

    Parameters
    ----------
    directions : (C, N, 3) float
        Unit observed rays (zeros where not valid).
    confidence : (C, N) float in [0, 1]
    valid : (C, N) bool
        Observations taking part.
    rig : CameraRig
    gate_px : (C,) float, pixels
        Inlier gate per camera.
    seeds : int
        Number K of cameras whose pairs propose points.
    min_parallax_deg : float
        Pairs whose rays meet at a smaller angle propose nothing.
    finalists : int
        The proposals with the best seed scores are scored again over all C cameras, and the
        best of those wins (guards against seeds dominated by outliers).
    exclude : (C, N) bool, optional
        Cameras not to use as seeds (a second try with other seeds).
    dir_dot_center : (C, N) float, optional
        ``directions · rig.centers`` per observation, if already known.

    Returns
    -------
    points : (N, 3) float, metres; NaN where no pair had enough parallax.
    has_pair : (N,) bool: some pair had enough parallax (else the rays are collinear).
    support : (N,) float: the winner's robust count over all cameras (-1 without a pair); the
        largest possible is the summed confidence of the valid observations.
    seeded : (C, N) bool: the cameras used as seeds.
    """
    C, N = valid.shape
    score_conf = np.where(valid, confidence, -1.0)
    if exclude is not None:
        score_conf = np.where(exclude, -1.0, score_conf)
    k = min(seeds, C)
    if k < C:
        top = np.argpartition(-score_conf, k - 1, axis=0)[:k]  # (k, N)
    else:
        top = np.broadcast_to(np.arange(C)[:, None], (C, N))
    d_k = np.take_along_axis(directions, top[..., None], axis=0)  # (k, N, 3)
    o_k = rig.centers[top]  # (k, N, 3)
    v_k = np.take_along_axis(valid, top, axis=0)
    if exclude is not None:
        v_k &= ~np.take_along_axis(exclude, top, axis=0)
    seeded = np.zeros((C, N), dtype=bool)
    np.put_along_axis(seeded, top, True, axis=0)
    c_k = np.where(v_k, np.take_along_axis(confidence, top, axis=0), 0.0)

    pairs = np.array(list(combinations(range(k), 2)), dtype=np.intp).reshape(-1, 2)
    ia, ib = pairs[:, 0], pairs[:, 1]
    da, db, oa, ob = d_k[ia], d_k[ib], o_k[ia], o_k[ib]  # (P, N, 3)
    w0 = oa - ob
    cos, dw_a, dw_b = (cast("np.ndarray", sum(p[..., i] * q[..., i] for i in range(3)))
                       for p, q in ((da, db), (da, w0), (db, w0)))
    den = 1.0 - cos * cos
    ok = v_k[ia] & v_k[ib] & (den > np.sin(np.radians(min_parallax_deg)) ** 2)
    den = np.where(ok, den, 1.0)
    s = (cos * dw_b - dw_a) / den
    u = (dw_b - cos * dw_a) / den
    ok &= (s > 0) & (u > 0)
    cand = (0.5 * (oa + s[..., None] * da + ob + u[..., None] * db)).transpose(1, 0, 2)  # (N, P, 3)
    ok = ok.T  # (N, P)
    has_pair = ok.any(axis=1)
    if cand.shape[1] == 0:
        return np.full((N, 3), np.nan), has_pair, np.full(N, -1.0), seeded
    cand = np.where(ok[..., None], cand, 0.0)

    # Robust count: the truncated quadratic makes near inliers worth more than barely-inliers, so
    # the proposal nearest the consensus wins among equal counts.
    # Scoring only ranks proposals, so single precision is plenty (and twice as fast).
    table, offset = _basis_table(d_k.astype(np.float32), o_k.astype(np.float32))
    err2 = _errors_sq(cand.astype(np.float32), table, offset,
                      (rig.focal[top] ** 2).T.astype(np.float32))  # (N, P, k)
    g2_k = (gate_px[top] ** 2).T[:, None, :].astype(np.float32)
    support = (c_k.T[:, None, :].astype(np.float32)
               * np.maximum(0.0, 1.0 - err2 / g2_k)).sum(axis=2, dtype=np.float64)
    score = np.where(ok, support, -1.0)  # (N, P)

    m = min(finalists, score.shape[1])
    best_seed = np.argpartition(-score, m - 1, axis=1)[:, :m] if m < score.shape[1] else (
        np.broadcast_to(np.arange(m), (N, m)))
    finals = np.take_along_axis(cand, best_seed[..., None], axis=1)  # (N, m, 3)
    final_ok = np.take_along_axis(ok, best_seed, axis=1)
    if dir_dot_center is None:
        dir_dot_center = dot_centers(directions, rig.centers)
    w = np.where(valid, confidence, 0.0)
    g2 = (gate_px ** 2)[:, None]
    full = np.stack([
        (w * np.maximum(0.0, 1.0 - ray_errors_sq(finals[:, i], directions, dir_dot_center,
                                                 rig)[0] / g2)).sum(axis=0)
        for i in range(m)
    ], axis=1)  # (N, m)
    full = np.where(final_ok, full, -1.0)
    pick = np.argmax(full, axis=1)
    points = np.take_along_axis(finals, pick[:, None, None], axis=1)[:, 0]
    points[~has_pair] = np.nan
    support = np.take_along_axis(full, pick[:, None], axis=1)[:, 0]
    return points, has_pair, np.where(has_pair, support, -1.0), seeded


def detect_swaps(
    points: np.ndarray,
    directions: np.ndarray,
    valid: np.ndarray,
    rig: CameraRig,
    mirror: Sequence[int],
    *,
    gate_px: np.ndarray,
    noise_px: np.ndarray | None = None,
) -> np.ndarray:
    """Which cameras saw a left/right pair of joints the wrong way round.

    A pair counts as swapped when both crossed observations pass the gate, the crossed pair's
    capped cost is below half the straight one's and — given ``noise_px`` — the cost falls by more
    than ``SWAP_MARGIN`` noise variances. Without that margin, twins closer together than the 2D
    noise (eyes, ears seen from the side) would be "unswapped" at random, half the time wrongly.

    Parameters
    ----------
    points : (F, J, 3) float, metres
        Consensus points (NaN where none).
    directions : (C, F, J, 3) float
        Unit observed rays.
    valid : (C, F, J) bool
    rig : CameraRig
    mirror : sequence of int, length J
        Each joint's left/right twin (itself for centre joints): ``SkeletonLayout.mirror``.
    gate_px : (C,) float, pixels
    noise_px : (C,) float, pixels, optional
        2D noise sigma per camera (:func:`~fvvgraph.detector.triangulation.robust.gate.noise_gate`).

    Returns
    -------
    (C, F, J) bool: True for both joints of each pair a camera saw swapped.
    """
    C, F, J = valid.shape
    swapped = np.zeros((C, F, J), dtype=bool)
    pairs = [(j, m) for j, m in enumerate(mirror) if m > j]
    if not pairs:
        return swapped
    a = np.array([p[0] for p in pairs])
    b = np.array([p[1] for p in pairs])
    g2 = (gate_px ** 2)[:, None, None]
    o = rig.centers[:, None, None, :]
    f2 = (rig.focal ** 2)[:, None, None]

    def err2(pts: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        v = pts[None] - o
        along = v[..., 0] * dirs[..., 0] + v[..., 1] * dirs[..., 1] + v[..., 2] * dirs[..., 2]
        perp2 = np.maximum(v[..., 0] ** 2 + v[..., 1] ** 2 + v[..., 2] ** 2 - along * along, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            e = f2 * perp2 / (along * along)
        return np.where(along > 0, e, np.inf)

    pa, pb = points[:, a], points[:, b]
    da, db = directions[:, :, a], directions[:, :, b]
    e_aa, e_bb = err2(pa, da), err2(pb, db)
    e_ab, e_ba = err2(pa, db), err2(pb, da)
    straight = np.minimum(e_aa, g2) + np.minimum(e_bb, g2)
    crossed = np.minimum(e_ab, g2) + np.minimum(e_ba, g2)
    both = (valid[:, :, a] & valid[:, :, b]
            & np.isfinite(pa[None, ..., 0]) & np.isfinite(pb[None, ..., 0]))
    swap = both & (e_ab < g2) & (e_ba < g2) & (crossed < 0.5 * straight)
    if noise_px is not None:
        # Not swapped, the cost difference is -2 s² - 2 s·(n_a - n_b) for twins s pixels apart
        # and noise n: it can only exceed SWAP_MARGIN sigma² by chance once s is near sigma, and
        # then rarely (a 3.5-sigma event at s = sigma); a true swap beats it once s > 2 sigma.
        margin = SWAP_MARGIN * (np.nan_to_num(noise_px) ** 2)[:, None, None]
        swap &= straight - crossed > margin
    swapped[:, :, a] = swap
    swapped[:, :, b] = swap
    return swapped
