"""A joint hierarchy for exporters: parent-before-child order, rest pose, local transforms.

USD (UsdSkel) and glTF both describe a skeleton as joints whose parents come first, each posed by a
*local* rotation and translation relative to its parent. fvvgraph's clips are joint *positions*
in the layout's own index order (BODY_25's is not parent-before-child). This module bridges the two.

Joint order
    :attr:`Rig.order` maps export index ``k`` to layout index ``order[k]`` (a depth-first,
    parent-before-child order); :attr:`Rig.inverse` maps back. :attr:`Rig.joint_paths` are the
    UsdSkel joint paths (``"MidHip/RHip/RKnee"``) of the export order.

Rest pose
    Every rest (bind) transform is a pure translation: joint frames are aligned with the world
    axes at rest, so a joint's posed world rotation *is* its rotation away from rest. Each bone's
    rest offset is its offset in the first clip's frame with the most joints present among the
    frames where that bone is (the roots' floor position is then moved to the origin); a bone
    never present in the first clip takes its median length over all clips (5 cm if never seen),
    continuing its parent bone's direction (``+Y`` under a root).

Rotations from bone directions
    Joints are solved top-down. A joint with one child (or one usable child that frame) turns by
    the smallest rotation carrying its rest bone direction, *as carried by its parent's rotation*,
    onto the posed direction: its twist is inherited from the parent, which keeps it continuous in
    time. A joint with several children (BODY_25's ``MidHip`` and ``Neck``) takes the orthonormal
    frame of its two children whose rest directions are least parallel (``e1`` along the first,
    ``e3`` normal to both); if one of them is missing that frame, it falls back to the one-child
    rule. A leaf joint keeps its parent's rotation (local rotation identity).

Exact translations
    Local translations are ``R_parent^T (p_joint - p_parent)`` per frame, so forward kinematics
    returns the clip's positions exactly, even when noisy triangulation changes bone lengths.

Missing joints (NaN)
    A missing joint holds its rest local transform: rotation identity relative to its parent and
    the rest offset, so it rides along with its parent. A missing root is interpolated linearly in
    time between the frames where it is present (held at the ends; at the origin if never seen).
    :attr:`Pose.filled` says which joints were made up this way.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout

__all__ = ["Pose", "Rig", "forward_kinematics", "make_rig", "quaternions_from_matrices",
           "solve_pose"]

_EPS = 1e-9
#: Length given to a bone never seen in any frame, metres.
_UNSEEN_BONE = 0.05


@dataclass(frozen=True, eq=False)
class Rig:
    """A skeleton in export (parent-before-child) order with its rest pose.

    Parameters
    ----------
    layout : SkeletonLayout
        The layout of the clips this rig poses.
    order : (J,) int
        ``order[k]`` is the layout index of export joint ``k``.
    parents : (J,) int
        Parent of each export joint, as an export index (``-1`` for roots); ``parents[k] < k``.
    joint_paths : tuple of str, length J
        UsdSkel joint paths in export order (names made valid USD identifiers).
    rest_positions : (J, 3) float64, metres
        Rest (bind) position of each export joint; its rest rotation is the identity.
    frame_children : (J, 2) int
        Export indices of the two children that define a multi-child joint's frame (``-1``).
    """

    layout: SkeletonLayout
    order: np.ndarray
    parents: np.ndarray
    joint_paths: tuple[str, ...]
    rest_positions: np.ndarray
    frame_children: np.ndarray

    @property
    def n_joints(self) -> int:
        """Number of joints J."""
        return int(self.order.shape[0])

    @property
    def inverse(self) -> np.ndarray:
        """``(J,) int``: export index of each layout joint."""
        inv = np.empty_like(self.order)
        inv[self.order] = np.arange(self.order.shape[0])
        return inv

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Last element of each joint path (export order)."""
        return tuple(p.rsplit("/", 1)[-1] for p in self.joint_paths)

    @property
    def rest_offsets(self) -> np.ndarray:
        """``(J, 3) float64`` metres: rest local translations (a root's is its rest position)."""
        off = self.rest_positions.copy()
        has_parent = self.parents >= 0
        off[has_parent] -= self.rest_positions[self.parents[has_parent]]
        return off

    @property
    def children(self) -> tuple[tuple[int, ...], ...]:
        """Export indices of each export joint's children."""
        kids: list[list[int]] = [[] for _ in range(self.n_joints)]
        for k, p in enumerate(self.parents):
            if p >= 0:
                kids[int(p)].append(k)
        return tuple(tuple(c) for c in kids)

    def bones(self) -> list[tuple[int, int]]:
        """``(parent, child)`` export-index pairs, one per non-root joint."""
        return [(int(p), k) for k, p in enumerate(self.parents) if p >= 0]

    def to_export(self, positions: np.ndarray) -> np.ndarray:
        """``(..., J, 3)`` in layout order → export order."""
        return np.asarray(positions)[..., self.order, :]

    def to_layout(self, positions: np.ndarray) -> np.ndarray:
        """``(..., J, 3)`` in export order → layout order."""
        return np.asarray(positions)[..., self.inverse, :]


@dataclass(frozen=True, eq=False)
class Pose:
    """Per-frame local transforms of a :class:`Rig` (export order).

    Parameters
    ----------
    rotations : (F, J, 4) float64
        Local rotations as unit quaternions ``(x, y, z, w)``, relative to the parent joint (a
        root's is its world rotation); hemisphere-continuous in time.
    translations : (F, J, 3) float64, metres
        Local translations in the parent joint's frame (a root's is its world position).
    positions : (F, J, 3) float64, metres
        World positions the transforms reproduce (the clip's where present).
    filled : (F, J) bool
        Joints missing in the clip, posed by the rules in the module docstring.
    """

    rotations: np.ndarray
    translations: np.ndarray
    positions: np.ndarray
    filled: np.ndarray

    @property
    def n_frames(self) -> int:
        return int(self.rotations.shape[0])


def _usd_name(name: str, taken: set[str]) -> str:
    """A valid USD prim name for joint ``name``, unique among ``taken``."""
    clean = re.sub(r"[^A-Za-z0-9_]", "_", name) or "joint"
    if clean[0].isdigit():
        clean = "_" + clean
    base, n = clean, 1
    while clean in taken:
        clean = f"{base}_{n}"
        n += 1
    taken.add(clean)
    return clean


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors of ``(..., 3)`` and a mask of those long enough to have a direction."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    ok = (n[..., 0] > _EPS) & np.isfinite(n[..., 0])
    return np.where(ok[..., None], v / np.where(ok[..., None], n, 1.0), 0.0), ok


def _clips_positions(clips: Clip | Sequence[Clip], layout: SkeletonLayout | None) -> tuple[
        SkeletonLayout, list[np.ndarray]]:
    items = [clips] if isinstance(clips, Clip) else list(clips)
    if not items:
        raise InputError("rig: at least one clip is needed to make a rest pose")
    layout = layout or items[0].layout
    for c in items:
        if c.layout.joints != layout.joints or c.layout.parents != layout.parents:
            raise InputError(
                f"clip '{c.name}': layout '{c.layout.name}' differs from the rig's "
                f"'{layout.name}'; every clip of one export must share a layout")
    return layout, [c.positions for c in items]


def make_rig(clips: Clip | Sequence[Clip], layout: SkeletonLayout | None = None) -> Rig:
    """The export rig of ``clips`` (one layout), with the rest pose described in the module.

    Parameters
    ----------
    clips : Clip or sequence of Clip
        Clips sharing one layout; the rest pose comes from the first.
    layout : SkeletonLayout, optional
        Defaults to the first clip's.
    """
    layout, all_pos = _clips_positions(clips, layout)
    order = np.asarray(layout.topological_order, dtype=np.int64)
    inv = np.empty_like(order)
    inv[order] = np.arange(order.shape[0])
    parents = np.array([inv[layout.parents[j]] if layout.parents[j] >= 0 else -1 for j in order],
                       dtype=np.int64)
    taken: set[str] = set()
    names = [_usd_name(layout.joints[j], taken) for j in order]
    paths: list[str] = []
    for k, p in enumerate(parents):
        paths.append(names[k] if p < 0 else f"{paths[int(p)]}/{names[k]}")

    first = all_pos[0][:, order]
    # frames by how many joints they have (most first, earliest on ties): each bone's rest offset
    # comes from the best frame where both its joints are present
    ranked = np.argsort(-(~np.isnan(first[..., 0])).sum(axis=1), kind="stable")
    stacked = np.concatenate([p[:, order] for p in all_pos], axis=0)
    rest = np.zeros((order.shape[0], 3))
    for k, p in enumerate(parents):
        if p < 0:
            track = first[ranked, k]
            seen = np.isfinite(track).all(axis=1)
            rest[k] = track[np.argmax(seen)] if seen.any() else 0.0
            continue
        offsets = first[ranked, k] - first[ranked, p]
        good = np.isfinite(offsets).all(axis=1) & (np.linalg.norm(offsets, axis=1) > _EPS)
        if good.any():
            rest[k] = rest[p] + offsets[np.argmax(good)]
            continue
        lengths = np.linalg.norm(stacked[:, k] - stacked[:, p], axis=1)
        lengths = lengths[np.isfinite(lengths)]
        length = float(np.median(lengths)) if lengths.size else _UNSEEN_BONE
        gp = parents[p]
        direction, ok = _unit(rest[p] - rest[gp]) if gp >= 0 else (np.zeros(3), False)
        rest[k] = rest[p] + (direction if ok else np.array([0.0, 1.0, 0.0])) * max(length, _EPS)
    roots = parents < 0
    floor = rest[roots].mean(axis=0)
    rest[:, 0] -= floor[0]
    rest[:, 2] -= floor[2]

    frame_children = np.full((order.shape[0], 2), -1, dtype=np.int64)
    kids: list[list[int]] = [[] for _ in order]
    for k, p in enumerate(parents):
        if p >= 0:
            kids[int(p)].append(k)
    for k, ch in enumerate(kids):
        best = 0.0
        for i, a in enumerate(ch):
            for b in ch[i + 1:]:
                da, _ = _unit(rest[a] - rest[k])
                db, _ = _unit(rest[b] - rest[k])
                s = float(np.linalg.norm(np.cross(da, db)))
                if s > max(best, 1e-3):
                    best, frame_children[k] = s, (a, b)
    return Rig(layout, order, parents, tuple(paths), rest, frame_children)


def _swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)``: the smallest rotations carrying unit vectors ``a`` onto unit ``b``."""
    v = np.cross(a, b)
    c = np.einsum("...i,...i->...", a, b)
    vx = np.zeros((*v.shape[:-1], 3, 3))
    vx[..., 0, 1], vx[..., 0, 2] = -v[..., 2], v[..., 1]
    vx[..., 1, 0], vx[..., 1, 2] = v[..., 2], -v[..., 0]
    vx[..., 2, 0], vx[..., 2, 1] = -v[..., 1], v[..., 0]
    opposite = c < -1.0 + 1e-9
    k = 1.0 / np.where(opposite, 1.0, 1.0 + c)
    R = np.eye(3) + vx + (vx @ vx) * k[..., None, None]
    if opposite.any():
        # Half turn about any axis normal to a: the least-rotation axis is undefined there.
        aa = a[opposite]
        helper = np.where(np.abs(aa[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        axis, _ = _unit(np.cross(aa, helper))
        R[opposite] = 2.0 * axis[:, :, None] * axis[:, None, :] - np.eye(3)
    return R


def _frame(d1: np.ndarray, d2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(..., 3, 3)`` orthonormal frames (columns e1, e2, e3) of two directions, and validity."""
    e1, ok1 = _unit(d1)
    e3, ok3 = _unit(np.cross(d1, d2))
    e2 = np.cross(e3, e1)
    ok = ok1 & ok3 & (np.linalg.norm(np.cross(e1, _unit(d2)[0]), axis=-1) > 1e-3)
    return np.stack([e1, e2, e3], axis=-1), ok


def _interpolate_root(track: np.ndarray) -> np.ndarray:
    good = np.isfinite(track).all(axis=1)
    if good.all():
        return track
    if not good.any():
        return np.zeros_like(track)
    t = np.arange(track.shape[0])
    return np.stack([np.interp(t, t[good], track[good, i]) for i in range(3)], axis=1)


def quaternions_from_matrices(R: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` rotation matrices → ``(..., 4)`` quaternions ``(x, y, z, w)``, ``w >= 0``."""
    from scipy.spatial.transform import Rotation

    shape = R.shape[:-2]
    q = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat()
    return q.reshape(*shape, 4)


def _continuous(q: np.ndarray) -> np.ndarray:
    """Flip quaternion signs along time (axis 0) so consecutive ones are in one hemisphere."""
    q = q.copy()
    for f in range(1, q.shape[0]):
        flip = np.einsum("ji,ji->j", q[f], q[f - 1]) < 0.0
        q[f, flip] *= -1.0
    return q


def solve_pose(rig: Rig, positions: np.ndarray) -> Pose:
    """Local rotations and exact translations that put ``rig``'s joints at ``positions``.

    Parameters
    ----------
    rig : Rig
    positions : (F, J, 3) float, metres
        Joint positions in the **layout** order (a clip's ``positions``); NaN for missing.

    Returns
    -------
    Pose
        In export order. Forward kinematics of it gives ``positions`` (export order) wherever
        they are present, up to float64 rounding.
    """
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[1:] != (rig.n_joints, 3):
        raise InputError(
            f"positions: expected (F, {rig.n_joints}, 3) for layout '{rig.layout.name}', "
            f"got {pos.shape}")
    pos = pos[:, rig.order]
    n_frames, n_joints = pos.shape[:2]
    valid = np.asarray(np.isfinite(pos).all(axis=2))
    rest_off = rig.rest_offsets
    q = np.zeros_like(pos)
    R = np.zeros((n_frames, n_joints, 3, 3))
    kids = rig.children
    eye = np.broadcast_to(np.eye(3), (n_frames, 3, 3))
    for k in range(n_joints):
        p = int(rig.parents[k])
        if p < 0:
            q[:, k] = _interpolate_root(pos[:, k])
            R_ref = eye
        else:
            carried = q[:, p] + np.einsum("fij,j->fi", R[:, p], rest_off[k])
            q[:, k] = np.where(valid[:, k, None], pos[:, k], carried)
            R_ref = R[:, p]
        Rk = R_ref.copy()
        # one-child rule for the first child present in each frame (the frame rule overrides it)
        done = np.zeros(n_frames, dtype=bool)
        for c in kids[k]:
            d_pose, ok = _unit(pos[:, c] - q[:, k])
            ok &= valid[:, c] & ~done
            if not ok.any():
                continue
            d_rest, _ = _unit(rest_off[c])
            d_carried = np.einsum("fij,j->fi", R_ref, d_rest)
            Rk[ok] = _swing(d_carried[ok], d_pose[ok]) @ R_ref[ok]
            done |= ok
        a, b = rig.frame_children[k]
        if a >= 0:
            B_rest, _ = _frame(rest_off[a], rest_off[b])
            B_pose, ok = _frame(pos[:, a] - q[:, k], pos[:, b] - q[:, k])
            ok &= valid[:, a] & valid[:, b]
            Rk[ok] = B_pose[ok] @ B_rest.T
        R[:, k] = Rk

    local_R = R.copy()
    t = q.copy()
    for k in range(n_joints):
        p = int(rig.parents[k])
        if p >= 0:
            RpT = np.swapaxes(R[:, p], -1, -2)
            local_R[:, k] = RpT @ R[:, k]
            t[:, k] = np.einsum("fij,fj->fi", RpT, q[:, k] - q[:, p])
    quats = _continuous(quaternions_from_matrices(local_R))
    return Pose(quats, t, q, ~valid)


def forward_kinematics(rig: Rig, rotations: np.ndarray, translations: np.ndarray) -> np.ndarray:
    """World joint positions from local transforms (export order).

    Parameters
    ----------
    rig : Rig
    rotations : (F, J, 4) float
        Local quaternions ``(x, y, z, w)`` (need not be normalised).
    translations : (F, J, 3) float, metres

    Returns
    -------
    (F, J, 3) float64, metres, export order
    """
    from scipy.spatial.transform import Rotation

    rot = np.asarray(rotations, dtype=np.float64)
    tr = np.asarray(translations, dtype=np.float64)
    n_frames, n_joints = tr.shape[:2]
    local = Rotation.from_quat(rot.reshape(-1, 4)).as_matrix().reshape(n_frames, n_joints, 3, 3)
    world_R = np.zeros_like(local)
    out = np.zeros_like(tr)
    for k in range(n_joints):
        p = int(rig.parents[k])
        if p < 0:
            world_R[:, k], out[:, k] = local[:, k], tr[:, k]
        else:
            world_R[:, k] = world_R[:, p] @ local[:, k]
            out[:, k] = out[:, p] + np.einsum("fij,fj->fi", world_R[:, p], tr[:, k])
    return out
