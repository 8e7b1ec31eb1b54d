/* The BVH reader's kernels (motion_values, forward_kinematics: fvvgraph.io.bvh calls them),
 * which must give the numpy reader's numbers bit for bit: every value from the same IEEE
 * operations in the same order as fvvgraph.canonical_math's, so this file is compiled without
 * contraction (-ffp-contract=off) and nothing is reordered. FVV_COS, FVV_SIN (the canonical
 * series' coefficients) and FVV_DEG are canonical_math.py's (constants.h). */

#include <stdlib.h>

#include "constants.h"
#include "kernels.h"

/* Powers of ten that are exact doubles: mantissa / 10^k is then correctly rounded. */
static const double POW10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                 1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
#define MAX_DIGITS 15
#define MAX_DECIMALS 22

/* The MOTION lines (bytes; a line ends at '\n', '\r' or both, as Python's splitlines has it,
 * and blank lines are skipped) into out (n_frames, n_channels). Returns 0, or 1 when anything
 * is not plain decimal numbers (an exponent, nan, more digits than an exact double holds,
 * another character) or the lines do not hold n_frames rows of n_channels values: the caller's
 * general parser then reads the file and names the error. */
i64 fvv_motion_values(const uint8_t *data, i64 n, i64 n_frames, i64 n_channels, double *out) {
    i64 pos = 0, row = 0, col = 0;
    while (pos < n) {
        int c = data[pos];
        if (c == 10 || c == 13) {
            if (col != 0) {
                if (col != n_channels) return 1;
                row++;
                col = 0;
            }
            pos++;
            continue;
        }
        if (c == 32 || c == 9) {
            pos++;
            continue;
        }
        if (row >= n_frames || col >= n_channels) return 1;
        int negative = c == 45;
        if (c == 45 || c == 43) pos++;
        i64 mantissa = 0, digits = 0, decimals = -1; /* -1: no point yet */
        while (pos < n) {
            c = data[pos];
            if (48 <= c && c <= 57) {
                if (digits == MAX_DIGITS) return 1;
                mantissa = mantissa * 10 + (c - 48);
                digits++;
                if (decimals >= 0) decimals++;
            } else if (c == 46) {
                if (decimals >= 0) return 1;
                decimals = 0;
            } else if (c == 32 || c == 9 || c == 13 || c == 10) {
                break;
            } else {
                return 1;
            }
            pos++;
        }
        if (digits == 0 || decimals > MAX_DECIMALS) return 1;
        double value = (double)mantissa / POW10[imax(decimals, 0)];
        out[row * n_channels + col] = negative ? -value : value;
        col++;
    }
    if (col != 0) {
        if (col != n_channels) return 1;
        row++;
    }
    return row == n_frames ? 0 : 1;
}

static double horner(const double *coefficients, int size, double x) {
    double out = coefficients[size - 1];
    for (int k = size - 2; k >= 0; k--) out = out * x + coefficients[k];
    return out;
}

/* canonical_math.cos_sin_degrees of one angle: the same operations, one at a time. */
static void cos_sin_degrees(double x, double *c, double *s) {
    double k = rint(x / 90.0);
    double r = (x - 90.0 * k) * FVV_DEG;
    double r2 = r * r;
    double cosine = horner(FVV_COS, FVV_SERIES, r2);
    double sine = r * horner(FVV_SIN, FVV_SERIES, r2);
    i64 q = (i64)k % 4;
    if (q < 0) q += 4; /* Python's modulo */
    switch (q) {
    case 0: *c = cosine; *s = sine; break;
    case 1: *c = -sine; *s = cosine; break;
    case 2: *c = -cosine; *s = -sine; break;
    default: *c = sine; *s = -cosine; break;
    }
}

/* out[ro] = a[ra] @ b[rb] for 3x3 matrices stored as rows of 9, each entry summed in
 * canonical_math.matmul3's order. */
static void product(const double *a, const double *b, double *out) {
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            out[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
}

/* Joint j's channels k < n_channels[j] are MOTION
 * column columns[j] + k, a rotation (rotation[j, k]) or a position about/along axis[j, k]; out
 * (F, joints, 3) gets every joint's position. Matrices are rows of 9 (row-major). */
/* bvh._forward_kinematics, frame by frame: parents, n_channels, columns (n); offsets (n, 3);
 * rotation, axis (n, max_channels); values (frames, value_cols); out (frames, n, 3). -1 if it
 * could not allocate. */
int fvv_forward_kinematics(const i64 *parents, i64 n, const double *offsets,
                           const i64 *n_channels, const uint8_t *rotation, const i64 *axis,
                           i64 max_channels, const i64 *columns, const double *values,
                           i64 frames, i64 value_cols, double *out) {
    double *rot = malloc(sizeof(double) * 9 * (size_t)imax(n, 1));
    if (!rot) return -1;
    double work[3][9]; /* the joint's rotation so far, the next turn, their product */
    double t[3];
    for (i64 f = 0; f < frames; f++) {
        for (i64 j = 0; j < n; j++) {
            for (int i = 0; i < 3; i++) t[i] = offsets[j * 3 + i];
            int turned = 0;
            for (i64 k = 0; k < n_channels[j]; k++) {
                double v = values[f * value_cols + columns[j] + k];
                i64 a = axis[j * max_channels + k];
                if (!rotation[j * max_channels + k]) {
                    t[a] = v;
                    continue;
                }
                double c, s;
                cos_sin_degrees(v, &c, &s);
                int into = turned ? 1 : 0;
                for (int e = 0; e < 9; e++) work[into][e] = 0.0;
                i64 b = (a + 1) % 3, d = (a + 2) % 3;
                work[into][4 * a] = 1.0;
                work[into][4 * b] = c;
                work[into][4 * d] = c;
                work[into][3 * b + d] = -s;
                work[into][3 * d + b] = s;
                if (turned) {
                    product(work[0], work[1], work[2]);
                    for (int e = 0; e < 9; e++) work[0][e] = work[2][e];
                }
                turned = 1;
            }
            i64 p = parents[j];
            double *here = out + (f * n + j) * 3;
            if (p < 0) {
                for (int i = 0; i < 3; i++) here[i] = t[i];
                for (int e = 0; e < 9; e++)
                    rot[j * 9 + e] = turned ? work[0][e] : (e % 4 == 0 ? 1.0 : 0.0);
            } else {
                const double *parent = out + (f * n + p) * 3, *rp = rot + p * 9;
                for (int i = 0; i < 3; i++)
                    here[i] = parent[i] + (rp[3 * i] * t[0] + rp[3 * i + 1] * t[1]
                                           + rp[3 * i + 2] * t[2]);
                if (turned) {
                    product(rp, work[0], rot + j * 9);
                } else {
                    for (int e = 0; e < 9; e++) rot[j * 9 + e] = rp[e];
                }
            }
        }
    }
    free(rot);
    return 0;
}
