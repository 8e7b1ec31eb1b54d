"""The BVH reader's compiled kernels: the MOTION section's numbers, and forward kinematics.

They compute what :func:`fvvgraph.io.bvh.read_bvh` computes with numpy, bit for bit: each number
is the correctly rounded value of its decimal text (as numpy's parser gives it), and every
position comes from the same IEEE operations in the same order as the numpy path's canonical
arithmetic (:mod:`fvvgraph.canonical_math`: its cosine and sine, and 3x3 products summed
``a_i0 b_0j + a_i1 b_1j + a_i2 b_2j``) — no fast-math, so nothing is fused or reordered. The
engine builds them ahead of time with its own kernels — from their C twins
(``fvvgraph/detector/matching/engine/_c/reader.c``, changed with these) where there is a C
compiler — and hands them to the reader (:func:`fvvgraph.io.bvh.use_compiled_kernels`); they
are never compiled just in time (numba's import alone costs more than they save). The reader's
tests run both, and numpy's, to the same bits.
"""

from __future__ import annotations

import numba
import numpy as np

from fvvgraph.canonical_math import _COS, _DEG, _SIN

_jit = numba.njit(nogil=True, cache=True, boundscheck=False)

#: Powers of ten that are exact doubles, and the coefficients of the canonical series.
_POW10 = np.array([10.0**k for k in range(23)])
_COS_C = np.array(_COS)
_SIN_C = np.array(_SIN)
#: What a number may have for the fast path: at most 15 digits (an exact double) and at most
#: 22 of them after the point (an exact power of ten): then mantissa / 10^k is correctly rounded.
_MAX_DIGITS = 15
_MAX_DECIMALS = 22


@_jit
def motion_values(data, n_frames, n_channels, out):  # pragma: no cover
    # The MOTION lines (bytes; a line ends at '\n', '\r' or both, as Python's splitlines has
    # it, and blank lines are skipped) into out (n_frames, n_channels). Returns 0,
    # or 1 when anything is not plain decimal numbers (an exponent, nan, more digits than an
    # exact double holds, another character) or the lines do not hold n_frames rows of
    # n_channels values: the caller's general parser then reads the file and names the error.
    n = data.size
    pos = 0
    row = 0
    col = 0
    while pos < n:
        c = data[pos]
        if c == 10 or c == 13:
            if col != 0:
                if col != n_channels:
                    return 1
                row += 1
                col = 0
            pos += 1
            continue
        if c == 32 or c == 9:
            pos += 1
            continue
        if row >= n_frames or col >= n_channels:
            return 1
        negative = c == 45
        if c == 45 or c == 43:
            pos += 1
        mantissa = 0
        digits = 0
        decimals = -1  # no point yet
        while pos < n:
            c = data[pos]
            if 48 <= c <= 57:
                if digits == _MAX_DIGITS:
                    return 1
                mantissa = mantissa * 10 + (c - 48)
                digits += 1
                if decimals >= 0:
                    decimals += 1
            elif c == 46:
                if decimals >= 0:
                    return 1
                decimals = 0
            elif c == 32 or c == 9 or c == 13 or c == 10:
                break
            else:
                return 1
            pos += 1
        if digits == 0 or decimals > _MAX_DECIMALS:
            return 1
        value = mantissa / _POW10[max(decimals, 0)]
        out[row, col] = -value if negative else value
        col += 1
    if col != 0:
        if col != n_channels:
            return 1
        row += 1
    return 0 if row == n_frames else 1


@_jit
def _horner(coefficients, x):  # pragma: no cover
    out = coefficients[coefficients.size - 1]
    for k in range(coefficients.size - 2, -1, -1):
        out = out * x + coefficients[k]
    return out


@_jit
def _cos_sin_degrees(x):  # pragma: no cover
    # canonical_math.cos_sin_degrees of one angle: the same operations, one at a time.
    k = np.rint(x / 90.0)
    r = (x - 90.0 * k) * _DEG
    r2 = r * r
    c = _horner(_COS_C, r2)
    s = r * _horner(_SIN_C, r2)
    q = int(k) % 4
    if q == 0:
        return c, s
    if q == 1:
        return -s, c
    if q == 2:
        return -c, -s
    return s, -c


@_jit
def _product(a, ra, b, rb, out, ro):  # pragma: no cover
    # out[ro] = a[ra] @ b[rb] for 3x3 matrices stored as rows of 9, each entry summed in
    # canonical_math.matmul3's order.
    for i in range(3):
        for j in range(3):
            out[ro, 3 * i + j] = (a[ra, 3 * i] * b[rb, j] + a[ra, 3 * i + 1] * b[rb, 3 + j]
                                  + a[ra, 3 * i + 2] * b[rb, 6 + j])


@_jit
def forward_kinematics(parents, offsets, n_channels, rotation, axis, columns, values,
                       out):  # pragma: no cover
    # bvh._forward_kinematics, frame by frame: joint j's channels k < n_channels[j] are MOTION
    # column columns[j] + k, a rotation (rotation[j, k]) or a position about/along axis[j, k];
    # out (F, joints, 3) gets every joint's position. Matrices are rows of 9 (row-major).
    n = parents.size
    rot = np.empty((n, 9))
    work = np.empty((3, 9))  # the joint's rotation so far, the next turn, their product
    t = np.empty(3)
    for f in range(values.shape[0]):
        for j in range(n):
            for i in range(3):
                t[i] = offsets[j, i]
            turned = False
            for k in range(n_channels[j]):
                v = values[f, columns[j] + k]
                a = axis[j, k]
                if not rotation[j, k]:
                    t[a] = v
                    continue
                c, s = _cos_sin_degrees(v)
                into = 1 if turned else 0
                for e in range(9):
                    work[into, e] = 0.0
                b, d = (a + 1) % 3, (a + 2) % 3
                work[into, 4 * a] = 1.0
                work[into, 4 * b] = c
                work[into, 4 * d] = c
                work[into, 3 * b + d] = -s
                work[into, 3 * d + b] = s
                if turned:
                    _product(work, 0, work, 1, work, 2)
                    for e in range(9):
                        work[0, e] = work[2, e]
                turned = True
            p = parents[j]
            if p < 0:
                for i in range(3):
                    out[f, j, i] = t[i]
                for e in range(9):
                    rot[j, e] = work[0, e] if turned else (1.0 if e % 4 == 0 else 0.0)
            else:
                for i in range(3):
                    out[f, j, i] = out[f, p, i] + (rot[p, 3 * i] * t[0] + rot[p, 3 * i + 1] * t[1]
                                                   + rot[p, 3 * i + 2] * t[2])
                if turned:
                    _product(rot, p, work, 0, rot, j)
                else:
                    for e in range(9):
                        rot[j, e] = rot[p, e]
