"""The BVH reader's compiled kernels: the MOTION section's numbers, and forward kinematics.

They compute what :func:`fvvgraph.io.bvh.read_bvh` computes with numpy, bit for bit: each number
is the correctly rounded value of its decimal text (as numpy's parser gives it), and every
position comes from the same IEEE operations in the same order as the numpy path's canonical
arithmetic (:mod:`fvvgraph.canonical_math`: its cosine and sine, and 3x3 products summed
``a_i0 b_0j + a_i1 b_1j + a_i2 b_2j``) — no fast-math, so nothing is fused or reordered. The
engine compiles them ahead of time with its own kernels and hands them to the reader
(:func:`fvvgraph.io.bvh.use_compiled_kernels`); they are never compiled just in time (numba's
import alone costs more than they save).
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
def _cos_sin_degrees(values, cos, sin, m):  # pragma: no cover
    # canonical_math.cos_sin_degrees of values[:m] into cos, sin: the same operations, one
    # angle at a time; the quadrant's signs picked without a branch, so that the loop runs
    # over several angles at once (each angle still gets exactly its own operations).
    for f in range(m):
        x = values[f]
        k = np.rint(x / 90.0)
        r = (x - 90.0 * k) * _DEG
        r2 = r * r
        c = _horner(_COS_C, r2)
        s = r * _horner(_SIN_C, r2)
        q = int(k) % 4
        cos[f] = c if q == 0 else (-s if q == 1 else (-c if q == 2 else s))
        sin[f] = s if q == 0 else (c if q == 1 else (-s if q == 2 else -c))


@_jit
def _product(a, b, out, m):  # pragma: no cover
    # out = a @ b for blocks of 3x3 matrices (9, frames): entry 3 i + j of the m first frames,
    # each summed in canonical_math.matmul3's order.
    for i in range(3):
        for j in range(3):
            o = out[3 * i + j]
            a0, a1, a2 = a[3 * i], a[3 * i + 1], a[3 * i + 2]
            b0, b1, b2 = b[j], b[3 + j], b[6 + j]
            for f in range(m):
                o[f] = a0[f] * b0[f] + a1[f] * b1[f] + a2[f] * b2[f]


#: Frames forward kinematics takes at once: each step runs over a block of frames.
_BLOCK = 128


@_jit
def forward_kinematics(parents, offsets, n_channels, rotation, axis, columns, values,
                       out):  # pragma: no cover
    # bvh._forward_kinematics: joint j's channels k < n_channels[j] are MOTION column
    # columns[j] + k, a rotation (rotation[j, k]) or a position about/along axis[j, k]; out
    # (F, joints, 3) gets every joint's position. Frames are taken _BLOCK at a time, each step
    # over a block's frames; matrices are rows of 9 (row-major) by frames.
    n = parents.size
    n_frames = values.shape[0]
    channels = values.T.copy()  # a channel's frames side by side
    rot = np.empty((n, 9, _BLOCK))
    pos = np.empty((n, 3, _BLOCK))
    work = np.empty((3, 9, _BLOCK))  # the joint's rotation so far, the next turn, their product
    t = np.empty((3, _BLOCK))
    cos = np.empty(_BLOCK)
    sin = np.empty(_BLOCK)
    for f0 in range(0, n_frames, _BLOCK):
        m = min(_BLOCK, n_frames - f0)
        for j in range(n):
            for i in range(3):
                t[i, :m] = offsets[j, i]
            turned = False
            for k in range(n_channels[j]):
                v = channels[columns[j] + k, f0:f0 + m]
                a = axis[j, k]
                if not rotation[j, k]:
                    t[a, :m] = v
                    continue
                _cos_sin_degrees(v, cos, sin, m)
                turn = work[1] if turned else work[0]
                for e in range(9):
                    turn[e, :m] = 0.0
                b, d = (a + 1) % 3, (a + 2) % 3
                turn[4 * a, :m] = 1.0
                turn[4 * b, :m] = cos[:m]
                turn[4 * d, :m] = cos[:m]
                bd = turn[3 * b + d]
                for f in range(m):
                    bd[f] = -sin[f]
                turn[3 * d + b, :m] = sin[:m]
                if turned:
                    _product(work[0], work[1], work[2], m)
                    work[0, :, :m] = work[2, :, :m]
                turned = True
            p = parents[j]
            if p < 0:
                pos[j, :, :m] = t[:, :m]
                if turned:
                    rot[j, :, :m] = work[0, :, :m]
                else:
                    for e in range(9):
                        rot[j, e, :m] = 1.0 if e % 4 == 0 else 0.0
            else:
                for i in range(3):
                    here, there = pos[j, i], pos[p, i]
                    r0, r1, r2 = rot[p, 3 * i], rot[p, 3 * i + 1], rot[p, 3 * i + 2]
                    for f in range(m):
                        here[f] = there[f] + (r0[f] * t[0, f] + r1[f] * t[1, f]
                                              + r2[f] * t[2, f])
                if turned:
                    _product(rot[p], work[0], rot[j], m)
                else:
                    rot[j, :, :m] = rot[p, :, :m]
        for f in range(m):
            for j in range(n):
                for i in range(3):
                    out[f0 + f, j, i] = pos[j, i, f]
