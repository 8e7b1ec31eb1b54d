"""Canonical scores: the one computation every decision of the detector is taken on.

Fast paths (numpy over BLAS, the compiled kernels, the single-precision screen) compute the static
score ``S_s`` and the filtered score ``S_w`` of :mod:`fvvgraph.detector.matching.distance` and
:mod:`fvvgraph.detector.matching.temporal` in whatever order their kernels sum, and the kernel a
machine runs depends on its CPU: OpenBLAS and numpy choose AVX-512, AVX2 or SSE code at run time,
a compiler may fuse the single-precision screen's products and sums, and the last bits of a sum
follow. A decision taken on those bits (is a cell below the threshold, a local minimum, a pair's
best?) could flip from one machine to the next.

This module computes the same quantities *canonically*: IEEE-754 double precision, only the
operations IEEE-754 rounds correctly (``+ - * /`` and the square root), every sum in one fixed
sequential order (joints in layout order, window taps from ``-t`` to ``+t``), each operation a
separate numpy ufunc call over the cells (so no fused multiply-add, no reassociation, and a
vector lane gives the same bits as a scalar), no BLAS, no numpy reduction and no library
transcendental function (the yaw enters as ``cos = C / hypot``, ``sin = S / hypot`` from its
moments; the one angle written out comes from :func:`canonical_atan2`, itself built from those
operations: :mod:`fvvgraph.canonical_math`). Every IEEE-754 machine (x86-64 with any SIMD set,
ARM64) therefore gives the same bits, and a cell gives the same bits whichever batch it is
scored in.

The fast paths' values lie within :func:`score_tolerance` of these; the decision rule
(:mod:`fvvgraph.detector.matching.decision`) settles every decision closer than that with canonical
values, so that the result does not depend on the machine.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.canonical_math import atan2, ordered_sum

__all__ = [
    "DEGENERATE_RATIO",
    "MIN_JOINTS",
    "CanonicalScorer",
    "canonical_atan2",
    "canonical_transforms",
    "centre_frames",
    "frame_extent",
    "score_tolerance",
    "tap_mean",
]

#: A pair needs this many joints present in both frames to be scored at all.
MIN_JOINTS = 3
#: A cell's yaw is ill-conditioned when ``hypot(C, S) <= DEGENERATE_RATIO * sum_j r_a r_b``
#: (its moments nearly vanish against their magnitude): fast paths take no decision on it and
#: use the canonical score instead.
DEGENERATE_RATIO = 1e-4
# Relative size of the fast paths' tolerance: their errors stay below ~1e-13 of the frames'
# extent (the kernels' sums of ~J products of coordinates, a few ulps each); 1e-9 leaves four
# orders of magnitude of headroom and costs nothing (decisions that close are rare).
_TOLERANCE = 1e-9
# Cells scored at once: (J, n) temporaries of 22 joints stay within a few MB.
_CHUNK = 8192


def score_tolerance(extent_a: float, extent_b: float, n_joints: int, incomplete: bool) -> float:
    """Largest difference (metres) between a fast path's score and the canonical one.

    ``extent_*`` is the largest ``sum_j |p_j|`` of a clip's frames (:func:`frame_extent`); with
    missing joints the ``J / J_valid`` rescaling can multiply errors by up to ``J / 3``. Holds
    for static and filtered scores (a mean is no further off than its terms), for cells whose
    yaw is not ill-conditioned (:data:`DEGENERATE_RATIO`).
    """
    scale = n_joints / MIN_JOINTS if incomplete else 1.0
    return _TOLERANCE * (extent_a + extent_b) * scale + 1e-300


def frame_extent(coords: np.ndarray) -> float:
    """Largest ``sum_j |p_j|`` over the frames of centred coordinates ``(3, J, F)``, metres.

    The scale of rounding errors; it sets a tolerance, never a decision, so it may be computed
    with numpy's reductions.
    """
    if coords.size == 0:
        return 0.0
    return float(np.sqrt((coords**2).sum(axis=0)).sum(axis=0).max())


def centre_frames(positions: np.ndarray, centre_height: bool) -> tuple[np.ndarray, np.ndarray]:
    """Joints-first coordinates ``(3, J, F)`` centred per frame, missing joints 0; mask ``(J, F)``.

    Each frame is moved by the centroid of its present joints (its height too only if
    ``centre_height``), summed in joint order: the scores do not change, and the moments lose no
    precision far from the origin. Canonical: the same bits on every machine.
    """
    pos = np.asarray(positions, dtype=np.float64)
    valid = np.asarray(~np.isnan(pos).any(axis=2))
    filled = np.where(valid[..., None], pos, 0.0).transpose(1, 0, 2)  # (J, F, 3)
    count = valid.sum(axis=1)  # integers: exact in any order
    centre = ordered_sum(filled) / np.maximum(count, 1)[:, None]
    if not centre_height:
        centre[:, 1] = 0.0
    centred = np.where(valid.T[..., None], filled - centre[None], 0.0)  # (J, F, 3)
    return np.ascontiguousarray(centred.transpose(2, 0, 1)), np.ascontiguousarray(valid.T)


class CanonicalScorer:
    """Canonical static and filtered scores of any cells of one pair of clips.

    Parameters
    ----------
    coords_a, coords_b : (3, J, Fa), (3, J, Fb) float64, metres
        :func:`centre_frames` output (the same object twice for a clip against itself).
    valid_a, valid_b : (J, Fa), (J, Fb) bool
    floor : bool
        The ``"floor"`` translation model (heights are not centred, nor translated).
    rescale : bool
        The preset's ``missing_joints == "rescale"``: sums over ``J_valid < J`` joints are
        multiplied by ``J / J_valid`` (as ``(sum * J) / J_valid``).

    Notes
    -----
    For a cell ``(i, j)`` with ``w_k`` the joints present in both frames and ``n = sum w_k``
    (fewer than 3: NaN), in this order: the common centroids ``m_a = (sum_k w_k a_k) / n``,
    ``m_b`` likewise (heights excluded with ``floor``); ``p_k = a_k - m_a``, ``q_k = b_k - m_b``;
    the moments ``C = sum_k (p_kx q_kx + p_kz q_kz)``, ``S = sum_k (p_kx q_kz - p_kz q_kx)``;
    ``h = sqrt(C C + S S)``, ``c = C / h``, ``s = S / h`` (``c, s = 1, 0`` when ``h = 0``);
    ``d_k = sqrt(dx dx + dy dy + dz dz)`` with ``dx = p_kx - (c q_kx + s q_kz)``,
    ``dz = p_kz - (c q_kz - s q_kx)``, ``dy = p_ky - q_ky``; ``S_s = sum_k w_k d_k``. Every sum
    runs over ``k = 0 … J-1`` in order. ``S_w`` is the mean of the finite ``S_s`` of the taps
    ``-t … +t`` inside the matrix, summed in that order, divided by their count.
    """

    def __init__(self, coords_a: np.ndarray, valid_a: np.ndarray, coords_b: np.ndarray,
                 valid_b: np.ndarray, *, floor: bool, rescale: bool) -> None:
        self.coords_a, self.valid_a = coords_a, valid_a
        self.coords_b, self.valid_b = coords_b, valid_b
        self.floor, self.rescale = floor, rescale
        self.shape = (int(coords_a.shape[2]), int(coords_b.shape[2]))

    def static(self, ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
        """``S_s`` of the cells ``(ii[k], jj[k])``: ``(n,)`` float64, metres summed over joints
        (NaN below 3 common joints)."""
        ii = np.asarray(ii, dtype=np.int64).ravel()
        jj = np.asarray(jj, dtype=np.int64).ravel()
        out = np.empty(ii.size)
        for k in range(0, ii.size, _CHUNK):
            out[k:k + _CHUNK] = self._static(ii[k:k + _CHUNK], jj[k:k + _CHUNK])
        return out

    def _static(self, ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
        n_joints = self.coords_a.shape[1]
        w = self.valid_a[:, ii] & self.valid_b[:, jj]  # (J, n)
        a = self.coords_a[:, :, ii]  # (3, J, n)
        b = self.coords_b[:, :, jj]
        # With every joint present the weights are all 1.0: multiplying by them changes no bit,
        # so the shortcut gives the general path's values.
        complete = bool(w.all())
        wf = w.astype(np.float64)
        if not complete:
            a, b = a * wf, b * wf  # products with 1.0 and 0.0 are exact
        count = ordered_sum(wf)
        with np.errstate(invalid="ignore", divide="ignore"):
            ma = (ordered_sum(a.transpose(1, 0, 2)) / count)[:, None, :]
            mb = (ordered_sum(b.transpose(1, 0, 2)) / count)[:, None, :]
            p = a - (ma if complete else ma * wf)
            q = b - (mb if complete else mb * wf)
            if self.floor:
                p[1], q[1] = a[1], b[1]
            big_c = ordered_sum(p[0] * q[0] + p[2] * q[2])
            big_s = ordered_sum(p[0] * q[2] - p[2] * q[0])
            h = np.sqrt(big_c * big_c + big_s * big_s)
            flat = h == 0.0
            cos = np.where(flat, 1.0, big_c / np.where(flat, 1.0, h))
            sin = np.where(flat, 0.0, big_s / np.where(flat, 1.0, h))
            dx = p[0] - (cos * q[0] + sin * q[2])
            dz = p[2] - (cos * q[2] - sin * q[0])
            dy = p[1] - q[1]
            dist = np.sqrt(dx * dx + dy * dy + dz * dz)
            score = ordered_sum(dist if complete else dist * wf)
            if self.rescale:
                score = (score * float(n_joints)) / count
        return np.where(count >= MIN_JOINTS, score, np.nan)

    def taps(self, ii: np.ndarray, jj: np.ndarray, shifts: np.ndarray) -> np.ndarray:
        """The mean of the finite ``S_s(i + s, j + s)`` over the taps ``s`` inside the matrix,
        summed in the order given: ``(n,)`` float64 (NaN where no tap is finite).

        ``shifts`` is ``(m,)`` (the same taps for every cell) or ``(m, n)`` (per cell)."""
        ii = np.asarray(ii, dtype=np.int64).ravel()
        jj = np.asarray(jj, dtype=np.int64).ravel()
        sh = np.asarray(shifts, dtype=np.int64)
        if sh.ndim == 1:
            sh = np.broadcast_to(sh[:, None], (sh.size, ii.size))
        wi, wj = ii[None, :] + sh, jj[None, :] + sh
        fa, fb = self.shape
        inside = (wi >= 0) & (wi < fa) & (wj >= 0) & (wj < fb)
        values = np.full(wi.shape, np.nan)
        if inside.any():
            flat = wi[inside] * fb + wj[inside]
            uniq, inverse = np.unique(flat, return_inverse=True)
            values[inside] = self.static(uniq // fb, uniq % fb)[inverse]
        return tap_mean(values)

    def filtered(self, ii: np.ndarray, jj: np.ndarray, window: int) -> np.ndarray:
        """``S_w`` of the cells ``(ii[k], jj[k])`` with half-width ``window``: ``(n,)``."""
        return self.taps(ii, jj, np.arange(-int(window), int(window) + 1))


def tap_mean(values: np.ndarray) -> np.ndarray:
    """Mean of the finite taps of each cell, ``values (m, n)`` with NaN for a tap outside the
    matrix or on a missing frame: summed in tap order, so every caller gets the same bits;
    NaN where no tap is finite."""
    finite = ~np.isnan(values)
    total = np.where(finite[0], values[0], 0.0)
    for row in range(1, values.shape[0]):
        total = np.where(finite[row], total + values[row], total)
    count = ordered_sum(finite.astype(np.float64))
    with np.errstate(invalid="ignore", divide="ignore"):
        result: np.ndarray = np.where(count > 0, total / count, np.nan)
    return result


def canonical_atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``atan2(y, x)`` in radians, the same bits on every machine
    (:func:`fvvgraph.canonical_math.atan2`)."""
    return atan2(y, x)


def canonical_transforms(a: np.ndarray, b: np.ndarray, ii: np.ndarray, jj: np.ndarray, *,
                         floor: bool) -> tuple[np.ndarray, np.ndarray]:
    """The yaw-only Kabsch transform carrying ``b[jj]`` onto ``a[ii]``, canonically.

    ``T(p) = R_y(yaw) p + offset`` as :func:`fvvgraph.detector.matching.align.yaw_align` defines it:
    over the joints present in both frames, the centroids ``m_a``, ``m_b``, the moments ``C``,
    ``S`` and ``c, s`` of the centred points as in :class:`CanonicalScorer`,
    ``yaw = canonical_atan2(S, C)`` and ``offset = m_a - R m_b`` (``offset_y = 0`` with
    ``floor``), every sum in joint order.

    Parameters
    ----------
    a, b : (Fa, J, 3), (Fb, J, 3) float, metres
        Missing joints NaN.
    ii, jj : (n,) int
        Frame indices into ``a`` and ``b``.

    Returns
    -------
    yaw : (n,) float64, radians
    offset : (n, 3) float64, metres
        NaN where the frames share no joint.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ii = np.asarray(ii, dtype=np.int64).ravel()
    jj = np.asarray(jj, dtype=np.int64).ravel()
    yaw, offset = np.empty(ii.size), np.empty((ii.size, 3))
    # Match points number in millions and reuse each frame many times: frames with every joint
    # are centred once (the same operations the general path makes with weights 1, so the
    # same bits), the rest go through the general path.
    ua, ia = np.unique(ii, return_inverse=True)
    ub, ib = np.unique(jj, return_inverse=True)
    fa, fb = a[ua], b[ub]
    complete_a = ~np.isnan(fa).any(axis=(1, 2))
    complete_b = ~np.isnan(fb).any(axis=(1, 2))
    full = complete_a[ia] & complete_b[ib]
    if full.any():
        ma, pa = _centred(fa)
        mb, pb = _centred(fb)
        fi, fj = ia[full], ib[full]
        out_yaw, out_offset = np.empty(fi.size), np.empty((fi.size, 3))
        for k in range(0, fi.size, _CHUNK):
            sl = slice(k, k + _CHUNK)
            i, j = fi[sl], fj[sl]
            p, q = pa[:, :, i], pb[:, :, j]
            big_c = ordered_sum(p[0] * q[0] + p[2] * q[2])
            big_s = ordered_sum(p[0] * q[2] - p[2] * q[0])
            out_yaw[sl], out_offset[sl] = _yaw_offset(big_c, big_s, ma[:, i], mb[:, j], floor)
        yaw[full], offset[full] = out_yaw, out_offset
    rest = np.flatnonzero(~full)
    for k in range(0, rest.size, _CHUNK):
        part = rest[k:k + _CHUNK]
        yaw[part], offset[part] = _transforms_general(a, b, ii[part], jj[part], floor)
    return yaw, offset


def _centred(frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroids ``(3, F)`` and centred points ``(3, J, F)`` of frames ``(F, J, 3)``."""
    coords = np.ascontiguousarray(frames.transpose(2, 1, 0))
    count = ordered_sum(np.ones((frames.shape[1], 1)))
    centre = ordered_sum(coords.transpose(1, 0, 2)) / count
    return centre, coords - centre[:, None, :]


def _yaw_offset(big_c: np.ndarray, big_s: np.ndarray, ma: np.ndarray, mb: np.ndarray,
                floor: bool) -> tuple[np.ndarray, np.ndarray]:
    """Yaw and offset ``m_a - R m_b`` from the moments and the centroids ``(3, n)``."""
    with np.errstate(invalid="ignore", divide="ignore"):
        h = np.sqrt(big_c * big_c + big_s * big_s)
        flat = h == 0.0
        cos = np.where(flat, 1.0, big_c / np.where(flat, 1.0, h))
        sin = np.where(flat, 0.0, big_s / np.where(flat, 1.0, h))
        off = np.stack([ma[0] - (cos * mb[0] + sin * mb[2]),
                        ma[1] - mb[1],
                        ma[2] - (cos * mb[2] - sin * mb[0])], axis=1)
    if floor:
        off[:, 1] = 0.0
    return atan2(big_s, big_c), off


def _transforms_general(a: np.ndarray, b: np.ndarray, ii: np.ndarray, jj: np.ndarray,
                        floor: bool) -> tuple[np.ndarray, np.ndarray]:
    """:func:`canonical_transforms` of pairs of frames with missing joints (any pairs)."""
    pa = a[ii].transpose(2, 1, 0)  # (3, J, n)
    pb = b[jj].transpose(2, 1, 0)
    w = ~(np.isnan(pa).any(axis=0) | np.isnan(pb).any(axis=0))  # (J, n)
    wf = w.astype(np.float64)
    pa, pb = np.where(w, pa, 0.0), np.where(w, pb, 0.0)
    count = ordered_sum(wf)
    with np.errstate(invalid="ignore", divide="ignore"):
        ma = ordered_sum(pa.transpose(1, 0, 2)) / count  # (3, n)
        mb = ordered_sum(pb.transpose(1, 0, 2)) / count
        p, q = pa - ma[:, None, :] * wf, pb - mb[:, None, :] * wf
        big_c = ordered_sum(p[0] * q[0] + p[2] * q[2])
        big_s = ordered_sum(p[0] * q[2] - p[2] * q[0])
        yaw, off = _yaw_offset(big_c, big_s, ma, mb, floor)
    empty = count == 0
    off[empty] = np.nan
    return np.where(empty, np.nan, yaw), off
