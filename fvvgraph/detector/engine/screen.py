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
2. **Refine** (float64): every match candidate and best candidate the screen could not rule
   out, and the neighbours a local-minimum test found within the margin, is rescored with the
   double formula of :func:`fvvgraph.detector.engine.kernel.compiled_kernels` (each static cell
   once), and the tile's tests are made again on those values with the double tolerance
   ``job.tol``: the tile reports the matches and best cells the double kernel would have
   reported. The threshold band (a quantile's candidates, up to millions of cells) is reported
   with its screened values: the quantile is settled by order statistics that rescore exactly
   the cells within the screen's margin of them (:func:`~.decide.resolve_quantile`).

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

__all__ = ["PRUNED", "screen_kernels", "screen_tolerance"]

_U = 2.0**-24
_SAFETY = 4.0
#: The screened score given to cells the lower bound ruled out (finite: they stay candidates).
PRUNED = 3.0e38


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
    def bound32(ra32, ya32, r0, r1, rb32, yb32, c0, c1, out):  # pragma: no cover
        # Yaw-invariant lower bounds of the static scores of rows [r0, r1) x columns [c0, c1):
        # sum_j max(|dr|, |dy|, (|dr| + |dy|) / sqrt 2) <= sum_j hypot(dr, dy) <= score, with
        # r a joint's distance from the frame's vertical centroid axis and y its height (see
        # bounds.py). No square root: a third of the cost of a score.
        n_joints = ra32.shape[0]
        nc = c1 - c0
        rb = np.ascontiguousarray(rb32[:, c0:c1])
        yb = np.ascontiguousarray(yb32[:, c0:c1])
        acc = np.empty(nc, np.float32)
        half = np.float32(0.70710677)  # rounds below 1/sqrt 2: the bound stays a bound
        for i in range(r0, r1):
            acc[:] = 0.0
            for k in range(n_joints):
                rak = ra32[k, i]
                yak = ya32[k, i]
                rbk = rb[k]
                ybk = yb[k]
                for j in range(nc):
                    dr = abs(rak - rbk[j])
                    dy = abs(yak - ybk[j])
                    acc[j] += max(max(dr, dy), (dr + dy) * half)
            out[i - r0, :] = acc

    @fast
    def needed(ring_lb, cutoff, r0, c0, ro, co, window, need):  # pragma: no cover
        # Marks in need (the static block, from matrix frame (r0, c0)) every window tap of the
        # ring cells (matrix cell (gi, gj) at ring_lb[gi - ro, gj - co]) whose bound does not
        # exceed cutoff, and sets the others to PRUNED in ring_lb; returns how many were kept.
        # Ring cells outside the matrix hold inf and are never kept. (Without local minima the
        # block holds no taps of the ring's border, which is then unused.)
        nr, nc = need.shape
        n_rows, n_cols = ring_lb.shape
        keep = np.empty(n_cols, np.bool_)
        kept = 0
        for a in range(n_rows):
            row = ring_lb[a]
            for b in range(n_cols):
                keep[b] = row[b] <= cutoff
            for b in range(n_cols):
                if not keep[b] and row[b] != np.inf:
                    row[b] = PRUNED
            for b in range(n_cols):
                kept += keep[b]
            for s in range(-window, window + 1):
                bi = a + ro + s - r0
                if bi < 0 or bi >= nr:
                    continue
                shift = co + s - c0  # block column of ring column b is b + shift
                lo = max(0, -shift)
                hi = min(n_cols, nc - shift)
                if hi <= lo:
                    continue
                dest = need[bi, lo + shift:hi + shift]
                src = keep[lo:hi]
                for k in range(hi - lo):
                    dest[k] |= src[k]
        return kept

    @fast
    def block32_needed(ca, ca32, na, r0, r1, cb, cb32, nb, c0, c1, need, out,
                       degen):  # pragma: no cover
        # block32 over the runs of needed cells of each row only (runs closer than 16 cells
        # merge: a short gap costs less than a new run). Other cells are left unwritten.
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
            row_need = need[i - r0]
            ja = 0
            while ja < nc:
                while ja < nc and not row_need[ja]:
                    ja += 1
                if ja >= nc:
                    break
                jb = ja + 1
                gap = 0
                jend = jb
                while jb < nc and gap < 16:
                    if row_need[jb]:
                        gap = 0
                        jend = jb + 1
                    else:
                        gap += 1
                    jb += 1
                n = jend - ja
                a_v = big_a[:n]
                b_v = big_b[:n]
                a_v[:] = 0.0
                b_v[:] = 0.0
                for k in range(n_joints):
                    ax = ca[0, k, i]
                    az = ca[2, k, i]
                    bxk = bx[k, ja:jend]
                    bzk = bz[k, ja:jend]
                    for j in range(n):
                        a_v[j] += ax * bxk[j] + az * bzk[j]
                        b_v[j] += ax * bzk[j] - az * bxk[j]
                nai = na[i]
                nbv = nbs[ja:jend]
                row_degen = degen[i - r0, ja:jend]
                cs_v = cs[:n]
                sn_v = sn[:n]
                acc_v = acc[:n]
                for j in range(n):
                    r2 = a_v[j] * a_v[j] + b_v[j] * b_v[j]
                    gg = nai * nbv[j]
                    row_degen[j] = gg > 0.0 and r2 <= 1e-8 * gg * gg
                    a32 = np.float32(a_v[j])
                    b32 = np.float32(b_v[j])
                    inv = one / np.sqrt(max(a32 * a32 + b32 * b32, tiny))
                    cs_v[j] = a32 * inv
                    sn_v[j] = b32 * inv
                    acc_v[j] = 0.0
                for k in range(n_joints):
                    ax = ca32[0, k, i]
                    ay = ca32[1, k, i]
                    az = ca32[2, k, i]
                    bxk = bx32[k, ja:jend]
                    byk = by32[k, ja:jend]
                    bzk = bz32[k, ja:jend]
                    for j in range(n):
                        dx = ax - (cs_v[j] * bxk[j] + sn_v[j] * bzk[j])
                        dz = az - (cs_v[j] * bzk[j] - sn_v[j] * bxk[j])
                        dy = ay - byk[j]
                        acc_v[j] += np.sqrt(dx * dx + dy * dy + dz * dz)
                out[i - r0, ja:jend] = acc_v
                ja = jend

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
        if n_cand and best < PRUNED:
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
    def taps64(ca, ra, cb, rb, r0, c0, n_a, n_b, window, ii, jj, static, done,
               degen):  # pragma: no cover
        # Double-precision static scores of every window tap of matrix cells (ii[k], jj[k])
        # inside the matrix, into static (a block starting at matrix frame (r0, c0)), each tap
        # once (done marks those scored). degen marks ill-conditioned yaws, for the caller to
        # rescore exactly; returns how many new taps are degenerate. The double kernel's
        # formula, one cell at a time.
        n_joints = ca.shape[1]
        n_degen = 0
        for m in range(ii.shape[0]):
            for s in range(-window, window + 1):
                i = ii[m] + s
                j = jj[m] + s
                if i < 0 or j < 0 or i >= n_a or j >= n_b:
                    continue
                bi = i - r0
                bj = j - c0
                if done[bi, bj]:
                    continue
                done[bi, bj] = True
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
                    sn = big_b / r
                else:
                    c = 1.0
                    sn = 0.0
                if g > 0.0 and r <= 1e-4 * g:
                    degen[bi, bj] = True
                    n_degen += 1
                total = 0.0
                for k in range(n_joints):
                    bx, bz = cb[0, k, j], cb[2, k, j]
                    dx = ca[0, k, i] - (c * bx + sn * bz)
                    dz = ca[2, k, i] - (c * bz - sn * bx)
                    dy = ca[1, k, i] - cb[1, k, j]
                    total += np.sqrt(dx * dx + dy * dy + dz * dz)
                static[bi, bj] = total
        return n_degen

    @jit
    def means64(static, r0, c0, n_a, n_b, window, ii, jj, out):  # pragma: no cover
        # Filtered scores of matrix cells (ii[k], jj[k]) from taps64's block; inf outside.
        for m in range(ii.shape[0]):
            if ii[m] < 0 or jj[m] < 0 or ii[m] >= n_a or jj[m] >= n_b:
                out[m] = np.inf
                continue
            total = 0.0
            count = 0
            for s in range(-window, window + 1):
                i = ii[m] + s
                j = jj[m] + s
                if 0 <= i < n_a and 0 <= j < n_b:
                    total += static[i - r0, j - c0]
                    count += 1
            out[m] = total / count

    return {"block32": block32, "bound32": bound32, "needed": needed,
            "block32_needed": block32_needed, "window32": window32, "screen": screen,
            "taps64": taps64, "means64": means64}
