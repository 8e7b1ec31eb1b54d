/* Double-precision scores of complete frames: a block, scattered cells, the taps of cells'
 * windows and their means (see kernels.h, and docs/kernels.md for what they compute). */

#include "kernels.h"

/* block_complete's formula for one cell of frames with every joint (no masks, no translation:
 * the features are centred): (score, degenerate). */
/* ca (3, J, fa), ra (J, fa); cb (3, J, fb), rb (J, fb): (score, degenerate) of cell (i, j). */
static inline double cell_complete(const double *ca, const double *ra, i64 fa, i64 i,
                                   const double *cb, const double *rb, i64 fb, i64 j,
                                   i64 n_joints, int *degenerate) {
    double big_a = 0.0, big_b = 0.0, g = 0.0;
    for (i64 k = 0; k < n_joints; k++) {
        double ax = ca[k * fa + i], az = ca[(2 * n_joints + k) * fa + i];
        double bx = cb[k * fb + j], bz = cb[(2 * n_joints + k) * fb + j];
        big_a += ax * bx + az * bz;
        big_b += ax * bz - az * bx;
        g += ra[k * fa + i] * rb[k * fb + j];
    }
    double r = sqrt(big_a * big_a + big_b * big_b);
    double c = 1.0, s = 0.0;
    if (r > 0.0) {
        c = big_a / r;
        s = big_b / r;
    }
    double total = 0.0;
    for (i64 k = 0; k < n_joints; k++) {
        double bx = cb[k * fb + j], bz = cb[(2 * n_joints + k) * fb + j];
        double dx = ca[k * fa + i] - (c * bx + s * bz);
        double dz = ca[(2 * n_joints + k) * fa + i] - (c * bz - s * bx);
        double dy = ca[(n_joints + k) * fa + i] - cb[(n_joints + k) * fb + j];
        total += sqrt(dx * dx + dy * dy + dz * dz);
    }
    *degenerate = g > 0.0 && r <= FVV_DEGENERATE_RATIO * g;
    return total;
}

void fvv_block_complete(const double *ca, const double *ra, i64 fa, i64 r0, i64 r1,
                        const double *cb, const double *rb, i64 fb, i64 c0, i64 c1,
                        i64 n_joints, double *out, uint8_t *degen, i64 out_cols) {
    for (i64 i = r0; i < r1; i++) {
        for (i64 j = c0; j < c1; j++) {
            int bad;
            out[(i - r0) * out_cols + (j - c0)] =
                cell_complete(ca, ra, fa, i, cb, rb, fb, j, n_joints, &bad);
            degen[(i - r0) * out_cols + (j - c0)] = (uint8_t)bad;
        }
    }
}

/* cells() for frames with every joint, about twice as fast. */
void fvv_cells_complete(const double *ca, const double *ra, i64 fa, const i64 *ii,
                        const double *cb, const double *rb, i64 fb, const i64 *jj,
                        i64 n_joints, i64 n, double *out, uint8_t *degen) {
    for (i64 m = 0; m < n; m++) {
        int bad;
        out[m] = cell_complete(ca, ra, fa, ii[m], cb, rb, fb, jj[m], n_joints, &bad);
        degen[m] = (uint8_t)bad;
    }
}

/* Double-precision static scores of every window tap of matrix cells (ii[k], jj[k]) inside the
 * matrix, into static (a block starting at matrix frame (r0, c0)), each tap once (done marks
 * those scored). degen marks ill-conditioned yaws, for the caller to rescore exactly; returns
 * how many new taps are degenerate. The double kernel's formula, one cell at a time. */
/* st, done, degen (.., cols) from matrix frame (r0, c0). */
i64 fvv_taps64(const double *ca, const double *ra, i64 fa, const double *cb, const double *rb,
               i64 fb, i64 n_joints, i64 r0, i64 c0, i64 n_a, i64 n_b, i64 window,
               const i64 *ii, const i64 *jj, i64 n, double *st, uint8_t *done, uint8_t *degen,
               i64 cols) {
    i64 n_degen = 0;
    for (i64 m = 0; m < n; m++) {
        for (i64 s = -window; s < window + 1; s++) {
            i64 i = ii[m] + s, j = jj[m] + s;
            if (i < 0 || j < 0 || i >= n_a || j >= n_b) continue;
            i64 cell = (i - r0) * cols + (j - c0);
            if (done[cell]) continue;
            done[cell] = 1;
            int bad;
            double total = cell_complete(ca, ra, fa, i, cb, rb, fb, j, n_joints, &bad);
            if (bad) {
                degen[cell] = 1;
                n_degen++;
            }
            st[cell] = total;
        }
    }
    return n_degen;
}

/* Filtered scores of matrix cells (ii[k], jj[k]) from taps64's block; inf outside. */
/* st (.., cols) from matrix frame (r0, c0). */
void fvv_means64(const double *st, i64 cols, i64 r0, i64 c0, i64 n_a, i64 n_b, i64 window,
                 const i64 *ii, const i64 *jj, i64 n, double *out) {
    for (i64 m = 0; m < n; m++) {
        if (ii[m] < 0 || jj[m] < 0 || ii[m] >= n_a || jj[m] >= n_b) {
            out[m] = INFINITY;
            continue;
        }
        double total = 0.0;
        i64 count = 0;
        for (i64 s = -window; s < window + 1; s++) {
            i64 i = ii[m] + s, j = jj[m] + s;
            if (0 <= i && i < n_a && 0 <= j && j < n_b) {
                total += st[(i - r0) * cols + (j - c0)];
                count++;
            }
        }
        out[m] = total / (double)count;
    }
}
