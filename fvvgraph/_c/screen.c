/* The single-precision screen of a tile (its static scores, their window, the candidates'
 * runs and tests): see kernels.h, and engine/screened.py for what they compute. */

#include <stdlib.h>

#include "kernels.h"

/* Static scores of rows [r0, r1) x columns [ch0 * CHUNK, ch0 * CHUNK + nc) of the clip laid
 * out by chunks (cols: FrameFeatures.chunks) into out (float32), for the chunks need[i - r0,
 * chunk - ch0] marks (others stay unwritten); returns how many cells are degenerate: degen
 * marks cells whose yaw may be ill-conditioned: hypot(A, B) <= 1e-4 |r_a| |r_b| (na and the
 * norms: the frames' radius norms), which holds wherever the double kernel's test hypot(A, B)
 * <= 1e-4 sum r_a r_b does (Cauchy-Schwarz), and costs no sum per pair. A chunk's loops have a
 * fixed length: they vectorise without remainder. */
/* ca (3, J, fa), ca32 (3, J, fa), na (fa); the columns by chunk: x64, z64, x32, y32, z32
 * (chunks, J, CHUNK), norm (chunks, CHUNK); need (r1 - r0, n_chunks); out, degen
 * (r1 - r0, out_cols). */
i64 fvv_block32(const double *ca, const float *ca32, i64 n_joints, i64 fa, const double *na,
                i64 r0, i64 r1, const double *x64, const double *z64, const float *x32,
                const float *y32, const float *z32, const double *norm, i64 ch0, i64 nc,
                const uint8_t *need, i64 n_chunks, float *out, uint8_t *degen, i64 out_cols) {
    i64 per_chunk = n_joints * CHUNK;
    double big_a[FVV_CHUNK], big_b[FVV_CHUNK];
    float cs[FVV_CHUNK], sn[FVV_CHUNK], acc[FVV_CHUNK];
    const float one = 1.0f, tiny = (float)1e-30;
    i64 n_degen = 0;
    for (i64 i = r0; i < r1; i++) {
        double nai = na[i];
        for (i64 c = 0; c < n_chunks; c++) {
            if (!need[(i - r0) * n_chunks + c]) continue;
            i64 ch = ch0 + c;
            for (i64 j = 0; j < CHUNK; j++) big_a[j] = big_b[j] = 0.0;
            const double *bx = x64 + ch * per_chunk, *bz = z64 + ch * per_chunk;
            for (i64 k = 0; k < n_joints; k++) {
                double ax = ca[k * fa + i], az = ca[(2 * n_joints + k) * fa + i];
                const double *bxk = bx + k * CHUNK, *bzk = bz + k * CHUNK;
                for (i64 j = 0; j < CHUNK; j++) {
                    big_a[j] += ax * bxk[j] + az * bzk[j];
                    big_b[j] += ax * bzk[j] - az * bxk[j];
                }
            }
            const double *nbv = norm + ch * CHUNK;
            for (i64 j = 0; j < CHUNK; j++) {
                float a32 = (float)big_a[j], b32 = (float)big_b[j];
                /* Branch-free: A = B = 0 is degenerate (recomputed) unless every radius is 0,
                 * and then the yaw changes nothing. */
                float inv = one / sqrtf(max32(a32 * a32 + b32 * b32, tiny));
                cs[j] = a32 * inv;
                sn[j] = b32 * inv;
                acc[j] = 0.0f;
            }
            const float *px = x32 + ch * per_chunk, *py = y32 + ch * per_chunk,
                        *pz = z32 + ch * per_chunk;
            for (i64 k = 0; k < n_joints; k++) {
                float ax = ca32[k * fa + i], ay = ca32[(n_joints + k) * fa + i],
                      az = ca32[(2 * n_joints + k) * fa + i];
                const float *pxk = px + k * CHUNK, *pyk = py + k * CHUNK, *pzk = pz + k * CHUNK;
                for (i64 j = 0; j < CHUNK; j++) {
                    float dx = ax - (cs[j] * pxk[j] + sn[j] * pzk[j]);
                    float dz = az - (cs[j] * pzk[j] - sn[j] * pxk[j]);
                    float dy = ay - pyk[j];
                    acc[j] += sqrtf(dx * dx + dy * dy + dz * dz);
                }
            }
            i64 base = c * CHUNK;
            i64 width = imin(CHUNK, nc - base);
            float *row = out + (i - r0) * out_cols;
            uint8_t *drow = degen + (i - r0) * out_cols;
            for (i64 j = 0; j < width; j++) {
                row[base + j] = acc[j];
                double r2 = big_a[j] * big_a[j] + big_b[j] * big_b[j];
                double gg = nai * nbv[j];
                int bad = gg > 0.0 && r2 <= 1e-8 * gg * gg;
                drow[base + j] = (uint8_t)bad;
                n_degen += bad;
            }
        }
    }
    return n_degen;
}

/* Filtered scores of matrix cells [gi0, gi1) x [gj0, gj1) into ring[gi - ro, gj - co] from a
 * block without NaN that starts at matrix frame (r0, c0) and holds every window tap inside the
 * matrix, for the ring blocks (rows x columns in blocks of CHUNK) that blocks marks; cells
 * marked PRUNED keep their mark. Rows are summed tap by tap over contiguous column runs. */
/* st (nr, nc) from matrix frame (r0, c0); ring (.., ring_cols) from (ro, co); blocks
 * (.., n_blocks). */
int fvv_window32(const float *st, i64 nr, i64 nc, i64 r0, i64 c0, i64 gi0, i64 gi1, i64 gj0,
                 i64 gj1, i64 window, float *ring, i64 ring_cols, i64 ro, i64 co,
                 const uint8_t *blocks, i64 n_blocks) {
    float *total = malloc(sizeof(float) * (size_t)imax(gj1 - gj0, 1));
    if (!total) return -1;
    for (i64 gi = gi0; gi < gi1; gi++) {
        const uint8_t *marks = blocks + (gi - ro) * n_blocks;
        i64 s_lo = imax(-window, r0 - gi), s_hi = imin(window, r0 + nr - 1 - gi);
        i64 blk = 0;
        while (blk < n_blocks) {
            if (!marks[blk]) {
                blk++;
                continue;
            }
            i64 end = blk + 1;
            while (end < n_blocks && marks[end]) end++;
            /* Matrix columns of ring blocks [blk, end). */
            i64 ga = imax(gj0, co + blk * CHUNK), gb = imin(gj1, co + end * CHUNK);
            blk = end;
            if (gb <= ga) continue;
            i64 width = gb - ga;
            for (i64 k = 0; k < width; k++) total[k] = 0.0f;
            for (i64 s = s_lo; s < s_hi + 1; s++) {
                i64 lo = imax(ga, c0 - s), hi = imin(gb, c0 + nc - s);
                const float *src = st + (gi - r0 + s) * nc + (lo - c0 + s);
                float *acc = total + (lo - ga);
                for (i64 k = 0; k < hi - lo; k++) acc[k] += src[k];
            }
            float *dest = ring + (gi - ro) * ring_cols + (ga - co);
            for (i64 k = 0; k < width; k++) {
                /* Taps s in [s_lo, s_hi] whose column gj + s lies in the block. */
                i64 gj = ga + k;
                i64 count = imin(s_hi, c0 + nc - 1 - gj) - imax(s_lo, c0 - gj) + 1;
                if ((double)dest[k] != FVV_PRUNED) /* cells the bound ruled out keep it */
                    dest[k] = count > 0 ? total[k] / (float)count : (float)INFINITY;
            }
        }
    }
    free(total);
    return 0;
}

/* The candidate columns of row i within [j0, j1) as up to two runs [lo, hi) in runs (a clip
 * against itself: j - i > self_exclusion; two clips of one take: |i - (j + offset)| >
 * self_exclusion); returns how many. */
/* The candidate columns of row i within [j0, j1) as up to two runs [lo, hi); how many. */
static inline int candidate_runs(i64 i, i64 j0, i64 j1, int same, int has_offset, i64 offset,
                                 i64 self_exclusion, i64 runs[2][2]) {
    if (same) {
        i64 lo = imax(j0, i + self_exclusion + 1);
        runs[0][0] = lo;
        runs[0][1] = imax(lo, j1);
        return 1;
    }
    if (has_offset) {
        /* Excluded: i - offset - self_exclusion <= j <= i - offset + self_exclusion. */
        i64 cut_lo = i - offset - self_exclusion, cut_hi = i - offset + self_exclusion + 1;
        runs[0][0] = j0;
        runs[0][1] = imax(j0, imin(j1, cut_lo));
        runs[1][0] = imin(j1, imax(j0, cut_hi));
        runs[1][1] = j1;
        return 2;
    }
    runs[0][0] = j0;
    runs[0][1] = j1;
    return 1;
}

/* The tile's tests at margin tol on screened values (ring: the tile plus a one-cell border;
 * ring blocks of CHUNK columns that blocks does not mark hold only PRUNED cells). Records the
 * cells to refine: kind bit 1 = band (may lie in [low, high]), 2 = may be a match, 4 = may be
 * the tile's best; ties = the neighbours (bits 0-7 in NEIGHBOURS order) a local-minimum test
 * could not decide. Returns (candidates, certainly below low, cells recorded). Each run of
 * candidate cells is summed branch-free first; only runs holding a cell near the band are
 * walked cell by cell. */
/* ring (.., ring_cols): the tile plus a one-cell border; blocks (.., n_blocks); counts gets
 * (candidates, certainly below low, cells recorded). */
void fvv_screen(const float *ring, i64 ring_cols, i64 i0, i64 i1, i64 j0, i64 j1, int same,
                int has_offset, i64 offset, i64 self_exclusion, int local_minima, double low,
                double high, double tol, const uint8_t *blocks, i64 n_blocks, i64 *cand_i,
                i64 *cand_j, uint8_t *cand_kind, uint8_t *ties, i64 counts[3]) {
    i64 n_cand = 0, n_below = 0, n_rec = 0;
    double best = INFINITY;
    i64 runs[2][2];
    double low_cut = low - tol, high_cut = high + tol;
    for (i64 i = i0; i < i1; i++) {
        const float *row = ring + (i - i0 + 1) * ring_cols;
        const uint8_t *marks = blocks + (i - i0 + 1) * n_blocks;
        int n_runs = candidate_runs(i, j0, j1, same, has_offset, offset, self_exclusion, runs);
        for (int r = 0; r < n_runs; r++) {
            i64 lo = runs[r][0], hi = runs[r][1];
            if (hi <= lo) continue;
            /* Ring columns x = j - j0 + 1, walked block by block: unmarked blocks are counted
             * (every cell PRUNED: finite, above everything). */
            i64 x = lo - j0 + 1, x_end = hi - j0 + 1;
            int near = 0;
            while (x < x_end) {
                i64 blk = floordiv(x, CHUNK);
                i64 stop = imin(x_end, (blk + 1) * CHUNK);
                if (blk < n_blocks && marks[blk]) {
                    /* row_stats: branch-free, so that it vectorises. */
                    i64 n = 0, below = 0, close = 0;
                    float smallest = (float)INFINITY;
                    for (i64 k = x; k < stop; k++) {
                        float v = row[k];
                        n += v != (float)INFINITY;
                        below += (double)v < low_cut;
                        smallest = min32(smallest, v);
                        close += (double)v <= high_cut;
                    }
                    n_cand += n;
                    n_below += below;
                    best = min64(best, (double)smallest);
                    near = near || close > 0;
                } else {
                    n_cand += stop - x;
                    best = min64(best, FVV_PRUNED);
                }
                x = stop;
            }
            if (!near) continue;
            for (i64 j = lo; j < hi; j++) {
                float v = row[j - j0 + 1];
                if ((double)v > high_cut || v == (float)INFINITY) continue;
                int kind = (double)v < low_cut ? 0 : 1;
                int tie = 0, maybe = 1;
                if (local_minima) {
                    int bit = 0;
                    for (int di = -1; di < 2; di++) {
                        for (int dj = -1; dj < 2; dj++) {
                            if (di == 0 && dj == 0) continue;
                            double nb =
                                (double)ring[(i - i0 + 1 + di) * ring_cols + (j - j0 + 1 + dj)];
                            if ((double)v > nb + 2 * tol)
                                maybe = 0;
                            else if ((double)v >= nb - 2 * tol)
                                tie |= 1 << bit;
                            bit++;
                        }
                    }
                }
                if (maybe) kind |= 2;
                if (kind) {
                    cand_i[n_rec] = i;
                    cand_j[n_rec] = j;
                    cand_kind[n_rec] = (uint8_t)kind;
                    ties[n_rec] = (uint8_t)(maybe ? tie : 0);
                    n_rec++;
                }
            }
        }
    }
    if (n_cand && best < FVV_PRUNED) {
        double limit = best + 2 * tol;
        for (i64 i = i0; i < i1; i++) {
            const float *row = ring + (i - i0 + 1) * ring_cols;
            int n_runs = candidate_runs(i, j0, j1, same, has_offset, offset, self_exclusion,
                                        runs);
            for (int r = 0; r < n_runs; r++) {
                for (i64 j = runs[r][0]; j < runs[r][1]; j++) {
                    if ((double)row[j - j0 + 1] <= limit) {
                        cand_i[n_rec] = i;
                        cand_j[n_rec] = j;
                        cand_kind[n_rec] = 4;
                        ties[n_rec] = 0;
                        n_rec++;
                    }
                }
            }
        }
    }
    counts[0] = n_cand;
    counts[1] = n_below;
    counts[2] = n_rec;
}
