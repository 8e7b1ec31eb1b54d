"""Linear-blend skinning of the proxy avatar, with joint rotations recovered from positions.

Mocap clips carry joint positions only. The root's rotation comes from the hips' left-right axis
and the spine; every other joint's is the *swing* (minimal rotation) carrying its bind-pose bone
direction, as rotated by its parent, onto its current direction, so twist follows the parent;
leaf joints ride rigidly on their parent (see :mod:`fvvgraph.studio.avatar`).
"""

from __future__ import annotations

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout
from fvvgraph.studio._body import _body_axes, _unit
from fvvgraph.studio.avatar import REQUIRED_JOINTS, Avatar

__all__ = ["joint_transforms", "landmark_positions", "rotations_from_positions",
           "scale_positions", "skin"]


def _swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` minimal rotations taking unit vectors ``a`` to ``b``."""
    from scipy.spatial.transform import Rotation

    cross = np.cross(a, b)
    sin = np.linalg.norm(cross, axis=-1)
    cos = np.sum(a * b, axis=-1)
    angle = np.arctan2(sin, cos)
    axis = cross / np.where(sin > 1e-12, sin, 1.0)[..., None]
    flip = sin <= 1e-12
    if np.any(flip & (cos < 0)):  # opposite directions: turn about any perpendicular
        perp = np.cross(a, np.array([1.0, 0.0, 0.0]))
        bad = np.linalg.norm(perp, axis=-1) < 1e-6
        perp[bad] = np.cross(a[bad], np.array([0.0, 0.0, 1.0]))
        axis = np.where((flip & (cos < 0))[..., None], _unit(perp), axis)
    shape = a.shape[:-1]
    rotvec = (axis * angle[..., None]).reshape(-1, 3)
    return Rotation.from_rotvec(rotvec).as_matrix().reshape(*shape, 3, 3)


def joint_transforms(avatar: Avatar, positions: np.ndarray) -> np.ndarray:
    """Per-frame joint rotations relative to the bind pose, recovered from positions.

    Parameters
    ----------
    positions : (F, J, 3) float, metres
        Poses of the avatar's skeleton (scaled by :attr:`Avatar.scale`), no NaN.

    Returns
    -------
    (F, J, 3, 3) float64: ``Q_j`` such that a point ``x`` of the bind pose rigidly attached to
    joint ``j`` is at ``Q_j (x - bind_j) + p_j``.
    """
    pos = _check_positions(avatar, positions)
    return rotations_from_positions(avatar.layout, avatar.main_child, avatar.bind_positions, pos)


def rotations_from_positions(layout: SkeletonLayout, main_child: np.ndarray,
                             bind_positions: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Joint rotations carrying a bind pose onto poses, from joint positions alone.

    The root's rotation takes the bind pose's body axes (hips' left-right, spine) onto the pose's;
    every other joint's is the swing carrying its bind bone direction (towards ``main_child``),
    as rotated by its parent, onto its current direction; a leaf rides on its parent.

    Parameters
    ----------
    layout : SkeletonLayout
        Has :data:`~fvvgraph.studio.avatar.REQUIRED_JOINTS`.
    main_child : (J,) int
        Child whose direction sets each joint's rotation; -1 for leaves.
    bind_positions : (J, 3) float, metres
    positions : (F, J, 3) float, metres, no NaN

    Returns
    -------
    (F, J, 3, 3) float64, as :func:`joint_transforms`.
    """
    pos = positions
    idx = {name: layout.index(name) for name in REQUIRED_JOINTS}
    F, J = pos.shape[:2]
    Q = np.zeros((F, J, 3, 3))
    bl, bu, bf = _body_axes(bind_positions, idx)
    cl, cu, cf = _body_axes(pos, idx)
    bind_basis = np.stack([bl, bu, bf], axis=-1)  # columns
    cur_basis = np.stack([cl, cu, cf], axis=-1)
    for j in layout.topological_order:
        parent = layout.parents[j]
        if parent < 0:
            Q[:, j] = cur_basis @ bind_basis.T
            continue
        Qp = Q[:, parent]
        child = int(main_child[j])
        if child < 0:
            Q[:, j] = Qp
            continue
        d_bind = _unit(bind_positions[child] - bind_positions[j])
        d_cur = _unit(pos[:, child] - pos[:, j])
        carried = np.einsum("fab,b->fa", Qp, d_bind)
        Q[:, j] = _swing(carried, d_cur) @ Qp
    return Q


def _check_positions(avatar: Avatar, positions: np.ndarray) -> np.ndarray:
    pos = np.asarray(positions, dtype=np.float64)
    J = avatar.layout.n_joints
    if pos.ndim != 3 or pos.shape[1:] != (J, 3):
        raise InputError(f"avatar: 'positions' must be (F, {J}, 3), got {pos.shape}")
    if not np.isfinite(pos).all():
        raise InputError("avatar: 'positions' must have no missing (NaN) joints to be skinned")
    return pos


def skin(avatar: Avatar, positions: np.ndarray, *, chunk: int = 64) -> np.ndarray:
    """Linear-blend skinning of the avatar's mesh over poses of its skeleton.

    Parameters
    ----------
    positions : (F, J, 3) float, metres
        Scaled by :attr:`Avatar.scale` (see :func:`scale_positions`).
    chunk : int
        Frames per block (bounds memory).

    Returns
    -------
    (F, V, 3) float64, metres: the mesh per frame; faces are :attr:`Avatar.faces`.
    """
    pos = _check_positions(avatar, positions)
    out = np.empty((pos.shape[0], avatar.n_vertices, 3))
    W = avatar.weights
    for start in range(0, pos.shape[0], chunk):
        p = pos[start : start + chunk]
        Q = joint_transforms(avatar, p)
        b = p - np.einsum("fjab,jb->fja", Q, avatar.bind_positions)
        A = np.einsum("vj,fjab->fvab", W, Q)
        out[start : start + chunk] = np.einsum("fvab,vb->fva", A, avatar.vertices) + W @ b
    return out


def landmark_positions(avatar: Avatar, positions: np.ndarray) -> np.ndarray:
    """BODY_25 landmarks of each frame, from the skeleton and the avatar's surface.

    Parameters
    ----------
    positions : (F, J, 3) float, metres (scaled)

    Returns
    -------
    (F, 25, 3) float64, metres, in :data:`fvvgraph.skeleton.BODY_25` order.
    """
    pos = _check_positions(avatar, positions)
    out = np.einsum("lj,fjk->flk", avatar.landmark_joints, pos)
    surface = np.flatnonzero(avatar.landmark_joint >= 0)
    if surface.size:
        Q = joint_transforms(avatar, pos)
        j = avatar.landmark_joint[surface]
        local = avatar.landmark_point[surface] - avatar.bind_positions[j]
        out[:, surface] = np.einsum("flab,lb->fla", Q[:, j], local) + pos[:, j]
    return out


def scale_positions(positions: np.ndarray, scale: float) -> np.ndarray:
    """Joint positions ``(F, J, 3)`` metres scaled about the origin (the floor stays at y = 0)."""
    return np.asarray(positions, dtype=np.float64) * float(scale)
