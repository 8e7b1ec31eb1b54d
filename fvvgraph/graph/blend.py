"""Root-aligned blending after a cut: the one blend the player, the exports and quality share.

For the ``B`` frames after a transition (the edge's ``blend``), the pose shown mixes the frames
the *source* clip would have played next (weight ``w``, falling linearly from ``B/(B+1)`` to
``1/(B+1)``) with the target's (``1 - w``). Mixing world positions joint by joint would shrink
limbs whenever the two poses face apart, so both poses are taken relative to their root's floor
position and their facing; the local poses are mixed linearly, the root positions linearly and the
facings along the shorter arc, and the mixed local pose is put back at the mixed root and facing.

Planted feet are then held where they stand (:func:`lock_feet`, after Kovar, Schreiner & Gleicher
2002, "Footskate cleanup for motion capture editing"): a foot joint is planted in a clip frame
when it is near that clip's floor and slow (:func:`foot_contacts`), and in a blended frame when
the clips' plant flags, weighted like the poses, reach one half. Each planted stretch is pinned
to one floor position, the leg reaching it by analytic two-bone IK (hip, knee, ankle; the bone
lengths of the target as captured, which the cross-fade alone would shorten a little; the knee
in the plane it had; while the toe is down it is held and the heel rolls about it), the body
lowered just enough where a pinned foot is out of the leg's reach, and the offset that pinning
needs is eased away while the foot is in the air. So that a foot planted when the blend ends is
not let go on the ground, the lock carries on for up to :data:`FOOT_LOCK_SECONDS` into what the
target plays on. :func:`lock_transition` does all of it
for one cut; :mod:`fvvgraph.graph.transition` gathers its frames from the graph.

Because the same functions draw the player's frames, bake the exports' blends and are measured by
:mod:`fvvgraph.graph.cuts`, what ``fvvgraph quality`` reports is what a designer sees.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from fvvgraph.canonical_math import atan2, cos_sin, norm3
from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout

if TYPE_CHECKING:
    from fvvgraph.clip import Clip

__all__ = ["CONTACT_HEIGHT", "CONTACT_SPEED", "FOOT_JOINTS", "FOOT_LOCK_SECONDS", "FootChain",
           "TransitionSequence", "blend_poses", "blend_weights", "facing_yaw", "foot_chains",
           "foot_contacts", "lock_feet", "lock_transition", "root_point", "span_frames"]

#: Joints whose ground contact is tracked, by layout naming (BVH, OpenPose, COCO).
FOOT_JOINTS = ("LeftFoot", "LeftToe", "LeftToeBase", "RightFoot", "RightToe", "RightToeBase",
               "LAnkle", "RAnkle", "LBigToe", "RBigToe", "LHeel", "RHeel", "LeftAnkle",
               "RightAnkle")
#: A planted foot joint is at most this far above its floor, metres.
CONTACT_HEIGHT = 0.03
#: … and moves slower than this horizontally, metres per second.
CONTACT_SPEED = 0.3
#: How long after the blend the foot lock carries on into what the target plays, seconds: about
#: a stance at walking pace, so a foot planted when the blend ends is mostly let go in the air.
#: On the two real takes the median sliding is flat between 0.4 and 1 s (1.57-1.73 cm).
FOOT_LOCK_SECONDS = 0.6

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


def foot_contacts(clip: Clip, *, height: float = CONTACT_HEIGHT,
                  speed: float = CONTACT_SPEED) -> tuple[np.ndarray, np.ndarray]:
    """Foot joints of ``clip`` and where they are planted.

    Returns
    -------
    joints : (K,) int
        Indices of the layout's foot joints (:data:`FOOT_JOINTS`; empty if it has none).
    planted : (F, K) bool
        Within ``height`` metres of the joint's floor (its lowest 2 % of heights in the clip) and
        slower than ``speed`` m/s horizontally (central differences).
    """
    names = clip.layout.joints
    joints = np.array([names.index(n) for n in FOOT_JOINTS if n in names], dtype=np.int64)
    p = clip.positions[:, joints, :]
    if clip.n_frames < 2 or not joints.size or not np.isfinite(p[..., 1]).any():
        return joints, np.zeros((clip.n_frames, joints.size), dtype=bool)
    with np.errstate(invalid="ignore"):
        floor = np.nanpercentile(p[..., 1], 2, axis=0)
        v = np.gradient(p[..., [0, 2]], axis=0) * clip.fps
        flat = np.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1])
        planted = (p[..., 1] <= floor + height) & (flat < speed)
    return joints, planted


@dataclass(frozen=True)
class FootChain:
    """One leg for the foot lock: joint indices of the layout.

    Attributes
    ----------
    hip, knee, ankle : int
    foot : tuple of int
        The ankle and every joint below it (toes, heel): moved rigidly with the ankle.
    contacts : tuple of int
        Positions in :func:`foot_contacts`' ``joints`` of this foot's tracked joints.
    """

    hip: int
    knee: int
    ankle: int
    foot: tuple[int, ...]
    contacts: tuple[int, ...]


@lru_cache(maxsize=16)
def foot_chains(layout: SkeletonLayout) -> tuple[FootChain, ...]:
    """The legs of ``layout`` the foot lock can solve: each tracked foot joint
    (:data:`FOOT_JOINTS`) whose parent is not one, with a knee and a hip above it."""
    names = layout.joints
    tracked = [layout.index(n) for n in FOOT_JOINTS if n in names]
    parents = layout.parents
    out = []
    for ankle in tracked:
        knee = parents[ankle]
        if knee < 0 or knee in tracked or parents[knee] < 0:
            continue
        below = {ankle}
        for j in layout.topological_order:
            if parents[j] in below:
                below.add(j)
        foot = tuple(sorted(below))
        contacts = tuple(k for k, j in enumerate(tracked) if j in below)
        out.append(FootChain(parents[knee], knee, ankle, foot, contacts))
    return tuple(out)


def _dot3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a . b`` over the last axis of ``(..., 3)`` vectors, x + y + z in that order (the lock's
    arithmetic is canonical like the blend's: exported frames must not move with the CPU)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _smoothstep(x: np.ndarray) -> np.ndarray:
    return x * x * (3.0 - 2.0 * x)


def _pin_offsets(raw: np.ndarray, planted: np.ndarray) -> np.ndarray:
    """``(N, 2)`` horizontal offsets (x, z) pinning one joint where it is planted.

    ``raw : (N, 3)`` the joint as shown; ``planted : (N,)``. Frames 0 and N-1 are fixed (offset
    0). Each planted stretch is pinned where the joint is at its first frame — or at its last,
    if it runs to the fixed last frame; one that runs from the first fixed frame to the last
    cannot be pinned and is moved evenly from one end to the other. Between planted stretches
    the offset eases (smoothstep) from one to the next, to 0 at the fixed ends.
    """
    n = raw.shape[0]
    xz = raw[:, [0, 2]]
    flags = planted & np.isfinite(xz).all(axis=-1)
    off = np.zeros((n, 2))
    held = flags.copy()
    held[[0, -1]] = True
    edges = np.flatnonzero(np.diff(np.concatenate([[0], flags.astype(np.int8), [0]])))
    for st, sp in zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True):
        run = xz[st:sp]
        if st == 0 and sp == n:
            alpha = np.linspace(0.0, 1.0, sp - st)[:, None]
            pin = (1.0 - alpha) * run[0] + alpha * run[-1]
        elif sp == n:
            pin = np.broadcast_to(run[-1], run.shape)
        else:
            pin = np.broadcast_to(run[0], run.shape)
        off[st:sp] = pin - run
    off[0] = off[-1] = 0.0
    keys = np.flatnonzero(held)
    for lo, hi in zip(keys[:-1].tolist(), keys[1:].tolist(), strict=True):
        if hi - lo > 1:
            t = _smoothstep((np.arange(lo + 1, hi) - lo) / (hi - lo))[:, None]
            off[lo + 1:hi] = (1.0 - t) * off[lo] + t * off[hi]
    return off


def _rotate_onto(vectors: np.ndarray, old: np.ndarray, new: np.ndarray) -> np.ndarray:
    """``vectors (M, P, 3)`` turned by the smallest rotation taking direction ``old (M, 3)`` onto
    ``new (M, 3)`` (Rodrigues)."""
    a = old / np.maximum(norm3(old), 1e-12)[:, None]
    b = new / np.maximum(norm3(new), 1e-12)[:, None]
    axis = np.cross(a, b)
    sin = norm3(axis)
    cos = _dot3(a, b)
    k = axis / np.maximum(sin, 1e-12)[:, None]
    kv = _dot3(k[:, None, :], vectors)[..., None]
    out = (vectors * cos[:, None, None] + np.cross(k[:, None, :], vectors) * sin[:, None, None]
           + k[:, None, :] * kv * (1.0 - cos)[:, None, None])
    return np.where((sin > 1e-12)[:, None, None], out, vectors)


def _two_bone(hip: np.ndarray, knee: np.ndarray, ankle: np.ndarray, target: np.ndarray,
              lengths: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Analytic two-bone IK, ``(M, 3)`` each: the knee and ankle reaching ``target`` from ``hip``
    with the thigh and shin ``lengths`` (metres; default: the given pose's), the knee kept in the
    plane through hip, target and its old position (the target is brought within reach when it
    is not)."""
    if lengths is None:
        l1, l2 = norm3(knee - hip), norm3(ankle - knee)
    else:
        l1, l2 = np.full(hip.shape[0], lengths[0]), np.full(hip.shape[0], lengths[1])
    axis = target - hip
    dist = norm3(axis)
    lo, hi = np.abs(l1 - l2) + 1e-6, l1 + l2 - 1e-6
    reach = np.clip(dist, lo, np.maximum(hi, lo))
    u = axis / np.maximum(dist, 1e-12)[:, None]
    goal = hip + u * reach[:, None]
    bend = knee - hip
    pole = bend - _dot3(bend, u)[:, None] * u
    pole_len = norm3(pole)
    pole = pole / np.maximum(pole_len, 1e-12)[:, None]
    cos_hip = np.clip((l1 ** 2 + reach ** 2 - l2 ** 2) / np.maximum(2.0 * l1 * reach, 1e-12),
                      -1.0, 1.0)
    new_knee = hip + l1[:, None] * (cos_hip[:, None] * u
                                    + np.sqrt(1.0 - cos_hip ** 2)[:, None] * pole)
    # A straight leg has no plane to keep: leave its knee on the line.
    new_knee = np.where((pole_len > 1e-9)[:, None], new_knee, hip + u * l1[:, None])
    return new_knee, goal


def lock_feet(poses: np.ndarray, planted: np.ndarray, layout: SkeletonLayout) -> np.ndarray:
    """Pin planted feet in a shown sequence (see the module docstring).

    Parameters
    ----------
    poses : (N, J, 3) float, metres
        The frames as shown; the first and the last are kept as they are (they join frames
        played unchanged).
    planted : (N, K) bool
        Per frame, the plant flags of :func:`foot_contacts`' ``joints``.
    layout : SkeletonLayout

    Returns
    -------
    (N, J, 3) float64, metres: between the two ends, each leg solved by two-bone IK so that its
    planted joints stay put, with the thigh and shin lengths of the last frame (a leg with a
    missing hip, knee or foot joint in a frame is left as it is there).
    """
    out = np.array(poses, dtype=np.float64)
    joints = np.array([layout.index(n) for n in FOOT_JOINTS if n in layout.joints],
                      dtype=np.int64)
    if out.shape[0] < 3 or planted.shape != (out.shape[0], joints.size):
        if planted.shape != (out.shape[0], joints.size):
            raise InputError(f"lock_feet: 'planted' must be ({out.shape[0]}, {joints.size}), "
                             f"got {planted.shape}")
        return out
    index = {int(j): k for k, j in enumerate(joints.tolist())}
    n = out.shape[0]
    plans = []
    for chain in foot_chains(layout):
        toe = next((j for j in chain.foot if j != chain.ankle and j in index), None)
        d_ankle = _pin_offsets(out[:, chain.ankle], planted[:, index[chain.ankle]])
        d_toe = None if toe is None else _pin_offsets(out[:, toe], planted[:, index[toe]])
        moved = (d_ankle != 0.0).any(axis=1)
        if d_toe is not None:
            moved |= (d_toe != 0.0).any(axis=1)
        legs = out[:, [chain.hip, chain.knee, *chain.foot]]
        ok = np.asarray(np.isfinite(legs).all(axis=(1, 2)), dtype=bool)
        # The leg keeps the bone lengths of the frame played on unchanged after the sequence
        # (a cross-fade of two poses shortens limbs a little; the solved legs do not).
        end = out[-1]
        sizes = (float(norm3(end[chain.knee] - end[chain.hip])),
                 float(norm3(end[chain.ankle] - end[chain.knee])))
        lengths = sizes if ok[-1] else None
        plans.append((chain, toe, d_ankle, d_toe, moved, ok, lengths))
    # Where a pinned foot is out of the leg's reach, the body is lowered just enough (eased in
    # and out), as footskate cleanup moves the root rather than stretch the bones.
    drop = np.zeros(n)
    for chain, _, d_ankle, _, moved, ok, lengths in plans:
        k = np.flatnonzero(moved & ok)
        hip, knee, ankle = (out[k, j] for j in (chain.hip, chain.knee, chain.ankle))
        reach = 0.999 * (norm3(knee - hip) + norm3(ankle - knee) if lengths is None
                         else np.full(k.size, lengths[0] + lengths[1]))
        target = ankle[:, [0, 2]] + d_ankle[k]
        gap = target - hip[:, [0, 2]]
        flat = np.sqrt(gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1])
        high = hip[:, 1] - ankle[:, 1]
        need = high - np.sqrt(np.maximum(reach ** 2 - flat ** 2, 0.0))
        drop[k] = np.maximum(drop[k], need)
    drop = np.maximum(drop, 0.0)
    if drop.any():
        width = 3
        padded = np.pad(drop, width)
        held = np.max(np.stack([padded[w:w + n] for w in range(2 * width + 1)]), axis=0)
        # A triangular smoothing, summed in a fixed order (no CPU-dispatched dot product).
        edge = np.pad(held, 3, mode="edge")
        drop = np.zeros(n)
        for w, tap in enumerate((1.0, 2.0, 3.0, 4.0, 3.0, 2.0, 1.0)):
            drop = drop + (tap / 16.0) * edge[w:w + n]
        drop[[0, -1]] = 0.0
    raw = out.copy()
    out[..., 1] -= drop[:, None]  # the whole body; each leg is solved from its lowered hip
    inside = np.ones(n, dtype=bool)
    inside[[0, -1]] = False  # the two ends join frames played unchanged
    for chain, toe, d_ankle, d_toe, _, ok, lengths in plans:
        move = np.flatnonzero(inside & ok)
        if not move.size:
            continue
        foot_joints = np.array(chain.foot, dtype=np.int64)
        ankle = raw[move, chain.ankle]  # where the foot was, at its own height
        rel = raw[move][:, foot_joints] - ankle[:, None, :]
        target = ankle.copy()
        target[:, [0, 2]] += d_ankle[move]
        if toe is not None and d_toe is not None:
            # While the toe is down it is held exactly and the ankle kept a foot's length from
            # it, as near its own pin as that allows (the heel rolls about the toe).
            toe_raw = raw[move, toe]
            down = planted[move, index[toe]]
            toe_pin = toe_raw.copy()
            toe_pin[:, [0, 2]] += d_toe[move]
            length = norm3(toe_raw - ankle)[:, None]
            away = target - toe_pin
            away /= np.maximum(norm3(away), 1e-12)[:, None]
            target = np.where(down[:, None], toe_pin + length * away, target)
        new_knee, new_ankle = _two_bone(out[move, chain.hip], out[move, chain.knee],
                                        out[move, chain.ankle], target, lengths)
        if toe is not None and d_toe is not None:
            # The foot turns about the ankle so the toe points at its own pin (length kept).
            toe_goal = toe_pin.copy()
            toe_goal[:, 1] += new_ankle[:, 1] - ankle[:, 1]
            rel = _rotate_onto(rel, toe_raw - ankle, toe_goal - new_ankle)
        out[move, chain.knee] = new_knee
        out[np.ix_(move, foot_joints)] = new_ankle[:, None, :] + rel
    return out


def span_frames(blend: int, fps: float, available: int) -> int:
    """Frames after a cut that a transition shows changed: the blend, then the foot lock's
    carry-on (:data:`FOOT_LOCK_SECONDS`) as far as ``available`` frames are played on."""
    return max(int(blend), min(int(blend) + round(FOOT_LOCK_SECONDS * fps), int(available)))


@dataclass(frozen=True, eq=False)
class TransitionSequence:
    """What is shown around one cut (N = frames + 2).

    Attributes
    ----------
    poses : (N, J, 3) float64, metres
        The source's last frame shown, the ``frames`` frames after the cut (blended, feet
        locked), then the first frame played on unchanged.
    planted : (N, K) bool
        The plant flags the lock held, per foot joint of :func:`foot_contacts`.
    blend : int
        Frames of the cross-fade (the first ``blend`` after the cut).
    """

    poses: np.ndarray
    planted: np.ndarray
    blend: int

    @property
    def frames(self) -> int:
        """Frames after the cut the transition changes."""
        return int(self.poses.shape[0]) - 2

    @property
    def shown(self) -> np.ndarray:
        """``(frames, J, 3)``: the frames after the cut as shown."""
        return self.poses[1:-1]


def lock_transition(before: np.ndarray, before_planted: np.ndarray, outgoing: np.ndarray,
                    outgoing_planted: np.ndarray, incoming: np.ndarray,
                    incoming_planted: np.ndarray, layout: SkeletonLayout) -> TransitionSequence:
    """Blend and lock the feet across one cut, all poses in one space (metres).

    Parameters
    ----------
    before : (J, 3)
        The last frame shown before the cut; kept as it is.
    before_planted : (K,) bool
    outgoing : (B, J, 3)
        What the source would have shown next, for the ``B`` frames of the blend.
    outgoing_planted : (B, K) bool
    incoming : (F + 1, J, 3), F >= B
        What the target plays from the cut on; its last frame is kept as it is.
    incoming_planted : (F + 1, K) bool
    layout : SkeletonLayout

    Returns
    -------
    TransitionSequence
        The first ``B`` frames cross-fade (:func:`blend_poses`, weights :func:`blend_weights`),
        planted where the weighted plant flags reach one half; then :func:`lock_feet` over all.
    """
    blend = int(outgoing.shape[0])
    if incoming.shape[0] < blend + 1:
        raise InputError(f"transition: {incoming.shape[0]} incoming frames cannot hold a blend "
                         f"of {blend} and the frame after it")
    w = blend_weights(blend)
    mixed = blend_poses(incoming[:blend], outgoing, w, layout)
    seq = np.concatenate([np.asarray(before, dtype=np.float64)[None], mixed, incoming[blend:]])
    planted = np.concatenate([
        np.asarray(before_planted, dtype=bool)[None],
        (w[:, None] * outgoing_planted + (1.0 - w[:, None]) * incoming_planted[:blend]) >= 0.5,
        np.asarray(incoming_planted[blend:], dtype=bool)])
    if planted.shape[1]:
        locked = lock_feet(seq, planted, layout)
        # Frames the lock leaves as played need not be part of the transition.
        changed = np.flatnonzero((locked != seq).any(axis=(1, 2)) & ~np.isnan(locked).all(
            axis=(1, 2)))
        end = max(blend, int(changed[-1]) if changed.size else 0) + 1
        seq, planted = np.concatenate([locked[:end], seq[end:end + 1]]), planted[:end + 1]
    return TransitionSequence(seq, planted, blend)
