"""The single-precision screen's numba kernels, defined at module level so that numba's disk
cache serves them to every new process.

Imported only through :func:`fvvgraph.detector.matching.engine.screen.screen_kernels`; the module
docstring of :mod:`fvvgraph.detector.matching.engine.screen` says what they compute and why.

Each kernel has a C twin of the same name in ``_c/`` (``bound.c``, ``screen.c``, ``refine.c``),
which a machine with a C compiler runs instead (:mod:`._aot`): a change here is made there too;
the engine's tests run both and hold them to each other.
"""

from __future__ import annotations

import numba
import numpy as np

from fvvgraph.detector.matching.engine._numba_kernels import cell_complete
from fvvgraph.detector.matching.engine.screen_layout import PRUNED
from fvvgraph.detector.matching.engine.screen_layout import SCREEN_CHUNK as _CHUNK

# No approximate functions ('afn'): square roots stay correctly rounded, as the error budget
# assumes; contraction and reassociation are inside it.
_fast = numba.njit(nogil=True, cache=True, boundscheck=False,
                   fastmath={"contract", "reassoc", "nsz", "arcp"})
_jit = numba.njit(nogil=True, cache=True, boundscheck=False)


@_fast
def pivot_bound(grid_a, usable_a, grid_b, usable_b, radii_b, gi0, gj0, gj1, pivot, slope, co,
                best, block_min):  # pragma: no cover
    # The column half of the pivot bound (bounds.py) of matrix cells in rows from gi0 (as
    # many pivot rows as best has) and columns [gj0, gj1): D on the pivot pairs around them
    # (float32 sums of the pivots' window means, made smaller by 2**-16 of themselves, which
    # covers their rounding; -inf where a pivot's window leaves its clip), then for each
    # pivot row a (from gi0 // pivot) and ring column x = gj - co the better of the two
    # column pivots around gj less gj's distances to them, into best[a, x] (inf at ring
    # columns outside [gj0, gj1)), and into block_min[a, blk] the least of best[a] over ring
    # block blk's columns. A cell's bound is then the better of its two row pivots' best less
    # its row frame's distances to them (window_bound), and every cell of a block is at least
    # the same of block_min.
    n_joints = grid_a.shape[1]
    na, n_cols = best.shape
    n_blocks = block_min.shape[1]
    a0 = gi0 // pivot
    b0 = gj0 // pivot
    nb = (gj1 - 1) // pivot + 2 - b0
    grid = np.empty((na, nb), np.float32)
    acc = np.empty(nb, np.float32)
    scale = np.float32(1.0 - 2.0**-16)
    inf = np.float32(np.inf)
    for a in range(na):
        acc[:] = 0.0
        for k in range(n_joints):
            xr = grid_a[0, k, a0 + a]
            xy = grid_a[1, k, a0 + a]
            rr = grid_b[0, k, b0:b0 + nb]
            yy = grid_b[1, k, b0:b0 + nb]
            for b in range(nb):
                dr = abs(xr - rr[b])
                dy = abs(xy - yy[b])
                acc[b] += max(max(dr, dy), (dr + dy) * slope)
        ok = usable_a[a0 + a]
        for b in range(nb):
            grid[a, b] = acc[b] * scale if ok and usable_b[b0 + b] else -inf
    x0 = gj0 - co
    width = gj1 - gj0
    lo_b = radii_b[0, gj0:gj1]
    hi_b = radii_b[1, gj0:gj1]
    column_pivot = np.empty(width, np.int64)  # each column's pivot at or below it, in grid
    for x in range(width):
        column_pivot[x] = (gj0 + x) // pivot - b0
    for a in range(na):
        row = best[a]
        row[:x0] = inf
        row[x0 + width:] = inf
        g = grid[a]
        dest = row[x0:x0 + width]
        for x in range(width):
            b = column_pivot[x]
            dest[x] = max(g[b] - lo_b[x], g[b + 1] - hi_b[x])
        for blk in range(n_blocks):
            least = inf
            for x in range(blk * _CHUNK, min(n_cols, (blk + 1) * _CHUNK)):
                least = min(least, row[x])
            block_min[a, blk] = least

@_fast
def tap_bound(ra32, ya32, rb32, yb32, i, j, window):  # pragma: no cover
    # The per-cell bound of cell (i, j) averaged over the window taps inside the matrix, as
    # the temporal filter averages the scores (a cell where a window leaves a clip).
    n_joints, n_a = ra32.shape
    n_b = rb32.shape[1]
    half = np.float32(0.70710677)
    total = np.float32(0.0)
    count = 0
    for s in range(-window, window + 1):
        if i + s < 0 or j + s < 0 or i + s >= n_a or j + s >= n_b:
            continue
        count += 1
        for k in range(n_joints):
            dr = abs(ra32[k, i + s] - rb32[k, j + s])
            dy = abs(ya32[k, i + s] - yb32[k, j + s])
            total += max(max(dr, dy), (dr + dy) * half)
    return total / np.float32(count) if count else np.float32(0.0)


@_fast
def window_bound(ring, cutoff32, radii_a, best, block_min, gi0, pivot, rows_a, weight_a, ra32,
                 ya32, means_b, weight_b, rb32, yb32, r0, c0, ro, co, window, same, has_offset,
                 offset, self_exclusion, need, blocks):  # pragma: no cover
    # The bounds of the ring's cells that may matter (matrix cell (gi, gj) at
    # ring[gi - ro, gj - co], which the caller fills with PRUNED inside the matrix and inf
    # outside). Per ring row and block of _CHUNK columns: the pivot bound of the whole block
    # (pivot_bound's block_min less the row frame's radii_a) first; in a block it leaves open,
    # each cell's pivot bound (best); where one is at most cutoff32 (a float32, so that the
    # tests vectorise: the caller rounds the cutoff down) the window bound
    # sum_j h(mean r_a - mean r_b, mean y_a - mean y_b) of bounds.py raises every cell's
    # bound (the frames' window means: rows_a (F, 2, J) for the rows, frame by frame, and
    # means_b (2, J, F) for the columns; weight 0 where a window leaves the clip; there the
    # per-cell bound of ra32, ya32, rb32, yb32 (J, F), averaged over the taps inside, as the
    # window averages the scores). A block holding a cell at most the cutoff gets its
    # bounds, PRUNED above the cutoff; blocks marks those blocks, and need (rows of
    # the static block from matrix frame r0, columns in chunks of _CHUNK from matrix frame
    # c0) the chunks holding a window tap of a kept cell. Returns how many cells were kept.
    # Cells that are neither candidates nor a candidate's neighbour (same, has_offset, offset,
    # self_exclusion: the pair's trivial matches, as candidate_runs has them, less a cell's
    # border) matter to no test: they are never kept (a clip against itself keeps nearly every
    # cell near the diagonal, whose frames are a few frames apart, otherwise).
    nr, n_chunks = need.shape
    n_rows, n_cols = ring.shape
    n_blocks = blocks.shape[1]
    n_joints = rows_a.shape[2]
    n_a = weight_a.shape[0]
    n_b = weight_b.shape[0]
    a0 = gi0 // pivot
    pruned = np.float32(PRUNED)
    inf = np.float32(np.inf)
    half = np.float32(0.70710677)  # rounds below 1/sqrt 2: the bound stays a bound
    lb = np.empty(_CHUNK, np.float32)
    acc = np.empty(_CHUNK, np.float32)
    candidates = np.empty(n_blocks, np.int64)
    kept = 0
    for a in range(n_rows):
        gi = ro + a
        marks = blocks[a]
        marks[:] = False
        if gi < 0 or gi >= n_a:  # outside the matrix: inf, never kept
            continue
        p = gi // pivot - a0
        lo = radii_a[0, gi]
        hi = radii_a[1, gi]
        below = best[p]
        above = best[p + 1]
        least_below = block_min[p]
        least_above = block_min[p + 1]
        row = ring[a]
        bounded = weight_a[gi] > 0
        mine = rows_a[gi]
        # The row's matrix columns [skip_lo, skip_hi] that matter to no test (a candidate's
        # neighbour moves j - i by at most 2).
        if same:
            skip_lo, skip_hi = co - 1, gi + self_exclusion - 2
        elif has_offset:
            skip_lo = gi - offset - self_exclusion + 2
            skip_hi = gi - offset + self_exclusion - 2
        else:
            skip_lo, skip_hi = 0, -1
        # The blocks the pivots leave open, listed branch-free first (most are not; "<="
        # is false for NaN, inf - inf, where a block lies outside the matrix).
        n_open = 0
        for blk in range(n_blocks):
            candidates[n_open] = blk
            n_open += max(least_below[blk] - lo, least_above[blk] - hi) <= cutoff32
        for q in range(n_open):
            blk = candidates[q]
            x0 = blk * _CHUNK
            width = min(_CHUNK, n_cols - x0)
            g0 = co + x0
            if skip_lo <= g0 and g0 + width - 1 <= skip_hi:
                continue
            # A whole block of columns inside the matrix whose windows, and the row's, lie
            # inside the clips (the weights are 1 on one run of frames: its two ends tell).
            if (bounded and width == _CHUNK and g0 >= 0 and g0 + _CHUNK <= n_b
                    and weight_b[g0] > 0 and weight_b[g0 + _CHUNK - 1] > 0):
                open_ = 0  # branch-free
                for t in range(_CHUNK):
                    v = max(below[x0 + t] - lo, above[x0 + t] - hi)
                    lb[t] = v
                    open_ += v <= cutoff32
                if open_ == 0:
                    continue
                acc[:] = 0.0
                for k in range(n_joints):
                    rak = mine[0, k]
                    yak = mine[1, k]
                    rb = means_b[0, k, g0:g0 + _CHUNK]
                    yb = means_b[1, k, g0:g0 + _CHUNK]
                    for t in range(_CHUNK):
                        dr = abs(rak - rb[t])
                        dy = abs(yak - yb[t])
                        acc[t] += max(max(dr, dy), (dr + dy) * half)
                for t in range(_CHUNK):
                    lb[t] = max(lb[t], acc[t])
            else:  # at the ring's edge (columns outside the matrix stay inf) or a clip's
                for t in range(width):
                    gj = g0 + t
                    if gj < 0 or gj >= n_b:
                        lb[t] = inf
                        continue
                    v = max(below[x0 + t] - lo, above[x0 + t] - hi)
                    if v <= cutoff32:
                        if bounded and weight_b[gj] > 0:
                            total = np.float32(0.0)
                            for k in range(n_joints):
                                dr = abs(mine[0, k] - means_b[0, k, gj])
                                dy = abs(mine[1, k] - means_b[1, k, gj])
                                total += max(max(dr, dy), (dr + dy) * half)
                        else:
                            total = tap_bound(ra32, ya32, rb32, yb32, gi, gj, window)
                        v = max(v, total)
                    lb[t] = v
            if g0 <= skip_hi and skip_lo <= g0 + width - 1:  # a block across those columns
                for t in range(max(skip_lo - g0, 0), min(skip_hi - g0 + 1, width)):
                    if lb[t] != inf:  # cells outside the matrix stay inf
                        lb[t] = pruned
            count = 0
            for t in range(width):  # branch-free
                count += lb[t] <= cutoff32
            if count == 0:  # the block's cells keep PRUNED
                continue
            seg = row[x0:x0 + width]
            first = -1
            last = -1
            for t in range(width):
                v = lb[t]
                if v <= cutoff32:
                    seg[t] = v
                    if first < 0:
                        first = t
                    last = t
                elif v != inf:
                    seg[t] = pruned
            marks[blk] = True
            kept += count
            for s in range(-window, window + 1):
                bi = gi + s - r0
                if bi < 0 or bi >= nr:
                    continue
                shift = g0 + s - c0  # ring column x0 + t is block column t + shift
                y0 = max(first + shift, 0)
                y1 = min(last + shift, n_chunks * _CHUNK - 1)
                for ch in range(y0 // _CHUNK, y1 // _CHUNK + 1):
                    need[bi, ch] = True
    return kept

@_fast
def block32(ca, ca32, na, r0, r1, cols, ch0, nc, need, out, degen):  # pragma: no cover
    # Static scores of rows [r0, r1) x columns [ch0 * _CHUNK, ch0 * _CHUNK + nc) of the
    # clip laid out by chunks (cols: FrameFeatures.chunks) into out (float32), for the chunks
    # need[i - r0, chunk - ch0] marks (others stay unwritten); returns how many cells are
    # degenerate:
    # degen marks cells whose yaw may be ill-conditioned: hypot(A, B) <= 1e-4 |r_a| |r_b|
    # (na and the norms: the frames' radius norms), which holds wherever the double
    # kernel's test hypot(A, B) <= 1e-4 sum r_a r_b does (Cauchy-Schwarz), and costs no
    # sum per pair. A chunk's loops have a fixed length: they vectorise without remainder.
    x64, z64, x32, y32, z32, norm = cols
    n_joints = ca.shape[1]
    n_chunks = need.shape[1]
    n_degen = 0
    big_a = np.empty(_CHUNK)
    big_b = np.empty(_CHUNK)
    cs = np.empty(_CHUNK, np.float32)
    sn = np.empty(_CHUNK, np.float32)
    acc = np.empty(_CHUNK, np.float32)
    one = np.float32(1.0)
    tiny = np.float32(1e-30)
    for i in range(r0, r1):
        nai = na[i]
        for c in range(n_chunks):
            if not need[i - r0, c]:
                continue
            ch = ch0 + c
            big_a[:] = 0.0
            big_b[:] = 0.0
            bx = x64[ch]
            bz = z64[ch]
            for k in range(n_joints):
                ax = ca[0, k, i]
                az = ca[2, k, i]
                for j in range(_CHUNK):
                    big_a[j] += ax * bx[k, j] + az * bz[k, j]
                    big_b[j] += ax * bz[k, j] - az * bx[k, j]
            nbv = norm[ch]
            for j in range(_CHUNK):
                a32 = np.float32(big_a[j])
                b32 = np.float32(big_b[j])
                # Branch-free: A = B = 0 is degenerate (recomputed) unless every radius is
                # 0, and then the yaw changes nothing.
                inv = one / np.sqrt(max(a32 * a32 + b32 * b32, tiny))
                cs[j] = a32 * inv
                sn[j] = b32 * inv
                acc[j] = 0.0
            px = x32[ch]
            py = y32[ch]
            pz = z32[ch]
            for k in range(n_joints):
                ax = ca32[0, k, i]
                ay = ca32[1, k, i]
                az = ca32[2, k, i]
                for j in range(_CHUNK):
                    dx = ax - (cs[j] * px[k, j] + sn[j] * pz[k, j])
                    dz = az - (cs[j] * pz[k, j] - sn[j] * px[k, j])
                    dy = ay - py[k, j]
                    acc[j] += np.sqrt(dx * dx + dy * dy + dz * dz)
            base = c * _CHUNK
            width = min(_CHUNK, nc - base)
            row = out[i - r0]
            drow = degen[i - r0]
            for j in range(width):
                row[base + j] = acc[j]
                r2 = big_a[j] * big_a[j] + big_b[j] * big_b[j]
                gg = nai * nbv[j]
                bad = gg > 0.0 and r2 <= 1e-8 * gg * gg
                drow[base + j] = bad
                n_degen += bad
    return n_degen

@_fast
def window32(static, r0, c0, gi0, gi1, gj0, gj1, window, ring, ro, co,
             blocks):  # pragma: no cover
    # Filtered scores of matrix cells [gi0, gi1) x [gj0, gj1) into ring[gi - ro, gj - co]
    # from a block without NaN that starts at matrix frame (r0, c0) and holds every window
    # tap inside the matrix, for the ring blocks (rows x columns in blocks of _CHUNK) that
    # blocks marks; cells marked PRUNED keep their mark. Rows are summed tap by tap over
    # contiguous column runs.
    nr, nc = static.shape
    n_blocks = blocks.shape[1]
    total = np.empty(gj1 - gj0, np.float32)
    for gi in range(gi0, gi1):
        marks = blocks[gi - ro]
        s_lo = max(-window, r0 - gi)
        s_hi = min(window, r0 + nr - 1 - gi)
        blk = 0
        while blk < n_blocks:
            if not marks[blk]:
                blk += 1
                continue
            end = blk + 1
            while end < n_blocks and marks[end]:
                end += 1
            # Matrix columns of ring blocks [blk, end).
            ga = max(gj0, co + blk * _CHUNK)
            gb = min(gj1, co + end * _CHUNK)
            blk = end
            if gb <= ga:
                continue
            width = gb - ga
            acc0 = total[:width]
            acc0[:] = 0.0
            for s in range(s_lo, s_hi + 1):
                lo = max(ga, c0 - s)
                hi = min(gb, c0 + nc - s)
                # Views, so that the loops index from 0: numba then knows no index is
                # negative (no wrap-around test) and the loop vectorises.
                src = static[gi - r0 + s, lo - c0 + s:hi - c0 + s]
                acc = acc0[lo - ga:hi - ga]
                for k in range(hi - lo):
                    acc[k] += src[k]
            dest = ring[gi - ro, ga - co:gb - co]
            for k in range(width):
                # Taps s in [s_lo, s_hi] whose column gj + s lies in the block.
                gj = ga + k
                count = min(s_hi, c0 + nc - 1 - gj) - max(s_lo, c0 - gj) + 1
                if dest[k] != PRUNED:  # cells the bound ruled out keep their mark
                    dest[k] = acc0[k] / np.float32(count) if count > 0 else np.inf

@_jit
def candidate_runs(i, j0, j1, same, has_offset, offset, self_exclusion,
                   runs):  # pragma: no cover
    # The candidate columns of row i within [j0, j1) as up to two runs [lo, hi) in runs
    # (a clip against itself: j - i > self_exclusion; two clips of one take:
    # |i - (j + offset)| > self_exclusion); returns how many.
    if same:
        lo = max(j0, i + self_exclusion + 1)
        runs[0, 0], runs[0, 1] = lo, max(lo, j1)
        return 1
    if has_offset:
        # Excluded: i - offset - self_exclusion <= j <= i - offset + self_exclusion.
        cut_lo, cut_hi = i - offset - self_exclusion, i - offset + self_exclusion + 1
        runs[0, 0], runs[0, 1] = j0, max(j0, min(j1, cut_lo))
        runs[1, 0], runs[1, 1] = min(j1, max(j0, cut_hi)), j1
        return 2
    runs[0, 0], runs[0, 1] = j0, j1
    return 1

@_fast
def row_stats(values, low_cut, high_cut):  # pragma: no cover
    # (finite cells, cells below low_cut, smallest value, any cell <= high_cut) of a run;
    # branch-free, so that it vectorises (most rows hold nothing near the threshold).
    n = 0
    below = 0
    smallest = np.float32(np.inf)
    near = 0
    for k in range(values.shape[0]):
        v = values[k]
        n += v != np.inf
        below += v < low_cut
        smallest = min(smallest, v)
        near += v <= high_cut
    return n, below, smallest, near > 0

@_jit
def screen(ring, i0, i1, j0, j1, same, has_offset, offset, self_exclusion, local_minima,
           low, high, tol, blocks, cand_i, cand_j, cand_kind, ties):  # pragma: no cover
    # The tile's tests at margin tol on screened values (ring: the tile plus a one-cell
    # border; ring blocks of _CHUNK columns that blocks does not mark hold only PRUNED
    # cells). Records the cells to refine: kind bit 1 = band (may lie in [low, high]),
    # 2 = may be a match, 4 = may be the tile's best; ties = the neighbours (bits 0-7 in
    # _NEIGHBOURS order) a local-minimum test could not decide. Returns (candidates,
    # certainly below low, cells recorded). Each run of candidate cells is summed
    # branch-free first; only runs holding a cell near the band are walked cell by cell.
    n_cand = n_below = n_rec = 0
    best = np.inf
    runs = np.empty((2, 2), np.int64)
    low_cut = low - tol
    high_cut = high + tol
    n_blocks = blocks.shape[1]
    for i in range(i0, i1):
        row = ring[i - i0 + 1]
        marks = blocks[i - i0 + 1]
        for r in range(candidate_runs(i, j0, j1, same, has_offset, offset, self_exclusion,
                                      runs)):
            lo, hi = runs[r, 0], runs[r, 1]
            if hi <= lo:
                continue
            # Ring columns x = j - j0 + 1, walked block by block: unmarked blocks are
            # counted (every cell PRUNED: finite, above everything).
            x = lo - j0 + 1
            x_end = hi - j0 + 1
            near = False
            while x < x_end:
                blk = x // _CHUNK
                stop = min(x_end, (blk + 1) * _CHUNK)
                if blk < n_blocks and marks[blk]:
                    n, below, smallest, close = row_stats(row[x:stop], low_cut, high_cut)
                    n_cand += n
                    n_below += below
                    best = min(best, smallest)
                    near = near or close
                else:
                    n_cand += stop - x
                    best = min(best, PRUNED)
                x = stop
            if not near:
                continue
            for j in range(lo, hi):
                v = row[j - j0 + 1]
                if v > high_cut or v == np.inf:
                    continue
                kind = 0 if v < low_cut else 1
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
            row = ring[i - i0 + 1]
            for r in range(candidate_runs(i, j0, j1, same, has_offset, offset,
                                          self_exclusion, runs)):
                for j in range(runs[r, 0], runs[r, 1]):
                    if row[j - j0 + 1] <= limit:
                        cand_i[n_rec] = i
                        cand_j[n_rec] = j
                        cand_kind[n_rec] = 4
                        ties[n_rec] = 0
                        n_rec += 1
    return n_cand, n_below, n_rec

@_jit
def taps64(ca, ra, cb, rb, r0, c0, n_a, n_b, window, ii, jj, static, done,
           degen):  # pragma: no cover
    # Double-precision static scores of every window tap of matrix cells (ii[k], jj[k])
    # inside the matrix, into static (a block starting at matrix frame (r0, c0)), each tap
    # once (done marks those scored). degen marks ill-conditioned yaws, for the caller to
    # rescore exactly; returns how many new taps are degenerate. The double kernel's
    # formula, one cell at a time.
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
            total, bad = cell_complete(ca, ra, i, cb, rb, j)
            if bad:
                degen[bi, bj] = True
                n_degen += 1
            static[bi, bj] = total
    return n_degen

@_jit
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
