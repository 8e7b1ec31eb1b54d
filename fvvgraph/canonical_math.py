"""Arithmetic that gives the same bits on every machine.

numpy and OpenBLAS choose their kernels from the CPU they run on (AVX-512, AVX2, SSE,
NEON), and so do glibc's ``sin``/``cos``/``atan2``: reductions sum in another order, BLAS fuses
multiply-adds, vectorised transcendental functions differ in the last ulp. Any value a user sees,
or any decision taken on a value, that must not depend on the machine is computed here instead,
from the operations IEEE-754 rounds correctly (``+ - * /`` and the square root) only, one numpy
ufunc call each (no fused multiply-add, no reassociation: a vector lane gives the bits a scalar
gives), in an order fixed by the code. Accuracy is within a few ulps of the true values.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = ["atan2", "cos_sin", "cos_sin_degrees", "matmul3", "norm3", "ordered_sum"]


def ordered_sum(rows: np.ndarray) -> np.ndarray:
    """``rows[0] + rows[1] + …`` left to right, elementwise over the trailing axes."""
    rows = np.asarray(rows, dtype=np.float64)
    total = rows[0].copy()
    for k in range(1, rows.shape[0]):
        total += rows[k]
    return total


def norm3(v: np.ndarray) -> np.ndarray:
    """``sqrt(x x + y y + z z)`` of ``(..., 3)`` vectors, in that order."""
    v = np.asarray(v, dtype=np.float64)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.sqrt(x * x + y * y + z * z)


def matmul3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for stacks of 3x3 matrices ``(..., 3, 3)`` (or ``b`` of vectors ``(..., 3, 1)``),
    each entry ``a_i0 b_0j + a_i1 b_1j + a_i2 b_2j`` in that order (BLAS may fuse and reorder)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return (a[..., :, 0, None] * b[..., None, 0, :] + a[..., :, 1, None] * b[..., None, 1, :]
            + a[..., :, 2, None] * b[..., None, 2, :])


# (-1)^m / (2m + 1), m = 0 … 13: the arctangent series; 1 / n! for the sine and cosine.
_ATAN = tuple((-1.0 if m % 2 else 1.0) / (2 * m + 1) for m in range(14))
_SIN = tuple((-1.0 if m % 2 else 1.0) / math.factorial(2 * m + 1) for m in range(12))
_COS = tuple((-1.0 if m % 2 else 1.0) / math.factorial(2 * m) for m in range(12))
# pi and pi/2 as the doubles nearest to them (literals parse alike everywhere), and pi/2 in
# three parts of 33 bits (fdlibm's), so that k * part is exact for |k| < 2^20.
_PI = 3.141592653589793
_HALF_PI = 1.5707963267948966
_HALF_PI_PARTS = (1.57079632673412561417e+00, 6.07710050630396597660e-11,
                  2.02226624871116645580e-21)
_DEG = _PI / 180.0


def _horner(coefficients: tuple[float, ...], x: np.ndarray) -> np.ndarray:
    out = np.full(x.shape, coefficients[-1])
    for c in coefficients[-2::-1]:
        out = out * x + c
    return out


def atan2(y: npt.ArrayLike, x: npt.ArrayLike) -> np.ndarray:
    """``atan2(y, x)``, radians in ``[-pi, pi]``; ``atan2(0, 0) = 0``.

    Octant reduction to ``t = min / max`` of ``|x|, |y|``, two half-angle steps
    ``t -> t / (1 + sqrt(1 + t t))`` (then ``t <= tan(pi / 16)``), the series to ``t^27``
    (truncation below ``1e-20``), then ``4 atan(t)`` unfolded.
    """
    y = np.asarray(y, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    ax, ay = np.abs(x), np.abs(y)
    swap = ay > ax
    num, den = np.where(swap, ax, ay), np.where(swap, ay, ax)
    zero = den == 0.0
    t = np.where(zero, 0.0, num / np.where(zero, 1.0, den))
    for _ in range(2):
        t = t / (1.0 + np.sqrt(1.0 + t * t))
    angle = 4.0 * (t * _horner(_ATAN, t * t))
    angle = np.where(swap, _HALF_PI - angle, angle)
    angle = np.where(x < 0.0, _PI - angle, angle)
    return np.where(y < 0.0, -angle, angle)


def _cos_sin_reduced(r: np.ndarray, quadrant: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``cos, sin`` of ``r + quadrant * pi / 2`` for ``|r| <= pi / 4`` (series to ``r^23``)."""
    r2 = r * r
    c = _horner(_COS, r2)
    s = r * _horner(_SIN, r2)
    q = np.mod(quadrant, 4)
    cos = np.select([q == 0, q == 1, q == 2], [c, -s, -c], s)
    sin = np.select([q == 0, q == 1, q == 2], [s, c, -s], -c)
    return cos, sin


def cos_sin(angle: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``cos`` and ``sin`` of radians (accurate for ``|angle| < 1e5``)."""
    x = np.asarray(angle, dtype=np.float64)
    k = np.rint(x / _HALF_PI)
    r = x - k * _HALF_PI_PARTS[0]
    r = r - k * _HALF_PI_PARTS[1]
    r = r - k * _HALF_PI_PARTS[2]
    return _cos_sin_reduced(r, k.astype(np.int64))


def cos_sin_degrees(angle: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``cos`` and ``sin`` of degrees, reduced exactly (``x - 90 k`` needs no rounding), so
    multiples of 90 give exact 0 and ±1."""
    x = np.asarray(angle, dtype=np.float64)
    k = np.rint(x / 90.0)
    r = (x - 90.0 * k) * _DEG
    return _cos_sin_reduced(r, k.astype(np.int64))
