"""The double-precision numba kernels, defined at module level so that numba's disk cache
serves them to every new process (a kernel built inside a function is compiled again in each).

Imported only through :func:`fvvgraph.detector.matching.engine.kernel.compiled_kernels`, which
documents what they compute; numba is needed here and nowhere above.

Each kernel the engine calls has a C twin of the same name in ``_c/`` (``masked.c``,
``refine.c``), which a machine with a C compiler runs instead (:mod:`._aot`): a change here is
made there too; the engine's tests run both and hold them to each other.
"""

from __future__ import annotations

import numba
import numpy as np

from fvvgraph.detector.matching.canonical import DEGENERATE_RATIO

_jit = numba.njit(nogil=True, cache=True, fastmath=False, boundscheck=False)
# Contraction and reassociation only move the last bits, which the tolerance covers; no
# approximate functions ('afn'), so square roots stay correctly rounded.
_fast = numba.njit(nogil=True, cache=True, boundscheck=False,
                   fastmath={"contract", "reassoc", "nsz", "arcp"})


@_fast
def block_complete(ca, ra, r0, r1, cb, rb, c0, c1, out, degen):  # pragma: no cover
    n_joints = ca.shape[1]
    nc = c1 - c0
    bxs = np.ascontiguousarray(cb[0, :, c0:c1])
    bys = np.ascontiguousarray(cb[1, :, c0:c1])
    bzs = np.ascontiguousarray(cb[2, :, c0:c1])
    rbs = np.ascontiguousarray(rb[:, c0:c1])
    big_a = np.empty(nc)
    big_b = np.empty(nc)
    g = np.empty(nc)
    cs = np.empty(nc)
    sn = np.empty(nc)
    acc = np.empty(nc)
    for i in range(r0, r1):
        big_a[:] = 0.0
        big_b[:] = 0.0
        g[:] = 0.0
        for k in range(n_joints):
            ax = ca[0, k, i]
            az = ca[2, k, i]
            rak = ra[k, i]
            bx = bxs[k]
            bz = bzs[k]
            rbk = rbs[k]
            for j in range(nc):
                big_a[j] += ax * bx[j] + az * bz[j]
                big_b[j] += ax * bz[j] - az * bx[j]
                g[j] += rak * rbk[j]
        for j in range(nc):
            r = np.sqrt(big_a[j] * big_a[j] + big_b[j] * big_b[j])
            if r > 0.0:
                cs[j] = big_a[j] / r
                sn[j] = big_b[j] / r
            else:
                cs[j] = 1.0
                sn[j] = 0.0
            degen[i - r0, j] = g[j] > 0.0 and r <= DEGENERATE_RATIO * g[j]
            acc[j] = 0.0
        for k in range(n_joints):
            ax = ca[0, k, i]
            ay = ca[1, k, i]
            az = ca[2, k, i]
            bx = bxs[k]
            by = bys[k]
            bz = bzs[k]
            for j in range(nc):
                dx = ax - (cs[j] * bx[j] + sn[j] * bz[j])
                dz = az - (cs[j] * bz[j] - sn[j] * bx[j])
                dy = ay - by[j]
                acc[j] += np.sqrt(dx * dx + dy * dy + dz * dz)
        out[i - r0, :] = acc

@_jit
def cell_masked(ca, va, ra, i, cb, vb, rb, j, floor, rescale):  # pragma: no cover
    n_joints = ca.shape[1]
    n = 0.0
    sax = say = saz = sbx = sby = sbz = 0.0
    big_a = big_b = g = 0.0
    for k in range(n_joints):
        if va[k, i] and vb[k, j]:
            ax, ay, az = ca[0, k, i], ca[1, k, i], ca[2, k, i]
            bx, by, bz = cb[0, k, j], cb[1, k, j], cb[2, k, j]
            n += 1.0
            sax += ax
            say += ay
            saz += az
            sbx += bx
            sby += by
            sbz += bz
            big_a += ax * bx + az * bz
            big_b += ax * bz - az * bx
            g += ra[k, i] * rb[k, j]
    if n < 3.0:
        return np.nan, False
    cos_t = big_a - (sax * sbx + saz * sbz) / n
    sin_t = big_b - (sax * sbz - saz * sbx) / n
    g += (abs(sax * sbx) + abs(saz * sbz) + abs(sax * sbz) + abs(saz * sbx)) / n
    r = np.sqrt(cos_t * cos_t + sin_t * sin_t)
    if r > 0.0:
        c = cos_t / r
        s = sin_t / r
    else:
        c = 1.0
        s = 0.0
    degenerate = g > 0.0 and r <= DEGENERATE_RATIO * g
    tx = (sax - c * sbx - s * sbz) / n
    tz = (saz + s * sbx - c * sbz) / n
    ty = 0.0 if floor else (say - sby) / n
    total = 0.0
    for k in range(n_joints):
        if va[k, i] and vb[k, j]:
            bx, bz = cb[0, k, j], cb[2, k, j]
            dx = ca[0, k, i] - (c * bx + s * bz) - tx
            dz = ca[2, k, i] - (c * bz - s * bx) - tz
            dy = ca[1, k, i] - cb[1, k, j] - ty
            total += np.sqrt(dx * dx + dy * dy + dz * dz)
    if rescale:
        total *= n_joints / n
    return total, degenerate

@_jit
def block_masked(ca, va, ra, r0, r1, cb, vb, rb, c0, c1, floor, rescale,
                 out, degen):  # pragma: no cover
    for i in range(r0, r1):
        for j in range(c0, c1):
            value, bad = cell_masked(ca, va, ra, i, cb, vb, rb, j, floor, rescale)
            out[i - r0, j - c0] = value
            degen[i - r0, j - c0] = bad

@_jit
def cells(ca, va, ra, ii, cb, vb, rb, jj, floor, rescale, out, degen):  # pragma: no cover
    for m in range(ii.shape[0]):
        out[m], degen[m] = cell_masked(ca, va, ra, ii[m], cb, vb, rb, jj[m], floor, rescale)

@_jit
def cell_complete(ca, ra, i, cb, rb, j):  # pragma: no cover
    # block_complete's formula for one cell of frames with every joint (no masks, no
    # translation: the features are centred): (score, degenerate).
    n_joints = ca.shape[1]
    big_a = big_b = g = 0.0
    for k in range(n_joints):
        ax, az = ca[0, k, i], ca[2, k, i]
        bx, bz = cb[0, k, j], cb[2, k, j]
        big_a += ax * bx + az * bz
        big_b += ax * bz - az * bx
        g += ra[k, i] * rb[k, j]
    r = np.sqrt(big_a * big_a + big_b * big_b)
    c, s = (big_a / r, big_b / r) if r > 0.0 else (1.0, 0.0)
    total = 0.0
    for k in range(n_joints):
        bx, bz = cb[0, k, j], cb[2, k, j]
        dx = ca[0, k, i] - (c * bx + s * bz)
        dz = ca[2, k, i] - (c * bz - s * bx)
        dy = ca[1, k, i] - cb[1, k, j]
        total += np.sqrt(dx * dx + dy * dy + dz * dz)
    return total, g > 0.0 and r <= DEGENERATE_RATIO * g

@_jit
def cells_complete(ca, ra, ii, cb, rb, jj, out, degen):  # pragma: no cover
    # cells() for frames with every joint, about twice as fast.
    for m in range(ii.shape[0]):
        out[m], degen[m] = cell_complete(ca, ra, ii[m], cb, rb, jj[m])

@_fast
def ring_filter(static, r0, c0, gi0, gi1, gj0, gj1, window, ring, ro, co):  # pragma: no cover
    # Filtered scores of block cells [gi0, gi1) x [gj0, gj1) (matrix frames) into
    # ring[gi - ro, gj - co]; the block starts at matrix frame (r0, c0). inf where NaN.
    nr, nc = static.shape
    for gi in range(gi0, gi1):
        for gj in range(gj0, gj1):
            total = 0.0
            count = 0
            for s in range(-window, window + 1):
                bi = gi - r0 + s
                bj = gj - c0 + s
                if 0 <= bi < nr and 0 <= bj < nc:
                    v = static[bi, bj]
                    if v == v:
                        total += v
                        count += 1
            ring[gi - ro, gj - co] = total / count if count > 0 else np.inf

@_jit
def scan(ring, i0, i1, j0, j1, fb, same, has_offset, offset, self_exclusion, local_minima,
         low, high, tol,
         band_v, band_c, match_c, match_v, match_amb, best_c, best_v):  # pragma: no cover
    # One pass over a tile's cells (ring holds them with a one-cell border). Returns the
    # counts (candidates, below, band, matches, best) written to the output arrays.
    n_cand = n_below = n_band = n_match = 0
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
            flat = i * fb + j
            if v < low - tol:
                n_below += 1
            elif v <= high + tol:
                band_v[n_band] = v
                band_c[n_band] = flat
                n_band += 1
            if v < best:
                best = v
            if v > high + tol:
                continue
            ties = 0  # bit k: neighbour k (NEIGHBOURS order) too close to tell
            if local_minima:
                not_min = False
                bit = 0
                for di in range(-1, 2):
                    for dj in range(-1, 2):
                        if di == 0 and dj == 0:
                            continue
                        nb = ring[i - i0 + 1 + di, j - j0 + 1 + dj]
                        if v > nb + 2 * tol:
                            not_min = True
                        elif v >= nb - 2 * tol and tol > 0.0:
                            ties |= 1 << bit
                        bit += 1
                if not_min:
                    continue
            match_c[n_match] = flat
            match_v[n_match] = v
            match_amb[n_match] = ties
            n_match += 1
    n_best = 0
    if n_cand:
        for i in range(i0, i1):
            for j in range(j0, j1):
                if same and j - i <= self_exclusion:
                    continue
                if has_offset and abs(i - (j + offset)) <= self_exclusion:
                    continue
                v = ring[i - i0 + 1, j - j0 + 1]
                if v != np.inf and v <= best + 2 * tol:
                    best_c[n_best] = i * fb + j
                    best_v[n_best] = v
                    n_best += 1
    return n_cand, n_below, n_band, n_match, n_best
