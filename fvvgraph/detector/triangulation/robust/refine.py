"""Refinement steps of the robust triangulation: weighted ray least squares, IRLS, LM, uncertainty.

Every function works on a batch of N points at once (batched 3x3 solves in closed form, no
per-point Python loop).

Weights
    A camera's ray-distance residual is turned into pixels by ``f / rho`` (focal length over the
    distance from the camera to the point), so the weighted ray least squares
    ``sum_c w_c |(I - d_c d_cᵀ)(X - o_c)|²`` with ``w_c = conf_c (f_c / rho_c)²`` minimises the
    confidence-weighted squared reprojection error to first order — a far camera no longer counts
    as much as a near one, as it does in the paper's unweighted ray intersection.

Robust loss
    Iteratively reweighted least squares with the Cauchy weight ``1 / (1 + (e / s)²)`` over the
    observations inside the pixel gate; ``e`` is the ray error in pixels.

Uncertainty
    ``sqrt(trace(cov))`` metres with ``cov = s² H⁻¹``, ``H = sum_c (f_c / rho_c)² (I - d_c d_cᵀ)``
    over the inlier cameras (the Gauss–Newton normal matrix of the pixel residuals) and
    ``s² = sum_c e_c² / max(2 n - 3, 1)`` the residual variance in pixels² (``n`` inliers, 3
    unknowns). It is the standard deviation of the 3D point implied by the observed scatter.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.cameras import CameraRig
from fvvgraph.detector.triangulation.normal_equations import inverse_trace, solve_stacked
from fvvgraph.detector.triangulation.robust.rays import dot_centers, ray_errors_sq

__all__ = ["irls", "irls_errors", "lm_refine", "uncertainty", "weighted_ray_ls"]

def weighted_ray_ls(directions: np.ndarray, centers: np.ndarray, weights: np.ndarray,
                    dir_dot_center: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The point nearest to weighted rays: ``argmin_X sum_c w_c |(I - d dᵀ)(X - o_c)|²``.

    Parameters
    ----------
    directions : (C, N, 3) float
        Unit rays; must be finite where ``weights > 0`` (zeros elsewhere).
    centers : (C, 3) float, metres
        Ray origins (camera centres).
    weights : (C, N) float, >= 0
    dir_dot_center : (C, N) float, optional
        ``directions · centers`` per observation, if already known.

    Returns
    -------
    points : (N, 3) float, metres (NaN where singular); ok : (N,) bool.
    """
    wd = weights[..., None] * directions
    wsum = weights.sum(axis=0)
    # Batched (3, C) @ (C, 3) products: BLAS-backed, several times faster than einsum here.
    A = -np.matmul(wd.transpose(1, 2, 0), directions.transpose(1, 0, 2))
    A[:, 0, 0] += wsum
    A[:, 1, 1] += wsum
    A[:, 2, 2] += wsum
    do = dot_centers(directions, centers) if dir_dot_center is None else dir_dot_center
    b = weights.T @ centers - np.matmul(do.T[:, None, :], wd.transpose(1, 0, 2))[:, 0]
    return solve_stacked(A, b)


def irls(
    points: np.ndarray,
    directions: np.ndarray,
    confidence: np.ndarray,
    valid: np.ndarray,
    rig: CameraRig,
    *,
    gate_px: np.ndarray,
    scale_px: np.ndarray,
    iterations: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Confidence- and distance-weighted least squares over gated inliers, reweighted (Cauchy).

    Parameters
    ----------
    points : (N, 3) float, metres
        Starting points (the consensus); NaN where none.
    directions : (C, N, 3) float
        Unit observed rays, zeros where ``valid`` is False.
    confidence : (C, N) float in [0, 1]
    valid : (C, N) bool
    rig : CameraRig
    gate_px : (C,) float, pixels
        Observations farther than this from the current point are left out.
    scale_px : (C,) float, pixels
        Cauchy scale per camera.
    iterations : int
        Number of reweighted solves (>= 1).

    Returns
    -------
    points : (N, 3) float, metres
    inliers : (C, N) bool: observations within the gate of the returned points.
    solvable : (N,) bool: the last solve was well conditioned with two inliers or more.
    """
    X, err2, solvable = irls_errors(points, directions, confidence, valid, rig, gate_px=gate_px,
                                    scale_px=scale_px, iterations=iterations)
    inliers = valid & (err2 < (gate_px ** 2)[:, None]) & solvable[None, :]
    return X, inliers, solvable


def irls_errors(
    points: np.ndarray,
    directions: np.ndarray,
    confidence: np.ndarray,
    valid: np.ndarray,
    rig: CameraRig,
    *,
    gate_px: np.ndarray,
    scale_px: np.ndarray,
    iterations: int,
    dir_dot_center: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`irls`, returning every observation's squared ray error instead of the inliers.

    Parameters
    ----------
    points, directions, confidence, valid, rig, gate_px, scale_px, iterations
        As in :func:`irls`.
    dir_dot_center : (C, N) float, optional
        ``directions · rig.centers`` per observation, if already known.

    Returns
    -------
    points : (N, 3) float, metres (NaN where not solvable)
    err2 : (C, N) float, pixels²: ray errors at the returned points (at the starting points
        where not solvable).
    solvable : (N,) bool
    """
    if dir_dot_center is None:
        dir_dot_center = dot_centers(directions, rig.centers)
    g2 = (gate_px ** 2)[:, None]
    s2 = (np.asarray(scale_px, dtype=np.float64) ** 2)[:, None]
    f2 = (rig.focal ** 2)[:, None]

    def errors(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        finite = np.isfinite(P[:, 0])
        e2, rho = ray_errors_sq(np.where(finite[:, None], P, 0.0), directions, dir_dot_center, rig)
        return np.where(finite[None, :], e2, np.inf), rho

    X = points
    solvable = np.isfinite(points[:, 0])
    err2, rho = errors(X)
    for _ in range(max(1, iterations)):
        inl = valid & (err2 < g2)
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.where(inl, confidence * (f2 / (rho * rho)) / (1.0 + err2 / s2), 0.0)
        new, ok = weighted_ray_ls(directions, rig.centers, w, dir_dot_center)
        ok &= inl.sum(axis=0) >= 2
        X = np.where(ok[:, None], new, X)
        solvable = ok
        err2, rho = errors(X)
    X = np.where(solvable[:, None], X, np.nan)
    return X, err2, solvable


def lm_refine(
    points: np.ndarray,
    pixels: np.ndarray,
    weights: np.ndarray,
    rig: CameraRig,
    *,
    iterations: int = 5,
) -> np.ndarray:
    """Levenberg–Marquardt on the weighted reprojection error, full (distorted) camera model.

    Parameters
    ----------
    points : (N, 3) float, metres
        Starting points; NaN ones are left as they are.
    pixels : (C, N, 2) float, pixels
        Raw (distorted) observations.
    weights : (C, N) float, >= 0
        Per-observation weights (0 leaves an observation out).
    rig : CameraRig
    iterations : int

    Returns
    -------
    (N, 3) float, metres: a point moves only when its weighted cost decreases.
    """
    X = points.copy()
    live = np.isfinite(X[:, 0]) & ((weights > 0).sum(axis=0) >= 2)
    if not live.any():
        return X
    Xl, obs, w = X[live], pixels[:, live], weights[:, live]
    obs = np.where(w[..., None] > 0, obs, 0.0)

    def cost_and_residual(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = rig.project(P) - obs
        r = np.where(w[..., None] > 0, r, 0.0)
        r = np.nan_to_num(r, nan=1e6)  # a point moved behind a camera costs a lot, never NaN
        return np.einsum("cn,cnk,cnk->n", w, r, r), r

    lam = np.full(Xl.shape[0], 1e-3)
    cost, r = cost_and_residual(Xl)
    h = 1e-5  # metres: far below any joint's scale, far above round-off
    for _ in range(iterations):
        jac = np.stack(
            [(cost_and_residual(Xl + h * np.eye(3)[k])[1] - r) / h for k in range(3)], axis=-1
        )  # (C, n, 2, 3)
        JTJ = np.einsum("cn,cnki,cnkj->nij", w, jac, jac)
        g = np.einsum("cn,cnki,cnk->ni", w, jac, r)
        damped = JTJ + lam[:, None, None] * np.einsum("nii->ni", JTJ)[:, :, None] * np.eye(3)
        step, ok = solve_stacked(damped, -g)
        trial = np.where(ok[:, None], Xl + np.nan_to_num(step), Xl)
        new_cost, new_r = cost_and_residual(trial)
        better = ok & (new_cost < cost)
        Xl = np.where(better[:, None], trial, Xl)
        cost = np.where(better, new_cost, cost)
        r = np.where(better[None, :, None], new_r, r)
        lam = np.where(better, lam * 0.1, lam * 10.0)
    X[live] = Xl
    return X


def uncertainty(points: np.ndarray, directions: np.ndarray, inliers: np.ndarray,
                residual_px: np.ndarray, rig: CameraRig) -> np.ndarray:
    """Standard deviation of each point, ``sqrt(trace(s² H⁻¹))`` metres (see the module notes).

    Parameters
    ----------
    points : (N, 3) float, metres
    directions : (C, N, 3) float
        Unit observed rays (zeros where not inliers).
    inliers : (C, N) bool
    residual_px : (C, N) float, pixels
        Reprojection errors of the inliers.
    rig : CameraRig

    Returns
    -------
    (N,) float, metres; NaN where fewer than two inliers.
    """
    o = rig.centers
    P = np.nan_to_num(points)
    # |X - o|² expanded: no (C, N, 3) difference array (a weight needs no more precision).
    rho2 = (P * P).sum(axis=1) - 2.0 * (o @ P.T) + (o * o).sum(axis=1)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(inliers, (rig.focal ** 2)[:, None] / rho2, 0.0)
    wd = w[..., None] * directions
    H = -np.matmul(wd.transpose(1, 2, 0), directions.transpose(1, 0, 2))
    wsum = w.sum(axis=0)
    for i in range(3):
        H[:, i, i] += wsum
    trace_inv, det = inverse_trace(H)
    n = inliers.sum(axis=0)
    s2 = np.where(inliers, residual_px ** 2, 0.0).sum(axis=0) / np.maximum(2 * n - 3, 1)
    with np.errstate(invalid="ignore"):
        sigma = np.sqrt(s2 * trace_inv)
    return np.where((n >= 2) & (det > 0) & np.isfinite(sigma), sigma, np.nan)
