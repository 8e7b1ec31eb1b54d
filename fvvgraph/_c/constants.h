/* The constants the C kernels share with the Python side, as the Python side has them
 * (repr: each double read back as the same double). Written from canonical_math.py,
 * canonical.py and screen_layout.py; tests/test_c_constants.py holds them equal. */

#ifndef FVV_CONSTANTS_H
#define FVV_CONSTANTS_H

/* screen_layout.SCREEN_CHUNK, screen_layout.PRUNED, canonical.DEGENERATE_RATIO */
#define FVV_CHUNK 16
#define FVV_PRUNED 1.7014118346046923e+38
#define FVV_DEGENERATE_RATIO 0.0001

/* canonical_math: the sine and cosine series' coefficients and pi / 180 */
#define FVV_SERIES 12
static const double FVV_DEG = 0.017453292519943295;
static const double FVV_COS[] = {1.0, -0.5, 0.041666666666666664, -0.001388888888888889, 2.48015873015873e-05, -2.755731922398589e-07, 2.08767569878681e-09, -1.1470745597729725e-11, 4.779477332387385e-14, -1.5619206968586225e-16, 4.110317623312165e-19, -8.896791392450574e-22};
static const double FVV_SIN[] = {1.0, -0.16666666666666666, 0.008333333333333333, -0.0001984126984126984, 2.7557319223985893e-06, -2.505210838544172e-08, 1.6059043836821613e-10, -7.647163731819816e-13, 2.8114572543455206e-15, -8.22063524662433e-18, 1.9572941063391263e-20, -3.8681701706306835e-23};

#endif
