"""Root-aligned blending after a cut: the one blend the player, the exports and quality share.

For the ``B`` frames after a transition (the edge's ``blend``), the pose shown mixes the frames
the *source* clip would have played next (weight ``w``, falling linearly from ``B/(B+1)`` to
``1/(B+1)``) with the target's (``1 - w``). Mixing world positions joint by joint would shrink
limbs whenever the two poses face apart, so both poses are taken relative to their root's floor
position and their facing; the local poses are mixed linearly, the root positions linearly and the
facings along the shorter arc, and the mixed local pose is put back at the mixed root and facing.

Because the same function draws the player's frames, bakes the exports' blends and is measured by
:mod:`fvvgraph.graph.cuts`, what ``fvvgraph quality`` reports is what a designer sees.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from fvvgraph.canonical_math import atan2, cos_sin
from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout

__all__ = ["blend_poses", "blend_weights", "facing_yaw", "root_point"]

# Joint pairs (left, right) whose horizontal direction gives the facing, best first.
_FACING_PAIRS = (("LHip", "RHip"), ("LeftUpLeg", "RightUpLeg"), ("LShoulder", "RShoulder"),
                 ("LeftArm", "RightArm"), ("LeftShoulder", "RightShoulder"))
_ROOT_NAMES = ("MidHip", "Hips", "Pelvis", "Root")


def blend_weights(blend: int) -> np.ndarray:
    """``(blend,) float``: the outgoing clip's weight per frame after a cut, ``1 - m/(B+1)``."""
    return 1.0 - np.arange(1, blend + 1) / (blend + 1)


@lru_cache(maxsize=16)
def _root_indices(layout: SkeletonLayout) -> tuple[int, ...]:
    names = set(layout.joints)
    for name in _ROOT_NAMES:
        if name in names:
            return (layout.index(name),)
    for left, right in _FACING_PAIRS[:2]:
        if left in names and right in names:
            return (layout.index(left), layout.index(right))
    return (layout.topological_order[0],)


@lru_cache(maxsize=16)
def _facing_pairs(layout: SkeletonLayout) -> tuple[tuple[int, int], ...]:
    names = set(layout.joints)
    return tuple((layout.index(lt), layout.index(rt)) for lt, rt in _FACING_PAIRS
                 if lt in names and rt in names)


def root_point(pose: np.ndarray, layout: SkeletonLayout) -> np.ndarray:
    """Floor position ``(x, 0, z)`` of the root of ``pose : (..., J, 3)``, ``(..., 3)`` metres.

    The root is the mid-hip joint when the layout has one (``MidHip``, ``Hips``), else the middle
    of the hips, else the layout's first root joint; NaN where it is missing.
    """
    p = np.asarray(pose, dtype=np.float64)[..., list(_root_indices(layout)), :]
    ok = np.asarray(np.isfinite(p).all(axis=-1))
    count = ok.sum(axis=-1)
    total = np.where(ok[..., None], p, 0.0).sum(axis=-2)
    with np.errstate(invalid="ignore", divide="ignore"):
        point = np.where(count[..., None] > 0, total / np.maximum(count, 1)[..., None], np.nan)
    point[..., 1] = np.where(count > 0, 0.0, np.nan)
    return point


def facing_yaw(pose: np.ndarray, layout: SkeletonLayout) -> np.ndarray | float:
    """Yaw (radians about +Y) of the performer's left→right axis; NaN if it cannot be told.

    ``pose : (..., J, 3)``; a single pose gives a float. A performer standing with their left
    side towards +X (facing +Z) has yaw 0; the angle follows :mod:`fvvgraph.conventions`
    (positive turns +X towards -Z). The first joint pair of the layout (hips, then shoulders)
    that is present and not vertical decides.
    """
    p = np.asarray(pose, dtype=np.float64)
    out = np.full(p.shape[:-2], np.nan)
    for left, right in _facing_pairs(layout):
        v = p[..., left, :] - p[..., right, :]
        good = np.isfinite(v).all(axis=-1) & (np.hypot(v[..., 0], v[..., 2]) > 1e-6)
        take = np.isnan(out) & good
        out = np.where(take, atan2(-v[..., 2], v[..., 0]), out)
    return float(out) if out.ndim == 0 else out


def _rotate_y(points: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """``points (..., J, 3)`` turned by ``yaw (...)`` radians about +Y."""
    c, s = cos_sin(yaw)
    c, s = c[..., None], s[..., None]
    out = points.copy()
    out[..., 0] = c * points[..., 0] + s * points[..., 2]
    out[..., 2] = -s * points[..., 0] + c * points[..., 2]
    return out


def blend_poses(incoming: np.ndarray, outgoing: np.ndarray, weight: np.ndarray | float,
                layout: SkeletonLayout) -> np.ndarray:
    """Cross-fade world poses with root alignment (see the module docstring).

    Parameters
    ----------
    incoming : (..., J, 3) float, metres
        The poses being cut to (the target clip, already carried by the walk's root transform).
    outgoing : (..., J, 3) float, metres
        The poses the source clip would have shown.
    weight : float or (...) float in [0, 1]
        Weight of ``outgoing`` (1 shows it alone, 0 shows ``incoming``).
    layout : SkeletonLayout

    Returns
    -------
    (..., J, 3) float64, metres. Joints missing in either pose keep ``incoming``'s; where a
    facing or a root cannot be told the poses are mixed joint by joint.
    """
    a = np.asarray(incoming, dtype=np.float64)
    b = np.asarray(outgoing, dtype=np.float64)
    if a.shape != b.shape or a.shape[-2:] != (layout.n_joints, 3):
        raise InputError(
            f"blend: poses must both be (..., {layout.n_joints}, 3), got {a.shape} and {b.shape}")
    w = np.asarray(weight, dtype=np.float64)
    if not np.all((w >= 0.0) & (w <= 1.0)):
        raise InputError(f"blend 'weight' must be in [0, 1], got {weight!r}")
    w = np.broadcast_to(w, a.shape[:-2])
    ya = np.asarray(facing_yaw(a, layout), dtype=np.float64)
    yb = np.asarray(facing_yaw(b, layout), dtype=np.float64)
    ra, rb = root_point(a, layout), root_point(b, layout)
    aligned = (np.isfinite(ya) & np.isfinite(yb) & np.isfinite(ra).all(axis=-1)
               & np.isfinite(rb).all(axis=-1))
    wj = w[..., None, None]
    plain = (1.0 - wj) * a + wj * b
    ya0, yb0 = np.where(aligned, ya, 0.0), np.where(aligned, yb, 0.0)
    ra0, rb0 = np.where(aligned[..., None], ra, 0.0), np.where(aligned[..., None], rb, 0.0)
    local = ((1.0 - wj) * _rotate_y(a - ra0[..., None, :], -ya0)
             + wj * _rotate_y(b - rb0[..., None, :], -yb0))
    turn = np.remainder(yb0 - ya0 + np.pi, 2.0 * np.pi) - np.pi
    rooted = (_rotate_y(local, ya0 + w * turn)
              + ((1.0 - w)[..., None] * ra0 + w[..., None] * rb0)[..., None, :])
    mixed = np.where(aligned[..., None, None], rooted, plain)
    return np.where(np.isnan(b) | np.isnan(mixed), a, mixed)
