/* The engine's kernels and the BVH reader's, in C: what they share.
 *
 * Each kernel computes what its numba twin of the same name computes (_numba_screen.py,
 * _numba_kernels.py, fvvgraph/io/_bvh_kernels.py), line for line, with numba's types: float32
 * where numba computes in float32 (float32 op float32), double where it promotes (float32 op
 * float64, int op float32), Python's floor division, and max(a, b), min(a, b) as numba lowers
 * them ("b if b > a else a", "b if b < a else a", so that NaN goes the same way).
 *
 * Nothing is reordered and square roots stay correctly rounded: no fast-math, only
 * -fno-math-errno and -fno-trapping-math, which change no value. bound.c and screen.c, whose
 * numba kernels take fast-math, are compiled with contraction into fused multiply-adds, as
 * numba's are on a CPU that has them: the engine's error budget covers it (kernel.py,
 * screen.py). The others (refine.c, masked.c, reader.c) are compiled without, as numba
 * compiles its own: the same bits as numba's, and the reader's the numpy reader's positions.
 *
 * Why C: numba's front end (Python) compiles the eight kernels of complete frames in about
 * 9 s of CPU, the C compiler all of these in about 2 s, spread over the cores, and a first run
 * on a machine waits for them (_aot.py builds them; module.c is their Python face, which
 * checks every argument).
 *
 * Arrays are C-ordered, passed with the extents the kernels read (their shapes in the numba
 * docstrings); like numba's kernels (boundscheck=False) these trust the caller's shapes.
 * FVV_CHUNK, FVV_PRUNED and FVV_DEGENERATE_RATIO come from screen_layout.py and canonical.py
 * (defined by the build). A kernel that allocates returns -1 if it could not, else 0 or its
 * count.
 */

#ifndef FVV_KERNELS_H
#define FVV_KERNELS_H

#include <math.h>
#include <stdint.h>

#ifndef FVV_CHUNK
#error "FVV_CHUNK (screen_layout.SCREEN_CHUNK) must be defined"
#endif
#ifndef FVV_PRUNED
#error "FVV_PRUNED (screen_layout.PRUNED) must be defined"
#endif
#ifndef FVV_DEGENERATE_RATIO
#error "FVV_DEGENERATE_RATIO (canonical.DEGENERATE_RATIO) must be defined"
#endif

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

/* refine.c: double-precision scores of single cells and their window means. */
void fvv_cells_complete(const double *ca, const double *ra, i64 fa, const i64 *ii,
                        const double *cb, const double *rb, i64 fb, const i64 *jj,
                        i64 n_joints, i64 n, double *out, uint8_t *degen);
i64 fvv_taps64(const double *ca, const double *ra, i64 fa, const double *cb, const double *rb,
               i64 fb, i64 n_joints, i64 r0, i64 c0, i64 n_a, i64 n_b, i64 window,
               const i64 *ii, const i64 *jj, i64 n, double *st, uint8_t *done, uint8_t *degen,
               i64 cols);
void fvv_means64(const double *st, i64 cols, i64 r0, i64 c0, i64 n_a, i64 n_b, i64 window,
                 const i64 *ii, const i64 *jj, i64 n, double *out);

/* masked.c: the double path of frames with missing joints (no contraction: numba's bits). */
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

/* reader.c: the BVH reader's (no contraction: the numpy reader's bits). */
i64 fvv_motion_values(const uint8_t *data, i64 n, i64 n_frames, i64 n_channels, double *out);
int fvv_forward_kinematics(const i64 *parents, i64 n, const double *offsets,
                           const i64 *n_channels, const uint8_t *rotation, const i64 *axis,
                           i64 max_channels, const i64 *columns, const double *values,
                           i64 frames, i64 value_cols, double *out);

#endif
