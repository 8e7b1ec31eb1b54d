"""Yaw-only Kabsch: the rigid floor transform that best carries one skeleton onto another.

The paper aligns skeletons with Kabsch restricted to rotations about the up axis, so that a
character never walks into the sky. In closed form, with ``q`` the centred target points (``a``)
and ``p`` the centred source points (``b``), the rotation ``R_y(theta)`` of
:mod:`fvvgraph.conventions` (right-handed about +Y, taking +X towards -Z)::

    R_y(theta) p = (c px + s pz,  py,  -s px + c pz)

maximises ``sum q . R_y(theta) p = c * sum(qx px + qz pz) + s * sum(qx pz - qz px)``, so::

    theta = atan2(sum(qx pz - qz px), sum(qx px + qz pz))

The height does not enter the yaw, so both translation models share it:

``"centroid"`` (the paper)
    Both point sets centred on their full 3D centroids: ``offset = c_a - R c_b`` (y included).
``"floor"``
    Only x and z centred, height kept: ``offset = (c_a - R c_b)`` with its y set to 0.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.detector.presets import TRANSLATIONS, check_translation
from fvvgraph.errors import InputError

__all__ = ["TRANSLATIONS", "apply_yaw", "check_translation", "yaw_align", "yaw_align_frames",
           "yaw_matrix"]

def yaw_matrix(yaw: np.ndarray | float) -> np.ndarray:
    """Rotation matrices about +Y.

    Parameters
    ----------
    yaw : (...) float, radians

    Returns
    -------
    (..., 3, 3) float64
    """
    yaw = np.asarray(yaw, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.zeros((*yaw.shape, 3, 3))
    out[..., 0, 0] = c
    out[..., 0, 2] = s
    out[..., 1, 1] = 1.0
    out[..., 2, 0] = -s
    out[..., 2, 2] = c
    return out


def yaw_align(
    a: np.ndarray,
    b: np.ndarray,
    *,
    translation: str = "centroid",
    weights: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The yaw and offset of the rigid floor transform carrying ``b`` onto ``a``.

    ``T(p) = R_y(yaw) p + offset`` minimises ``sum_k w_k |a_k - T(b_k)|^2`` over rotations about
    +Y and translations (3D for ``"centroid"``, floor-only for ``"floor"``).

    Parameters
    ----------
    a, b : (..., J, 3) float, metres
        Target and source skeletons (broadcast against each other). A joint that is NaN in
        either is left out.
    translation : {'centroid', 'floor'}
        ``"centroid"``: the paper's full 3D centroid translation; ``"floor"``: only x and z are
        centred and the height is kept (``offset[..., 1] == 0``).
    weights : (J,) or (..., J) float, optional
        Non-negative joint weights (default 1).

    Returns
    -------
    yaw : (...) float64, radians
        NaN where no joint is valid in both.
    offset : (..., 3) float64, metres
        NaN where no joint is valid in both.
    """
    check_translation(translation)
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape[-1:] != (3,) or b.shape[-1:] != (3,) or a.ndim < 2 or b.ndim < 2:
        raise InputError(f"yaw_align: a and b must be (..., J, 3), got {a.shape} and {b.shape}")
    a, b = np.broadcast_arrays(a, b)
    valid = ~(np.isnan(a).any(axis=-1) | np.isnan(b).any(axis=-1))
    if weights is None and valid.all():
        return _yaw_align_complete(a, b, translation)
    w = valid.astype(np.float64)
    if weights is not None:
        wts = np.asarray(weights, dtype=np.float64)
        if np.any(wts < 0) or not np.all(np.isfinite(wts)):
            raise InputError("yaw_align: 'weights' must be finite and non-negative")
        w = w * wts
    a0 = np.where(valid[..., None], a, 0.0)
    b0 = np.where(valid[..., None], b, 0.0)
    total = w.sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ca = (w[..., None] * a0).sum(axis=-2) / total[..., None]
        cb = (w[..., None] * b0).sum(axis=-2) / total[..., None]
    q = a0 - ca[..., None, :]
    p = b0 - cb[..., None, :]
    sin_term = (w * (q[..., 0] * p[..., 2] - q[..., 2] * p[..., 0])).sum(axis=-1)
    cos_term = (w * (q[..., 0] * p[..., 0] + q[..., 2] * p[..., 2])).sum(axis=-1)
    yaw = np.arctan2(sin_term, cos_term)
    offset = ca - np.einsum("...ij,...j->...i", yaw_matrix(yaw), cb)
    if translation == "floor":
        offset[..., 1] = 0.0
    empty = ~(total > 0)
    yaw = np.where(empty, np.nan, yaw)
    offset[empty] = np.nan
    return yaw, offset


def _centred(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroids ``(..., 3)`` and centred points of complete, unweighted skeletons, exactly as
    :func:`yaw_align`'s general path computes them (its weights are all 1.0 then: multiplying
    by them and masking change no bit; the sum runs over the joints of an array of the same
    layout, so numpy adds in the same order)."""
    a = np.ascontiguousarray(a)
    ca = a.sum(axis=-2) / np.float64(a.shape[-2])
    return ca, a - ca[..., None, :]


def _from_centred(ca: np.ndarray, q: np.ndarray, cb: np.ndarray, p: np.ndarray,
                  translation: str) -> tuple[np.ndarray, np.ndarray]:
    sin_term = (q[..., 0] * p[..., 2] - q[..., 2] * p[..., 0]).sum(axis=-1)
    cos_term = (q[..., 0] * p[..., 0] + q[..., 2] * p[..., 2]).sum(axis=-1)
    yaw = np.arctan2(sin_term, cos_term)
    offset = ca - np.einsum("...ij,...j->...i", yaw_matrix(yaw), cb)
    if translation == "floor":
        offset[..., 1] = 0.0
    return yaw, offset


def _yaw_align_complete(a: np.ndarray, b: np.ndarray,
                        translation: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`yaw_align` when every joint is valid and unweighted, bit for bit, faster."""
    ca, q = _centred(a)
    cb, p = _centred(b)
    return _from_centred(ca, q, cb, p, translation)


def yaw_align_frames(a: np.ndarray, b: np.ndarray, ii: np.ndarray, jj: np.ndarray, *,
                     translation: str = "centroid") -> tuple[np.ndarray, np.ndarray]:
    """``yaw_align(a[ii], b[jj])``, bit for bit, for many pairs of frames of two clips.

    Match points number in millions (the paper preset keeps every cell below its threshold)
    and reuse each frame many times: frames where every joint is present are centred once
    here, instead of once per pair. Pairs with a missing joint go through :func:`yaw_align`.

    Parameters
    ----------
    a, b : (Fa, J, 3), (Fb, J, 3) float, metres
    ii, jj : (n,) int
        Frame indices into ``a`` and ``b``.
    """
    check_translation(translation)
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ii = np.asarray(ii, dtype=np.int64)
    jj = np.asarray(jj, dtype=np.int64)
    if a.ndim != 3 or b.ndim != 3 or a.shape[1:] != b.shape[1:] or a.shape[2] != 3:
        raise InputError(f"yaw_align_frames: a and b must be (F, J, 3) with one J, got "
                         f"{a.shape} and {b.shape}")
    # Only the frames used are looked at (a few matches of long clips stay cheap).
    ua, ia = np.unique(ii, return_inverse=True)
    ub, ib = np.unique(jj, return_inverse=True)
    fa, fb = a[ua], b[ub]
    complete_a = ~np.isnan(fa).any(axis=(1, 2))
    complete_b = ~np.isnan(fb).any(axis=(1, 2))
    yaw, offset = np.empty(ii.size), np.empty((ii.size, 3))
    full = complete_a[ia] & complete_b[ib]
    if full.any():
        ca, qa = _centred(fa)
        cb, pb = _centred(fb)
        fi, fj = ia[full], ib[full]
        yaw[full], offset[full] = _from_centred(ca[fi], qa[fi], cb[fj], pb[fj], translation)
    if not full.all():
        rest = ~full
        yaw[rest], offset[rest] = yaw_align(a[ii[rest]], b[jj[rest]], translation=translation)
    return yaw, offset


def apply_yaw(points: np.ndarray, yaw: np.ndarray | float, offset: np.ndarray) -> np.ndarray:
    """Apply ``T(p) = R_y(yaw) p + offset``.

    Parameters
    ----------
    points : (..., J, 3) float, metres
    yaw : (...) float, radians
    offset : (..., 3) float, metres

    Returns
    -------
    (..., J, 3) float64, metres
    """
    pts = np.asarray(points, dtype=np.float64)
    rot = yaw_matrix(yaw)
    off = np.asarray(offset, dtype=np.float64)
    return np.einsum("...ij,...kj->...ki", rot, pts) + off[..., None, :]
