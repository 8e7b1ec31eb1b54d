"""Screening a complete tile in single precision, then refining what it reports in double.

Almost every cell of a tile only needs to be known to be *above* the threshold band and not the
pair's best; few need a precise score. So a tile whose frames all have every joint is scored in
two steps:

1. **Screen** (float32, :func:`screen_kernels`): the yaw moments ``A, B`` are summed in double
   precision from the double coordinates (their rounding sets the yaw, and single-precision sums
   would err by ``~50 u g / r`` radians, 30 times the rest of the error budget), then each joint
   distance and their sum are computed in float32, whose SIMD lanes are twice as many and whose
   square roots are twice as fast: 2.3 times the double kernel's pairs per second here. The
   temporal window and the tile's tests run on those values with the margin ``screen_tol``
   (:func:`screen_tolerance`).
2. **Refine** (float64): every cell the screen could not rule out — the threshold band, the
   match candidates, the best candidates and the neighbours a local-minimum test found within
   the margin — is rescored with the double formula of
   :func:`fvvgraph.detector.engine.kernel.compiled_kernels` (each static cell once), and the
   tile's tests are made again on those values with the double tolerance ``job.tol``. The tile
   therefore reports exactly what the double kernel would have reported.

Error budget of the screen (``u = 2**-24``, ``J`` joints, ``|p|`` a joint's distance from its
frame's centroid): rounding the coordinates to float32 and the yaw's cosine and sine (from
``A, B`` rounded to float32: an angle error of at most ``u``, then about ``4 u`` more for the
normalisation) moves each joint distance by at most ``19 u (|p_a| + |p_b|)``; summing ``J``
distances in float32 adds ``J u`` of the sum, and the window's mean ``6 u`` more. Every score is
at most the sum of its frames' extents, so ``(25 + J) u (extent_a + extent_b)`` bounds the
error; :func:`screen_tolerance` takes four times that.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["screen_kernels", "screen_tolerance"]

_U = 2.0**-24
_SAFETY = 4.0


def screen_tolerance(extent_a: float, extent_b: float, n_joints: int) -> float:
    """Largest difference (metres) between a screened score (static or filtered) and the
    direct path's, for complete frames of extents ``extent_a``, ``extent_b``."""
    return _SAFETY * (25 + n_joints) * _U * (extent_a + extent_b) + 1e-30


@functools.cache
def screen_kernels() -> dict[str, Callable[..., Any]]:
    """The numba kernels of the two steps, compiled on first use (cached on disk by numba)."""
    import numba

    # No approximate functions ('afn'): square roots stay correctly rounded, as the error
    # budget assumes; contraction and reassociation are inside it.
    fast = numba.njit(nogil=True, cache=True, boundscheck=False,
                      fastmath={"contract", "reassoc", "nsz", "arcp"})
    jit = numba.njit(nogil=True, cache=True, boundscheck=False)

    @fast
    def block32(ca, ca32, na, r0, r1, cb, cb32, nb, c0, c1, out, degen):  # pragma: no cover
        # Static scores of rows [r0, r1) x columns [c0, c1) into out (float32); degen marks
        # cells whose yaw may be ill-conditioned: hypot(A, B) <= 1e-4 |r_a| |r_b| (na, nb: the
        # frames' radius norms), which holds wherever the double kernel's test
        # hypot(A, B) <= 1e-4 sum r_a r_b does (Cauchy-Schwarz), and costs no sum per pair.
        n_joints = ca.shape[1]
        nc = c1 - c0
        bx = np.ascontiguousarray(cb[0, :, c0:c1])
        bz = np.ascontiguousarray(cb[2, :, c0:c1])
        nbs = np.ascontiguousarray(nb[c0:c1])
        bx32 = np.ascontiguousarray(cb32[0, :, c0:c1])
        by32 = np.ascontiguousarray(cb32[1, :, c0:c1])
        bz32 = np.ascontiguousarray(cb32[2, :, c0:c1])
        big_a = np.empty(nc)
        big_b = np.empty(nc)
        cs = np.empty(nc, np.float32)
        sn = np.empty(nc, np.float32)
        acc = np.empty(nc, np.float32)
        one = np.float32(1.0)
        tiny = np.float32(1e-30)
        for i in range(r0, r1):
            big_a[:] = 0.0
            big_b[:] = 0.0
            for k in range(n_joints):
                ax = ca[0, k, i]
                az = ca[2, k, i]
                bxk = bx[k]
                bzk = bz[k]
                for j in range(nc):
                    big_a[j] += ax * bxk[j] + az * bzk[j]
                    big_b[j] += ax * bzk[j] - az * bxk[j]
            nai = na[i]
            row_degen = degen[i - r0]
            for j in range(nc):
                r2 = big_a[j] * big_a[j] + big_b[j] * big_b[j]
                gg = nai * nbs[j]
                row_degen[j] = gg > 0.0 and r2 <= 1e-8 * gg * gg
                a32 = np.float32(big_a[j])
                b32 = np.float32(big_b[j])
                # Branch-free: A = B = 0 is degenerate (recomputed) unless every radius is 0,
                # and then the yaw changes nothing.
                inv = one / np.sqrt(max(a32 * a32 + b32 * b32, tiny))
                cs[j] = a32 * inv
                sn[j] = b32 * inv
                acc[j] = 0.0
            for k in range(n_joints):
                ax = ca32[0, k, i]
                ay = ca32[1, k, i]
                az = ca32[2, k, i]
                bxk = bx32[k]
                byk = by32[k]
                bzk = bz32[k]
                for j in range(nc):
                    dx = ax - (cs[j] * bxk[j] + sn[j] * bzk[j])
                    dz = az - (cs[j] * bzk[j] - sn[j] * bxk[j])
                    dy = ay - byk[j]
                    acc[j] += np.sqrt(dx * dx + dy * dy + dz * dz)
            out[i - r0, :] = acc

    @fast
    def window32(static, r0, c0, gi0, gi1, gj0, gj1, window, ring, ro, co):  # pragma: no cover
        # Filtered scores of matrix cells [gi0, gi1) x [gj0, gj1) into ring[gi - ro, gj - co]
        # from a block without NaN that starts at matrix frame (r0, c0) and holds every window
        # tap inside the matrix. Rows are summed tap by tap over contiguous column runs.
        nr, nc = static.shape
        width = gj1 - gj0
        total = np.empty(width, np.float32)
        for gi in range(gi0, gi1):
            total[:] = 0.0
            s_lo = max(-window, r0 - gi)
            s_hi = min(window, r0 + nr - 1 - gi)
            for s in range(s_lo, s_hi + 1):
                lo = max(gj0, c0 - s)
                hi = min(gj1, c0 + nc - s)
                # Views, so that the loops index from 0: numba then knows no index is negative
                # (no wrap-around test) and the loop vectorises.
                src = static[gi - r0 + s, lo - c0 + s:hi - c0 + s]
                acc = total[lo - gj0:hi - gj0]
                for k in range(hi - lo):
                    acc[k] += src[k]
            dest = ring[gi - ro, gj0 - co:gj1 - co]
            for k in range(width):
                # Taps s in [s_lo, s_hi] whose column gj + s lies in the block.
                gj = gj0 + k
                count = min(s_hi, c0 + nc - 1 - gj) - max(s_lo, c0 - gj) + 1
                dest[k] = total[k] / np.float32(count) if count > 0 else np.inf

    @jit
    def screen(ring, i0, i1, j0, j1, same, has_offset, offset, self_exclusion, local_minima,
               low, high, tol, cand_i, cand_j, cand_kind, ties):  # pragma: no cover
        # The tile's tests at margin tol on screened values (ring: the tile plus a one-cell
        # border). Records the cells to refine: kind bit 1 = band (may lie in [low, high]),
        # 2 = may be a match, 4 = may be the tile's best; ties = the neighbours (bits 0-7 in
        # _NEIGHBOURS order) a local-minimum test could not decide. Returns (candidates,
        # certainly below low, cells recorded).
        n_cand = n_below = n_rec = 0
        best = np.inf
        for i in range(i0, i1):
            for j in range(j0, j1):
                if same and j - i <= self_exclusion:
                    continue
                if has_offset and abs(i - (j + offset)) <= self_exclusion:
                    continue
                v = ring[i - i0 + 1, j - j0 + 1]
                if v == np.inf:
                    continue
                n_cand += 1
                if v < best:
                    best = v
                if v < low - tol:
                    n_below += 1
                    kind = 0
                elif v <= high + tol:
                    kind = 1
                else:
                    continue
                tie = 0
                maybe = True
                if local_minima:
                    bit = 0
                    for di in range(-1, 2):
                        for dj in range(-1, 2):
                            if di == 0 and dj == 0:
                                continue
                            nb = ring[i - i0 + 1 + di, j - j0 + 1 + dj]
                            if v > nb + 2 * tol:
                                maybe = False
                            elif v >= nb - 2 * tol:
                                tie |= 1 << bit
                            bit += 1
                if maybe:
                    kind |= 2
                if kind:
                    cand_i[n_rec] = i
                    cand_j[n_rec] = j
                    cand_kind[n_rec] = kind
                    ties[n_rec] = tie if maybe else 0
                    n_rec += 1
        if n_cand:
            limit = best + 2 * tol
            for i in range(i0, i1):
                for j in range(j0, j1):
                    if same and j - i <= self_exclusion:
                        continue
                    if has_offset and abs(i - (j + offset)) <= self_exclusion:
                        continue
                    v = ring[i - i0 + 1, j - j0 + 1]
                    if v <= limit:
                        cand_i[n_rec] = i
                        cand_j[n_rec] = j
                        cand_kind[n_rec] = 4
                        ties[n_rec] = 0
                        n_rec += 1
        return n_cand, n_below, n_rec

    @jit
    def static64(ca, ra, cb, rb, r0, c0, ii, jj, out, done, degen):  # pragma: no cover
        # Double-precision static scores of block cells (ii[k], jj[k]) (block coordinates of
        # a block starting at matrix frame (r0, c0)) not yet in out (done marks those that
        # are); degen marks ill-conditioned yaws. The double kernel's formula, one cell.
        n_joints = ca.shape[1]
        for m in range(ii.shape[0]):
            bi = ii[m]
            bj = jj[m]
            if done[bi, bj]:
                continue
            done[bi, bj] = True
            i = bi + r0
            j = bj + c0
            big_a = big_b = g = 0.0
            for k in range(n_joints):
                ax, az = ca[0, k, i], ca[2, k, i]
                bx, bz = cb[0, k, j], cb[2, k, j]
                big_a += ax * bx + az * bz
                big_b += ax * bz - az * bx
                g += ra[k, i] * rb[k, j]
            r = np.sqrt(big_a * big_a + big_b * big_b)
            if r > 0.0:
                c = big_a / r
                s = big_b / r
            else:
                c = 1.0
                s = 0.0
            degen[bi, bj] = g > 0.0 and r <= 1e-4 * g
            total = 0.0
            for k in range(n_joints):
                bx, bz = cb[0, k, j], cb[2, k, j]
                dx = ca[0, k, i] - (c * bx + s * bz)
                dz = ca[2, k, i] - (c * bz - s * bx)
                dy = ca[1, k, i] - cb[1, k, j]
                total += np.sqrt(dx * dx + dy * dy + dz * dz)
            out[bi, bj] = total

    return {"block32": block32, "window32": window32, "screen": screen, "static64": static64}
