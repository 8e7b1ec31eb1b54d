/* The double path of frames with missing joints (a cell's score, a block, scattered cells),
 * the temporal window of a block and the scan of a tile's cells: see kernels.h, and
 * docs/kernels.md for what they compute. Compiled without contraction: the same bits on
 * every CPU. */

#include "kernels.h"

/* ca (3, J, fa), va, ra (J, fa); cb (3, J, fb), vb, rb (J, fb): (score, degenerate) of cell
 * (i, j), NaN below 3 common joints. */
static inline double cell_masked(const double *ca, const uint8_t *va, const double *ra, i64 fa,
                                 i64 i, const double *cb, const uint8_t *vb, const double *rb,
                                 i64 fb, i64 j, i64 n_joints, int floor, int rescale,
                                 int *degenerate) {
    double n = 0.0;
    double sax = 0.0, say = 0.0, saz = 0.0, sbx = 0.0, sby = 0.0, sbz = 0.0;
    double big_a = 0.0, big_b = 0.0, g = 0.0;
    for (i64 k = 0; k < n_joints; k++) {
        if (va[k * fa + i] && vb[k * fb + j]) {
            double ax = ca[k * fa + i], ay = ca[(n_joints + k) * fa + i],
                   az = ca[(2 * n_joints + k) * fa + i];
            double bx = cb[k * fb + j], by = cb[(n_joints + k) * fb + j],
                   bz = cb[(2 * n_joints + k) * fb + j];
            n += 1.0;
            sax += ax;
            say += ay;
            saz += az;
            sbx += bx;
            sby += by;
            sbz += bz;
            big_a += ax * bx + az * bz;
            big_b += ax * bz - az * bx;
            g += ra[k * fa + i] * rb[k * fb + j];
        }
    }
    if (n < 3.0) {
        *degenerate = 0;
        return NAN;
    }
    double cos_t = big_a - (sax * sbx + saz * sbz) / n;
    double sin_t = big_b - (sax * sbz - saz * sbx) / n;
    g += (fabs(sax * sbx) + fabs(saz * sbz) + fabs(sax * sbz) + fabs(saz * sbx)) / n;
    double r = sqrt(cos_t * cos_t + sin_t * sin_t);
    double c = 1.0, s = 0.0;
    if (r > 0.0) {
        c = cos_t / r;
        s = sin_t / r;
    }
    *degenerate = g > 0.0 && r <= FVV_DEGENERATE_RATIO * g;
    double tx = (sax - c * sbx - s * sbz) / n;
    double tz = (saz + s * sbx - c * sbz) / n;
    double ty = floor ? 0.0 : (say - sby) / n;
    double total = 0.0;
    for (i64 k = 0; k < n_joints; k++) {
        if (va[k * fa + i] && vb[k * fb + j]) {
            double bx = cb[k * fb + j], bz = cb[(2 * n_joints + k) * fb + j];
            double dx = ca[k * fa + i] - (c * bx + s * bz) - tx;
            double dz = ca[(2 * n_joints + k) * fa + i] - (c * bz - s * bx) - tz;
            double dy = ca[(n_joints + k) * fa + i] - cb[(n_joints + k) * fb + j] - ty;
            total += sqrt(dx * dx + dy * dy + dz * dz);
        }
    }
    if (rescale) total *= (double)n_joints / n;
    return total;
}

/* out, degen (.., out_cols): rows [r0, r1) x columns [c0, c1). */
void fvv_block_masked(const double *ca, const uint8_t *va, const double *ra, i64 fa, i64 r0,
                      i64 r1, const double *cb, const uint8_t *vb, const double *rb, i64 fb,
                      i64 c0, i64 c1, i64 n_joints, int floor, int rescale, double *out,
                      uint8_t *degen, i64 out_cols) {
    for (i64 i = r0; i < r1; i++) {
        for (i64 j = c0; j < c1; j++) {
            int bad;
            out[(i - r0) * out_cols + (j - c0)] = cell_masked(ca, va, ra, fa, i, cb, vb, rb, fb,
                                                              j, n_joints, floor, rescale, &bad);
            degen[(i - r0) * out_cols + (j - c0)] = (uint8_t)bad;
        }
    }
}

void fvv_cells(const double *ca, const uint8_t *va, const double *ra, i64 fa, const i64 *ii,
               const double *cb, const uint8_t *vb, const double *rb, i64 fb, const i64 *jj,
               i64 n_joints, int floor, int rescale, i64 n, double *out, uint8_t *degen) {
    for (i64 m = 0; m < n; m++) {
        int bad;
        out[m] = cell_masked(ca, va, ra, fa, ii[m], cb, vb, rb, fb, jj[m], n_joints, floor,
                             rescale, &bad);
        degen[m] = (uint8_t)bad;
    }
}

/* Filtered scores of block cells [gi0, gi1) x [gj0, gj1) (matrix frames) into ring[gi - ro, gj
 * - co]; the block starts at matrix frame (r0, c0). inf where NaN. */
/* st (nr, nc) from matrix frame (r0, c0); ring (.., ring_cols) from (ro, co). */
void fvv_ring_filter(const double *st, i64 nr, i64 nc, i64 r0, i64 c0, i64 gi0, i64 gi1,
                     i64 gj0, i64 gj1, i64 window, double *ring, i64 ring_cols, i64 ro,
                     i64 co) {
    for (i64 gi = gi0; gi < gi1; gi++) {
        for (i64 gj = gj0; gj < gj1; gj++) {
            double total = 0.0;
            i64 count = 0;
            for (i64 s = -window; s < window + 1; s++) {
                i64 bi = gi - r0 + s, bj = gj - c0 + s;
                if (0 <= bi && bi < nr && 0 <= bj && bj < nc) {
                    double v = st[bi * nc + bj];
                    if (v == v) {
                        total += v;
                        count++;
                    }
                }
            }
            ring[(gi - ro) * ring_cols + (gj - co)] =
                count > 0 ? total / (double)count : INFINITY;
        }
    }
}

static inline int excluded(i64 i, i64 j, int same, int has_offset, i64 offset,
                           i64 self_exclusion) {
    if (same && j - i <= self_exclusion) return 1;
    i64 gap = i - (j + offset);
    return has_offset && (gap < 0 ? -gap : gap) <= self_exclusion;
}

/* One pass over a tile's cells (ring holds them with a one-cell border). Returns the counts
 * (candidates, below, band, matches, best) written to the output arrays. */
/* ring (.., ring_cols): the tile plus a one-cell border; counts gets (candidates, below,
 * band, matches, best). */
void fvv_scan(const double *ring, i64 ring_cols, i64 i0, i64 i1, i64 j0, i64 j1, i64 fb,
              int same, int has_offset, i64 offset, i64 self_exclusion, int local_minima,
              double low, double high, double tol, double *band_v, i64 *band_c, i64 *match_c,
              double *match_v, uint8_t *match_amb, i64 *best_c, double *best_v,
              i64 counts[5]) {
    i64 n_cand = 0, n_below = 0, n_band = 0, n_match = 0;
    double best = INFINITY;
    for (i64 i = i0; i < i1; i++) {
        for (i64 j = j0; j < j1; j++) {
            if (excluded(i, j, same, has_offset, offset, self_exclusion)) continue;
            double v = ring[(i - i0 + 1) * ring_cols + (j - j0 + 1)];
            if (v == INFINITY) continue;
            n_cand++;
            i64 flat = i * fb + j;
            if (v < low - tol) {
                n_below++;
            } else if (v <= high + tol) {
                band_v[n_band] = v;
                band_c[n_band] = flat;
                n_band++;
            }
            if (v < best) best = v;
            if (v > high + tol) continue;
            int ties = 0; /* bit k: neighbour k (NEIGHBOURS order) too close to tell */
            if (local_minima) {
                int not_min = 0, bit = 0;
                for (int di = -1; di < 2; di++) {
                    for (int dj = -1; dj < 2; dj++) {
                        if (di == 0 && dj == 0) continue;
                        double nb = ring[(i - i0 + 1 + di) * ring_cols + (j - j0 + 1 + dj)];
                        if (v > nb + 2 * tol)
                            not_min = 1;
                        else if (v >= nb - 2 * tol && tol > 0.0)
                            ties |= 1 << bit;
                        bit++;
                    }
                }
                if (not_min) continue;
            }
            match_c[n_match] = flat;
            match_v[n_match] = v;
            match_amb[n_match] = (uint8_t)ties;
            n_match++;
        }
    }
    i64 n_best = 0;
    if (n_cand) {
        for (i64 i = i0; i < i1; i++) {
            for (i64 j = j0; j < j1; j++) {
                if (excluded(i, j, same, has_offset, offset, self_exclusion)) continue;
                double v = ring[(i - i0 + 1) * ring_cols + (j - j0 + 1)];
                if (v != INFINITY && v <= best + 2 * tol) {
                    best_c[n_best] = i * fb + j;
                    best_v[n_best] = v;
                    n_best++;
                }
            }
        }
    }
    counts[0] = n_cand;
    counts[1] = n_below;
    counts[2] = n_band;
    counts[3] = n_match;
    counts[4] = n_best;
}
