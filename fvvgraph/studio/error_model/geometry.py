"""What the error model's measurement and simulation share about a performer seen by a camera:
the view (front, side, back), the apparent stature in pixels, the left/right joint pairs and the
order of the kinematic tree.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.cameras import Camera
from fvvgraph.skeleton import SkeletonLayout
from fvvgraph.studio.noise import KEYPOINT_EXTENT_FRACTION

__all__ = [
    "BACK_ABOVE_DEG", "FRONT_BELOW_DEG", "VIEWS", "apparent_height", "bone_parents",
    "camera_views", "facing_direction", "left_right_pairs", "pair_name", "steady_height",
    "tree_order", "view_of",
]


#: Views by the angle between the performer's facing and the direction to the camera.
VIEWS = ("front", "side", "back")
#: A view is ``front`` below this angle, ``back`` above the other, ``side`` between, degrees.
FRONT_BELOW_DEG, BACK_ABOVE_DEG = 60.0, 120.0


def view_of(angle_deg: np.ndarray) -> np.ndarray:
    """View index (0 front, 1 side, 2 back) of angles between facing and camera, degrees."""
    a = np.asarray(angle_deg, dtype=np.float64)
    return np.where(a < FRONT_BELOW_DEG, 0, np.where(a > BACK_ABOVE_DEG, 2, 1))


def facing_direction(positions: np.ndarray, layout: SkeletonLayout) -> np.ndarray:
    """``(F, 3)`` unit facing of the performer: (left hip − right hip) × (neck − mid-hip)."""
    names = layout.joints
    left, right = positions[:, names.index("LHip")], positions[:, names.index("RHip")]
    neck_name = "Neck" if "Neck" in names else "UpperNeck"
    spine = positions[:, names.index(neck_name)] - 0.5 * (left + right)
    f = np.cross(left - right, spine)
    with np.errstate(invalid="ignore", divide="ignore"):
        return f / np.linalg.norm(f, axis=1, keepdims=True)


def camera_views(positions: np.ndarray, layout: SkeletonLayout, camera: Camera) -> np.ndarray:
    """``(F,)`` view index of ``camera`` on the performer in every frame (-1: unknown)."""
    names = layout.joints
    hips = 0.5 * (positions[:, names.index("LHip")] + positions[:, names.index("RHip")])
    to_camera = camera.center[None] - hips
    to_camera /= np.linalg.norm(to_camera, axis=1, keepdims=True)
    facing = facing_direction(positions, layout)
    with np.errstate(invalid="ignore"):
        angle = np.degrees(np.arccos(np.clip((facing * to_camera).sum(axis=1), -1, 1)))
    return np.where(np.isfinite(angle), view_of(np.nan_to_num(angle)), -1)


def apparent_height(pixels: np.ndarray) -> np.ndarray:
    """``(F,)`` apparent stature (pixels) from reprojected joints ``(F, J, 2)``; NaN for a frame
    that gives no scale (fewer than two reference joints, or all at one height): its errors
    are not measured."""
    ys = pixels[..., 1]
    extent = np.full(ys.shape[0], np.nan)
    some = np.isfinite(ys).sum(axis=1) >= 2
    extent[some] = np.nanmax(ys[some], axis=1) - np.nanmin(ys[some], axis=1)
    extent[~(extent > 0)] = np.nan
    return extent / KEYPOINT_EXTENT_FRACTION


#: Frames whose reference holds at least this share of the take's joints set a camera's scale.
_WHOLE_BODY = 0.8


def steady_height(reference: np.ndarray, camera: Camera,
                  projected: np.ndarray | None = None) -> np.ndarray:
    """``(F,)`` apparent stature (pixels) of the performer in ``camera``, steady over frames.

    The extent of the reprojected joints (:func:`apparent_height`) is a stature only when the
    whole body is there: a detector that misses the legs in some frames would shrink it there,
    and every error of those frames would grow by the same factor. So the stature times the
    depth — constant for a body of constant size — is taken as the median over the frames that
    hold most joints (:data:`_WHOLE_BODY`), and divided by each frame's depth (of the joints'
    centroid). Frames with no reference joint are NaN; without a whole-body frame, the extent
    of each frame is used as it is. ``projected``: ``camera.project(reference)``, if made."""
    extent = apparent_height(camera.project(reference) if projected is None else projected)
    present = np.isfinite(reference).all(axis=-1)
    count = present.sum(axis=1)
    centroid = np.where(present[..., None], reference, 0.0).sum(axis=1) / np.maximum(
        count, 1)[:, None]
    depth = np.where(count > 0, centroid @ camera.R[2] + camera.t[2], np.nan)
    whole = (count >= _WHOLE_BODY * max(int(present.any(axis=0).sum()), 1)) & np.isfinite(
        extent) & (depth > 0)
    if not whole.any():
        return extent
    size = float(np.median(extent[whole] * depth[whole]))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(depth > 0, size / depth, np.nan)


def left_right_pairs(layout: SkeletonLayout) -> list[tuple[int, int]]:
    """``(left, right)`` joint pairs of ``layout`` (its mirror), each once."""
    return [(j, int(m)) for j, m in enumerate(layout.mirror) if m > j]


def pair_name(a: str, b: str) -> str:
    """A left/right pair's name in a model file, its joints sorted: ``"LHip|RHip"``."""
    return "|".join(sorted((a, b)))


def bone_parents(layout: SkeletonLayout) -> np.ndarray:
    """``(J,)`` each joint's parent along ``layout``'s bones (its first bone in), -1 for a root."""
    parent = np.full(layout.n_joints, -1)
    for a, b in layout.bones:
        if parent[b] < 0 and b != a:
            parent[b] = a
    return parent


def tree_order(layout: SkeletonLayout) -> list[int]:
    """``layout``'s joint indices, every parent before its children."""
    parent = bone_parents(layout)
    order: list[int] = []
    placed = np.zeros(layout.n_joints, dtype=bool)
    while len(order) < layout.n_joints:
        progress = False
        for j in range(layout.n_joints):
            if not placed[j] and (parent[j] < 0 or placed[parent[j]]):
                order.append(j)
                placed[j] = True
                progress = True
        if not progress:  # a cycle in the bones: the rest without a parent
            order += [j for j in range(layout.n_joints) if not placed[j]]
            break
    return order
