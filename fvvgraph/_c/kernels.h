/* fvvgraph's compiled kernels (the extension fvvgraph._c_kernels): what they share.
 *
 * The match engine's (bound.c, screen.c: the single-precision screen of complete frames and
 * its bounds; refine.c, masked.c: the double-precision scores and scans) and the BVH
 * reader's (reader.c); module.c is their Python face: it checks every argument and releases the GIL while
 * a kernel runs; it also holds the pose models' denormal flush (the SSE control register). docs/kernels.md
 * says what each computes and which numpy code it is tested against.
 *
 * Floating point: nothing is reordered and square roots stay correctly rounded (no
 * fast-math; -fno-math-errno and -fno-trapping-math change no value). bound.c and screen.c
 * may contract products and sums into fused multiply-adds (-ffp-contract=fast): the engine's
 * error budget covers it (canonical.score_tolerance, screen.screen_tolerance). The others are
 * compiled without (-ffp-contract=off): refine.c and masked.c give the same bits on every
 * CPU, and reader.c the numpy reader's bits. setup.py sets the flags per source.
 *
 * Arrays are C-ordered, passed with the extents the kernels read; the kernels trust the
 * shapes their callers pass (the engine's and the reader's Python code). A kernel that
 * allocates returns -1 if it could not, else 0 or its count.
 */

#ifndef FVV_KERNELS_H
#define FVV_KERNELS_H

#include <math.h>
#include <stdint.h>

#include "constants.h"

typedef int64_t i64;

#define CHUNK ((i64)FVV_CHUNK)

/* Python's a // b, for b > 0. */
static inline i64 floordiv(i64 a, i64 b) {
    i64 q = a / b;
    return (a % b != 0 && a < 0) ? q - 1 : q;
}
static inline i64 imax(i64 a, i64 b) { return b > a ? b : a; }
static inline i64 imin(i64 a, i64 b) { return b < a ? b : a; }
static inline float max32(float a, float b) { return b > a ? b : a; }
static inline float min32(float a, float b) { return b < a ? b : a; }
static inline double max64(double a, double b) { return b > a ? b : a; }
static inline double min64(double a, double b) { return b < a ? b : a; }

/* bound.c: ring rows and columns of the pivot and window bounds. */
int fvv_pivot_bound(const float *grid_a, i64 n_joints, i64 pivots_a, const uint8_t *usable_a,
                    const float *grid_b, i64 pivots_b, const uint8_t *usable_b,
                    const float *radii_b, i64 frames_b, i64 gi0, i64 gj0, i64 gj1, i64 pivot,
                    double slope, i64 co, float *best, i64 na, i64 n_cols, float *block_min,
                    i64 n_blocks);
i64 fvv_window_bound(float *ring, i64 n_rows, i64 n_cols, float cutoff32, const float *radii_a,
                     const float *best, const float *block_min, i64 best_cols, i64 min_cols,
                     i64 gi0, i64 pivot, const float *rows_a, i64 n_joints,
                     const float *weight_a, i64 n_a, const float *ra32, const float *ya32,
                     const float *means_b, const float *weight_b, i64 n_b, const float *rb32,
                     const float *yb32, i64 r0, i64 c0, i64 ro, i64 co, i64 window, int same,
                     int has_offset, i64 offset, i64 self_exclusion, uint8_t *need, i64 nr,
                     i64 n_chunks, uint8_t *blocks, i64 n_blocks);

/* screen.c: the float32 scores, their window, the tile's tests. */
i64 fvv_block32(const double *ca, const float *ca32, i64 n_joints, i64 fa, const double *na,
                i64 r0, i64 r1, const double *x64, const double *z64, const float *x32,
                const float *y32, const float *z32, const double *norm, i64 ch0, i64 nc,
                const uint8_t *need, i64 n_chunks, float *out, uint8_t *degen, i64 out_cols);
int fvv_window32(const float *st, i64 nr, i64 nc, i64 r0, i64 c0, i64 gi0, i64 gi1, i64 gj0,
                 i64 gj1, i64 window, float *ring, i64 ring_cols, i64 ro, i64 co,
                 const uint8_t *blocks, i64 n_blocks);
void fvv_screen(const float *ring, i64 ring_cols, i64 i0, i64 i1, i64 j0, i64 j1, int same,
                int has_offset, i64 offset, i64 self_exclusion, int local_minima, double low,
                double high, double tol, const uint8_t *blocks, i64 n_blocks, i64 *cand_i,
                i64 *cand_j, uint8_t *cand_kind, uint8_t *ties, i64 counts[3]);

/* refine.c: double-precision scores of complete frames (a block, single cells) and their
 * window means. */
void fvv_block_complete(const double *ca, const double *ra, i64 fa, i64 r0, i64 r1,
                        const double *cb, const double *rb, i64 fb, i64 c0, i64 c1,
                        i64 n_joints, double *out, uint8_t *degen, i64 out_cols);
void fvv_cells_complete(const double *ca, const double *ra, i64 fa, const i64 *ii,
                        const double *cb, const double *rb, i64 fb, const i64 *jj,
                        i64 n_joints, i64 n, double *out, uint8_t *degen);
i64 fvv_taps64(const double *ca, const double *ra, i64 fa, const double *cb, const double *rb,
               i64 fb, i64 n_joints, i64 r0, i64 c0, i64 n_a, i64 n_b, i64 window,
               const i64 *ii, const i64 *jj, i64 n, double *st, uint8_t *done, uint8_t *degen,
               i64 cols);
void fvv_means64(const double *st, i64 cols, i64 r0, i64 c0, i64 n_a, i64 n_b, i64 window,
                 const i64 *ii, const i64 *jj, i64 n, double *out);

/* masked.c: the double path of frames with missing joints. */
void fvv_block_masked(const double *ca, const uint8_t *va, const double *ra, i64 fa, i64 r0,
                      i64 r1, const double *cb, const uint8_t *vb, const double *rb, i64 fb,
                      i64 c0, i64 c1, i64 n_joints, int floor, int rescale, double *out,
                      uint8_t *degen, i64 out_cols);
void fvv_cells(const double *ca, const uint8_t *va, const double *ra, i64 fa, const i64 *ii,
               const double *cb, const uint8_t *vb, const double *rb, i64 fb, const i64 *jj,
               i64 n_joints, int floor, int rescale, i64 n, double *out, uint8_t *degen);
void fvv_ring_filter(const double *st, i64 nr, i64 nc, i64 r0, i64 c0, i64 gi0, i64 gi1,
                     i64 gj0, i64 gj1, i64 window, double *ring, i64 ring_cols, i64 ro,
                     i64 co);
void fvv_scan(const double *ring, i64 ring_cols, i64 i0, i64 i1, i64 j0, i64 j1, i64 fb,
              int same, int has_offset, i64 offset, i64 self_exclusion, int local_minima,
              double low, double high, double tol, double *band_v, i64 *band_c, i64 *match_c,
              double *match_v, uint8_t *match_amb, i64 *best_c, double *best_v,
              i64 counts[5]);

/* reader.c: the BVH reader's (the numpy reader's bits). */
i64 fvv_motion_values(const uint8_t *data, i64 n, i64 n_frames, i64 n_channels, double *out);
int fvv_forward_kinematics(const i64 *parents, i64 n, const double *offsets,
                           const i64 *n_channels, const uint8_t *rotation, const i64 *axis,
                           i64 max_channels, const i64 *columns, const double *values,
                           i64 frames, i64 value_cols, double *out);

#endif
