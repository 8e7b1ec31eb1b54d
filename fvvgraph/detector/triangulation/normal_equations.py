"""The symmetric 3x3 normal equations both triangulation methods solve, in closed form.

The least-squares point of rays (weighted or not) and a Gauss–Newton or Levenberg–Marquardt step
all end in ``A x = b`` with ``A`` symmetric positive semi-definite, one system per joint and
frame. They are solved here by the adjugate over the determinant, vectorised over systems, with
one test of degeneracy for everyone.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DEGENERATE_RATIO", "inverse_trace", "solve_normal_equations", "solve_stacked"]

# Systems whose smallest eigenvalue is below this fraction of the trace are degenerate. For the
# normal matrix of two unit rays at angle theta that eigenvalue is 1 - cos(theta), so this refuses
# rays closer than ~1e-5 rad, where pixel noise would be amplified ~1e5 times.
DEGENERATE_RATIO = 1e-10


def solve_normal_equations(
    a00: np.ndarray, a01: np.ndarray, a02: np.ndarray, a11: np.ndarray, a12: np.ndarray,
    a22: np.ndarray, b: tuple[np.ndarray, np.ndarray, np.ndarray] | list[np.ndarray],
    usable: np.ndarray | None = None, *, degenerate_ratio: float = DEGENERATE_RATIO,
) -> tuple[np.ndarray, np.ndarray]:
    """Solve ``A x = b`` for many symmetric 3x3 systems given by their six distinct entries.

    Parameters
    ----------
    a00, a01, a02, a11, a12, a22 : (N,) float
        The entries of ``A`` (positive semi-definite).
    b : three (N,) float
    usable : (N,) bool, optional
        Systems to solve at all (e.g. a joint seen by at least two cameras).
    degenerate_ratio : float
        Degenerate means the smallest eigenvalue of ``A`` is at most this times its trace.

    Returns
    -------
    x : (N, 3) float; NaN where degenerate or not usable.
    ok : (N,) bool.

    Notes
    -----
    For a positive semi-definite matrix ``det / m2 <= eig_min <= 3 det / m2`` (``m2`` the sum of
    its principal 2x2 minors), which settles almost every system without an eigen-decomposition;
    the few whose bounds straddle the threshold (or sit within round-off of it) get one.
    """
    c00, c11, c22 = a11 * a22 - a12 * a12, a00 * a22 - a02 * a02, a00 * a11 - a01 * a01
    c01, c02, c12 = a02 * a12 - a01 * a22, a01 * a12 - a02 * a11, a01 * a02 - a00 * a12
    det = a00 * c00 + a01 * c01 + a02 * c02
    trace = a00 + a11 + a22
    m2 = c00 + c11 + c22
    slack = 64 * np.finfo(np.float64).eps
    det_tol = slack * np.abs(trace) ** 3
    bound = degenerate_ratio * trace
    enough = np.isfinite(det) & (trace > 0)
    if usable is not None:
        enough &= usable
    with np.errstate(invalid="ignore"):
        ok = enough & (det - det_tol > bound * m2 * (1 + slack))
        unsure = enough & ~ok & ~(3 * (det + det_tol) < bound * m2 * (1 - slack))
    if unsure.any():
        sub = np.stack([np.stack([a00, a01, a02], -1), np.stack([a01, a11, a12], -1),
                        np.stack([a02, a12, a22], -1)], axis=-2)[unsure]
        ok[unsure] = np.linalg.eigvalsh(sub)[:, 0] > bound[unsure]
    safe = np.where(ok, det, 1.0)
    x = np.stack([
        (c00 * b[0] + c01 * b[1] + c02 * b[2]) / safe,
        (c01 * b[0] + c11 * b[1] + c12 * b[2]) / safe,
        (c02 * b[0] + c12 * b[1] + c22 * b[2]) / safe,
    ], axis=-1)
    x[~ok] = np.nan
    return x, ok


def solve_stacked(A: np.ndarray, b: np.ndarray, *,
                  degenerate_ratio: float = DEGENERATE_RATIO) -> tuple[np.ndarray, np.ndarray]:
    """:func:`solve_normal_equations` for ``A (N, 3, 3)`` and ``b (N, 3)`` given as arrays."""
    return solve_normal_equations(A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 1, 1], A[:, 1, 2],
                                  A[:, 2, 2], (b[:, 0], b[:, 1], b[:, 2]),
                                  degenerate_ratio=degenerate_ratio)


def inverse_trace(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``trace(A⁻¹)`` of symmetric ``A (N, 3, 3)`` (the sum of its principal 2x2 minors over its
    determinant) and ``det A``; where ``det A <= 0`` the trace is not meaningful."""
    a00, a01, a02 = A[:, 0, 0], A[:, 0, 1], A[:, 0, 2]
    a11, a12, a22 = A[:, 1, 1], A[:, 1, 2], A[:, 2, 2]
    c00, c11, c22 = a11 * a22 - a12 * a12, a00 * a22 - a02 * a02, a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * (a02 * a12 - a01 * a22) + a02 * (a01 * a12 - a02 * a11)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (c00 + c11 + c22) / det, det
