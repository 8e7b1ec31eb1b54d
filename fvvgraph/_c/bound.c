/* The lower bounds of a tile's cells (the pivot bound, a window's taps, the window bound):
 * see kernels.h, and docs/kernels.md and engine/screened.py for what they compute. */

#include <stdlib.h>
#include <string.h>

#include "kernels.h"

/* The column half of the pivot bound (bounds.py) of matrix cells in rows from gi0 (as many
 * pivot rows as best has) and columns [gj0, gj1): D on the pivot pairs around them (float32
 * sums of the pivots' window means, made smaller by 2**-16 of themselves, which covers their
 * rounding; -inf where a pivot's window leaves its clip), then for each pivot row a (from gi0
 * // pivot) and ring column x = gj - co the better of the two column pivots around gj less gj's
 * distances to them, into best[a, x] (inf at ring columns outside [gj0, gj1)), and into
 * block_min[a, blk] the least of best[a] over ring block blk's columns. A cell's bound is then
 * the better of its two row pivots' best less its row frame's distances to them (window_bound),
 * and every cell of a block is at least the same of block_min. */
/* grid_a (2, J, pivots_a), grid_b (2, J, pivots_b), radii_b (2, frames_b), best (na, n_cols),
 * block_min (na, n_blocks). */
int fvv_pivot_bound(const float *grid_a, i64 n_joints, i64 pivots_a, const uint8_t *usable_a,
                    const float *grid_b, i64 pivots_b, const uint8_t *usable_b,
                    const float *radii_b, i64 frames_b, i64 gi0, i64 gj0, i64 gj1, i64 pivot,
                    double slope, i64 co, float *best, i64 na, i64 n_cols, float *block_min,
                    i64 n_blocks) {
    i64 a0 = floordiv(gi0, pivot), b0 = floordiv(gj0, pivot);
    i64 nb = floordiv(gj1 - 1, pivot) + 2 - b0;
    i64 x0 = gj0 - co, width = gj1 - gj0;
    float *grid = malloc(sizeof(float) * (size_t)imax(na * nb, 1));
    float *acc = malloc(sizeof(float) * (size_t)imax(nb, 1));
    i64 *column_pivot = malloc(sizeof(i64) * (size_t)imax(width, 1)); /* in grid */
    if (!grid || !acc || !column_pivot) {
        free(grid);
        free(acc);
        free(column_pivot);
        return -1;
    }
    const float scale = (float)(1.0 - 0x1p-16);
    const float inf = (float)INFINITY;
    for (i64 a = 0; a < na; a++) {
        for (i64 b = 0; b < nb; b++) acc[b] = 0.0f;
        for (i64 k = 0; k < n_joints; k++) {
            float xr = grid_a[k * pivots_a + a0 + a];
            float xy = grid_a[(n_joints + k) * pivots_a + a0 + a];
            const float *rr = grid_b + k * pivots_b + b0;
            const float *yy = grid_b + (n_joints + k) * pivots_b + b0;
            for (i64 b = 0; b < nb; b++) {
                float dr = fabsf(xr - rr[b]), dy = fabsf(xy - yy[b]);
                /* (dr + dy) * slope is a double (slope is), and so is the max, and the sum
                 * before it is stored. */
                acc[b] = (float)((double)acc[b]
                                 + max64((double)max32(dr, dy), (double)(dr + dy) * slope));
            }
        }
        int ok = usable_a[a0 + a];
        for (i64 b = 0; b < nb; b++)
            grid[a * nb + b] = ok && usable_b[b0 + b] ? acc[b] * scale : -inf;
    }
    const float *lo_b = radii_b + gj0, *hi_b = radii_b + frames_b + gj0;
    for (i64 x = 0; x < width; x++) column_pivot[x] = floordiv(gj0 + x, pivot) - b0;
    for (i64 a = 0; a < na; a++) {
        float *row = best + a * n_cols;
        for (i64 x = 0; x < imin(x0, n_cols); x++) row[x] = inf;
        for (i64 x = x0 + width; x < n_cols; x++) row[x] = inf;
        const float *g = grid + a * nb;
        float *dest = row + x0;
        for (i64 x = 0; x < width; x++) {
            i64 b = column_pivot[x];
            dest[x] = max32(g[b] - lo_b[x], g[b + 1] - hi_b[x]);
        }
        for (i64 blk = 0; blk < n_blocks; blk++) {
            float least = inf;
            for (i64 x = blk * CHUNK; x < imin(n_cols, (blk + 1) * CHUNK); x++)
                least = min32(least, row[x]);
            block_min[a * n_blocks + blk] = least;
        }
    }
    free(grid);
    free(acc);
    free(column_pivot);
    return 0;
}

/* The per-cell bound of cell (i, j) averaged over the window taps inside the matrix, as the
 * temporal filter averages the scores (a cell where a window leaves a clip). */
/* ra32, ya32 (J, n_a), rb32, yb32 (J, n_b). */
static inline float tap_bound(const float *ra32, const float *ya32, i64 n_a, const float *rb32,
                              const float *yb32, i64 n_b, i64 n_joints, i64 i, i64 j,
                              i64 window) {
    const float half = (float)0.70710677;
    float total = 0.0f;
    i64 count = 0;
    for (i64 s = -window; s < window + 1; s++) {
        if (i + s < 0 || j + s < 0 || i + s >= n_a || j + s >= n_b) continue;
        count++;
        for (i64 k = 0; k < n_joints; k++) {
            float dr = fabsf(ra32[k * n_a + i + s] - rb32[k * n_b + j + s]);
            float dy = fabsf(ya32[k * n_a + i + s] - yb32[k * n_b + j + s]);
            total += max32(max32(dr, dy), (dr + dy) * half);
        }
    }
    return count ? total / (float)count : 0.0f;
}

/* The bounds of the ring's cells that may matter (matrix cell (gi, gj) at ring[gi - ro, gj -
 * co], which the caller fills with PRUNED inside the matrix and inf outside). Per ring row and
 * block of CHUNK columns: the pivot bound of the whole block (pivot_bound's block_min less the
 * row frame's radii_a) first; in a block it leaves open, each cell's pivot bound (best); where
 * one is at most cutoff32 (a float32, so that the tests vectorise: the caller rounds the cutoff
 * down) the window bound sum_j h(mean r_a - mean r_b, mean y_a - mean y_b) of bounds.py raises
 * every cell's bound (the frames' window means: rows_a (F, 2, J) for the rows, frame by frame,
 * and means_b (2, J, F) for the columns; weight 0 where a window leaves the clip; there the
 * per-cell bound of ra32, ya32, rb32, yb32 (J, F), averaged over the taps inside, as the window
 * averages the scores). A block holding a cell at most the cutoff gets its bounds, PRUNED above
 * the cutoff; blocks marks those blocks, and need (rows of the static block from matrix frame
 * r0, columns in chunks of CHUNK from matrix frame c0) the chunks holding a window tap of a
 * kept cell. Returns how many cells were kept. Cells that are neither candidates nor a
 * candidate's neighbour (same, has_offset, offset, self_exclusion: the pair's trivial matches,
 * as candidate_runs has them, less a cell's border) matter to no test: they are never kept (a
 * clip against itself keeps nearly every cell near the diagonal, whose frames are a few frames
 * apart, otherwise). */
/* ring (n_rows, n_cols), radii_a (2, n_a), best (.., best_cols), block_min (.., min_cols),
 * rows_a (n_a, 2, J), weight_a (n_a), ra32, ya32 (J, n_a), means_b (2, J, n_b), weight_b
 * (n_b), rb32, yb32 (J, n_b), need (nr, n_chunks), blocks (n_rows, n_blocks). */
i64 fvv_window_bound(float *ring, i64 n_rows, i64 n_cols, float cutoff32, const float *radii_a,
                     const float *best, const float *block_min, i64 best_cols, i64 min_cols,
                     i64 gi0, i64 pivot, const float *rows_a, i64 n_joints,
                     const float *weight_a, i64 n_a, const float *ra32, const float *ya32,
                     const float *means_b, const float *weight_b, i64 n_b, const float *rb32,
                     const float *yb32, i64 r0, i64 c0, i64 ro, i64 co, i64 window, int same,
                     int has_offset, i64 offset, i64 self_exclusion, uint8_t *need, i64 nr,
                     i64 n_chunks, uint8_t *blocks, i64 n_blocks) {
    i64 a0 = floordiv(gi0, pivot);
    const float pruned = (float)FVV_PRUNED;
    const float inf = (float)INFINITY;
    const float half = (float)0.70710677; /* rounds below 1/sqrt 2: the bound stays a bound */
    float lb[FVV_CHUNK], acc[FVV_CHUNK];
    i64 *candidates = malloc(sizeof(i64) * (size_t)imax(n_blocks, 1));
    if (!candidates) return -1;
    i64 kept = 0;
    for (i64 a = 0; a < n_rows; a++) {
        i64 gi = ro + a;
        uint8_t *marks = blocks + a * n_blocks;
        memset(marks, 0, (size_t)n_blocks);
        if (gi < 0 || gi >= n_a) continue; /* outside the matrix: inf, never kept */
        i64 p = floordiv(gi, pivot) - a0;
        float lo = radii_a[gi], hi = radii_a[n_a + gi];
        const float *below = best + p * best_cols, *above = best + (p + 1) * best_cols;
        const float *least_below = block_min + p * min_cols;
        const float *least_above = block_min + (p + 1) * min_cols;
        float *row = ring + a * n_cols;
        int bounded = weight_a[gi] > 0;
        const float *mine = rows_a + gi * 2 * n_joints;
        /* The row's matrix columns [skip_lo, skip_hi] that matter to no test. */
        i64 skip_lo = 0, skip_hi = -1;
        if (same) {
            skip_lo = co - 1;
            skip_hi = gi + self_exclusion - 2;
        } else if (has_offset) {
            skip_lo = gi - offset - self_exclusion + 2;
            skip_hi = gi - offset + self_exclusion - 2;
        }
        /* The blocks the pivots leave open, listed branch-free first. */
        i64 n_open = 0;
        for (i64 blk = 0; blk < n_blocks; blk++) {
            candidates[n_open] = blk;
            n_open += max32(least_below[blk] - lo, least_above[blk] - hi) <= cutoff32;
        }
        for (i64 q = 0; q < n_open; q++) {
            i64 blk = candidates[q];
            i64 x0 = blk * CHUNK;
            i64 width = imin(CHUNK, n_cols - x0);
            i64 g0 = co + x0;
            if (skip_lo <= g0 && g0 + width - 1 <= skip_hi) continue;
            if (bounded && width == CHUNK && g0 >= 0 && g0 + CHUNK <= n_b && weight_b[g0] > 0
                && weight_b[g0 + CHUNK - 1] > 0) {
                i64 open = 0; /* branch-free */
                for (i64 t = 0; t < CHUNK; t++) {
                    float v = max32(below[x0 + t] - lo, above[x0 + t] - hi);
                    lb[t] = v;
                    open += v <= cutoff32;
                }
                if (open == 0) continue;
                for (i64 t = 0; t < CHUNK; t++) acc[t] = 0.0f;
                for (i64 k = 0; k < n_joints; k++) {
                    float rak = mine[k], yak = mine[n_joints + k];
                    const float *rb = means_b + k * n_b + g0;
                    const float *yb = means_b + (n_joints + k) * n_b + g0;
                    for (i64 t = 0; t < CHUNK; t++) {
                        float dr = fabsf(rak - rb[t]), dy = fabsf(yak - yb[t]);
                        acc[t] += max32(max32(dr, dy), (dr + dy) * half);
                    }
                }
                for (i64 t = 0; t < CHUNK; t++) lb[t] = max32(lb[t], acc[t]);
            } else { /* at the ring's edge (columns outside the matrix stay inf) or a clip's */
                for (i64 t = 0; t < width; t++) {
                    i64 gj = g0 + t;
                    if (gj < 0 || gj >= n_b) {
                        lb[t] = inf;
                        continue;
                    }
                    float v = max32(below[x0 + t] - lo, above[x0 + t] - hi);
                    if (v <= cutoff32) {
                        float total;
                        if (bounded && weight_b[gj] > 0) {
                            total = 0.0f;
                            for (i64 k = 0; k < n_joints; k++) {
                                float dr = fabsf(mine[k] - means_b[k * n_b + gj]);
                                float dy = fabsf(mine[n_joints + k]
                                                 - means_b[(n_joints + k) * n_b + gj]);
                                total += max32(max32(dr, dy), (dr + dy) * half);
                            }
                        } else {
                            total = tap_bound(ra32, ya32, n_a, rb32, yb32, n_b, n_joints, gi, gj,
                                              window);
                        }
                        v = max32(v, total);
                    }
                    lb[t] = v;
                }
            }
            if (g0 <= skip_hi && skip_lo <= g0 + width - 1) { /* a block across those columns */
                for (i64 t = imax(skip_lo - g0, 0); t < imin(skip_hi - g0 + 1, width); t++)
                    if (lb[t] != inf) lb[t] = pruned; /* cells outside the matrix stay inf */
            }
            i64 count = 0; /* branch-free */
            for (i64 t = 0; t < width; t++) count += lb[t] <= cutoff32;
            if (count == 0) continue; /* the block's cells keep PRUNED */
            float *seg = row + x0;
            i64 first = -1, last = -1;
            for (i64 t = 0; t < width; t++) {
                float v = lb[t];
                if (v <= cutoff32) {
                    seg[t] = v;
                    if (first < 0) first = t;
                    last = t;
                } else if (v != inf) {
                    seg[t] = pruned;
                }
            }
            marks[blk] = 1;
            kept += count;
            for (i64 s = -window; s < window + 1; s++) {
                i64 bi = gi + s - r0;
                if (bi < 0 || bi >= nr) continue;
                i64 shift = g0 + s - c0; /* ring column x0 + t is block column t + shift */
                i64 y0 = imax(first + shift, 0);
                i64 y1 = imin(last + shift, n_chunks * CHUNK - 1);
                for (i64 ch = floordiv(y0, CHUNK); ch < floordiv(y1, CHUNK) + 1; ch++)
                    need[bi * n_chunks + ch] = 1;
            }
        }
    }
    free(candidates);
    return kept;
}
