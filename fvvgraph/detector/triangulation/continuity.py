"""Left/right kept straight after triangulation: each twin pair's sides chosen over the whole take.

The robust triangulation's swap test (:func:`~fvvgraph.detector.triangulation.robust.consensus.
detect_swaps`) corrects a camera that saw a pair the wrong way round *against the other cameras*;
it cannot correct a frame where most cameras did (a performer seen from behind by the model as
from the front), nor a consensus that picked the crossed pair. Those frames come out with the
pair exchanged in 3D, and a leg that jumps to the other side for a frame or a stretch — which real
legs do not do. This step chooses, per twin pair, which of the two triangulated points is the
left one in every frame, as the most likely sequence of a two-state hidden Markov model
(Viterbi):

* **continuity** (between frames): each side moves little from one frame to the next — the cost
  of a transition is the squared displacement of both sides over the take's typical squared
  displacement of the joint;
* **the body's own evidence** (in each frame), for a limb pair whose parents are twins themselves
  (knees: hips, ankles: knees, …): each side sits its bone's length from its parent on its own side
  (the parents decided first, from the root outwards) — the squared bone-length misfit over its
  spread; for a pair held by the torso or the skull, or hanging from the centre line (hips,
  shoulders, eyes, ears): the left one lies
  on the performer's left, ``up x forward`` with ``up`` from the mid-hip to the neck and
  ``forward`` from the neck to the nose and from the heels to the toes (no twin's label needed
  for either) — a hinge penalty beyond a 2 cm tolerance.

Where neither speaks (a pair seen in one frame only, no torso) the pair is left as triangulated.
The repair is exact bookkeeping: it exchanges the two joints' points (and everything recorded per
joint), nothing is moved or smoothed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout

__all__ = ["SIDE_TOLERANCE_M", "UNARY_CAP", "PairRepair", "exchange_pairs", "repair_swaps"]

#: How far (metres) a left joint may lie on the performer's right of its twin before it counts
#: against the labels: twins a few centimetres apart cross the centre line in ordinary poses.
SIDE_TOLERANCE_M = 0.02
#: Most a frame's body evidence may count (squared sigmas): one badly triangulated joint is a
#: hint, a stretch of frames that all say the same is a case.
UNARY_CAP = 9.0
_MIN_STEP_M = 0.005  # typical displacement floor: a still joint does not make every swap free
_MIN_BONE_SPREAD_M = 0.01
#: Twins held by the torso or the skull (BODY_25's names, side letter dropped): their side of the
#: body is fixed, whatever their parents (an ear's is an eye, itself close to its twin).
_RIGID_WITH_TORSO = ("Hip", "Shoulder", "Eye", "Ear")


@dataclass(frozen=True)
class PairRepair:
    """Which frames' twin pairs :func:`repair_swaps` exchanged.

    Parameters
    ----------
    swapped : (F, J) bool
        True for both joints of a pair exchanged in a frame.
    pairs : tuple of (int, int)
        The ``(left, right)`` twin pairs considered, parents first.
    """

    swapped: np.ndarray
    pairs: tuple[tuple[int, int], ...]

    @property
    def fraction(self) -> float:
        """Share of the pair-frames exchanged."""
        if not self.pairs:
            return 0.0
        left = np.array([a for a, _ in self.pairs])
        return float(self.swapped[:, left].mean())


def _pairs(layout: SkeletonLayout) -> list[tuple[int, int]]:
    """``(left, right)`` twins in topological order (a pair after its parents' pair)."""
    mirror = layout.mirror
    order = layout.topological_order
    out = []
    for j in order:
        m = mirror[j]
        if m != j and layout.side(j) == "L":
            out.append((j, m))
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _performer_left(points: np.ndarray, layout: SkeletonLayout) -> np.ndarray:
    """``(F, 3)`` unit vector to the performer's left (NaN where the torso is not seen).

    From the centre line and the feet only: ``up`` from the mid-hip (or the hips' mean) to the
    neck (or the shoulders' mean), ``forward`` the mean of neck → nose and of the heels'
    midpoint → the toes', both orthogonal to ``up`` (the sides' labels are not used: every term
    is symmetric in them).
    """
    names = {n: i for i, n in enumerate(layout.joints)}

    def point(name: str, *twins: str) -> np.ndarray:
        if name in names:
            p = points[:, names[name]]
            if np.isfinite(p).all(axis=-1).any() or not twins:
                return p
        if twins and all(t in names for t in twins):
            return np.mean([points[:, names[t]] for t in twins], axis=0)
        return np.full((points.shape[0], 3), np.nan)

    up = _unit(point("Neck", "LShoulder", "RShoulder") - point("MidHip", "LHip", "RHip"))
    forward = np.zeros_like(up)
    terms = []
    if "Nose" in names:
        terms.append(points[:, names["Nose"]] - point("Neck", "LShoulder", "RShoulder"))
    feet = ("LBigToe", "RBigToe", "LHeel", "RHeel")
    if all(n in names for n in feet):  # both toes' mean less both heels': no label involved
        toes, heels = (points[:, [names[feet[k]], names[feet[k + 1]]]].mean(axis=1)
                       for k in (0, 2))
        terms.append(toes - heels)
    for t in terms:
        t = t - (t * up).sum(axis=-1, keepdims=True) * up
        forward += np.where(np.isfinite(t), _unit(t), 0.0)
    forward = np.where(np.linalg.norm(forward, axis=-1, keepdims=True) > 0.5, forward, np.nan)
    return _unit(np.cross(up, forward))


def _viterbi(unary: np.ndarray, trans: np.ndarray) -> np.ndarray:
    """Least-cost state sequence: ``unary (F, 2)``, ``trans (F, 2, 2)`` (from f-1 state, to f)."""
    F = unary.shape[0]
    cost = unary[0].copy()
    back = np.zeros((F, 2), dtype=np.int8)
    for f in range(1, F):
        total = cost[:, None] + trans[f]  # (from, to)
        back[f] = np.argmin(total, axis=0)
        cost = total[back[f], [0, 1]] + unary[f]
    states = np.zeros(F, dtype=np.int8)
    states[-1] = int(np.argmin(cost))
    for f in range(F - 1, 0, -1):
        states[f - 1] = back[f, states[f]]
    return states


def repair_swaps(positions: np.ndarray, layout: SkeletonLayout,
                 reliable: np.ndarray | None = None) -> tuple[np.ndarray, PairRepair]:
    """Exchange the twins of every pair in the frames where the take says they are crossed.

    Parameters
    ----------
    positions : (F, J, 3) float, metres
        A triangulated take (NaN where missing), joints of ``layout``.
    layout : SkeletonLayout
        Its twins (:attr:`SkeletonLayout.mirror`) and parents.
    reliable : (F, J) bool, optional
        Points good enough to judge by (default: every point). A pair is judged, and may be
        exchanged, only in the frames where both its points are; a point a few centimetres
        off its joint is as near its twin's place as its own, and "repairing" it is noise.

    Returns
    -------
    positions : (F, J, 3) float64, the pairs exchanged where needed (a copy)
    repair : PairRepair
    """
    pos = np.array(positions, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[2] != 3 or pos.shape[1] != layout.n_joints:
        raise InputError(f"repair_swaps: positions must be (F, {layout.n_joints}, 3) for layout "
                         f"'{layout.name}', got {pos.shape}")
    F, J = pos.shape[:2]
    if reliable is not None and np.shape(reliable) != (F, J):
        raise InputError(f"repair_swaps: reliable must be ({F}, {J}), got {np.shape(reliable)}")
    pairs = _pairs(layout)
    swapped = np.zeros((F, J), dtype=bool)
    if F == 0 or not pairs:
        return pos, PairRepair(swapped, tuple(pairs))
    left_dir = _performer_left(pos, layout)
    mirror = layout.mirror
    for a, b in pairs:
        pa, pb = layout.parents[a], layout.parents[b]
        A, B = pos[:, a], pos[:, b]
        seen = np.isfinite(A).all(axis=-1) & np.isfinite(B).all(axis=-1)
        if reliable is not None:
            seen &= reliable[:, a] & reliable[:, b]
        if seen.sum() < 2:
            continue
        unary = np.zeros((F, 2))
        rigid = layout.joints[a][1:] in _RIGID_WITH_TORSO
        if not rigid and pa >= 0 and pb >= 0 and mirror[pa] == pb and pa != pb:
            P, Q = pos[:, pa], pos[:, pb]  # already straightened
            straight = (np.linalg.norm(A - P, axis=-1), np.linalg.norm(B - Q, axis=-1))
            crossed = (np.linalg.norm(B - P, axis=-1), np.linalg.norm(A - Q, axis=-1))
            for k in range(2):
                # A joint's own parent is the nearer of the two (a knee hangs below its hip):
                # the bone's length is learnt without trusting the labels.
                nearest = np.fmin(straight[k], crossed[k])
                lengths = nearest[np.isfinite(nearest)]
                if lengths.size < 2:
                    continue
                bone = float(np.median(lengths))
                spread = max(1.4826 * float(np.median(np.abs(lengths - bone))),
                             _MIN_BONE_SPREAD_M)
                unary[:, 0] += np.nan_to_num(((straight[k] - bone) / spread) ** 2)
                unary[:, 1] += np.nan_to_num(((crossed[k] - bone) / spread) ** 2)
        else:
            side = ((A - B) * left_dir).sum(axis=-1)  # > 0: the left joint on the left
            excess = np.nan_to_num(np.maximum(np.abs(side) - SIDE_TOLERANCE_M, 0.0)
                                   / SIDE_TOLERANCE_M) ** 2
            unary[:, 0] = np.where(side < 0, excess, 0.0)
            unary[:, 1] = np.where(side > 0, excess, 0.0)
        unary = np.minimum(unary, UNARY_CAP)
        # Transitions link each frame to the last one where the pair was seen.
        idx = np.flatnonzero(seen)
        step = np.concatenate([np.linalg.norm(np.diff(A[idx], axis=0), axis=-1),
                               np.linalg.norm(np.diff(B[idx], axis=0), axis=-1)])
        gaps = np.repeat(np.diff(idx), 2)
        scale = max(float(np.median(step / gaps)) if step.size else 0.0, _MIN_STEP_M)
        trans = np.zeros((idx.size, 2, 2))
        dA, dB = A[idx[1:]], B[idx[1:]]
        pA, pB = A[idx[:-1]], B[idx[:-1]]
        g2 = (scale * np.diff(idx)) ** 2
        keep = (np.sum((dA - pA) ** 2, -1) + np.sum((dB - pB) ** 2, -1)) / g2
        cross = (np.sum((dB - pA) ** 2, -1) + np.sum((dA - pB) ** 2, -1)) / g2
        trans[1:, 0, 0] = trans[1:, 1, 1] = keep
        trans[1:, 0, 1] = trans[1:, 1, 0] = cross
        states = _viterbi(unary[idx], trans).astype(bool)
        flip = idx[states]
        if flip.size:
            pos[flip, a], pos[flip, b] = B[flip].copy(), A[flip].copy()
            swapped[flip, a] = swapped[flip, b] = True
    return pos, PairRepair(swapped, tuple(pairs))


def exchange_pairs(values: np.ndarray, repair: PairRepair, *, frame_axis: int = 0) -> np.ndarray:
    """``values`` recorded per frame and joint with the repaired pairs' joints exchanged (a copy).

    Parameters
    ----------
    values : array, frames on ``frame_axis`` and joints on the axis after it
        E.g. ``(F, J)`` per-joint diagnostics or ``(C, F, J)`` per-observation ones.
    repair : PairRepair
    frame_axis : int
    """
    out = np.array(values, copy=True)
    moved = np.moveaxis(out, (frame_axis, frame_axis + 1), (0, 1))  # a view of ``out``
    for a, b in repair.pairs:
        frames = np.flatnonzero(repair.swapped[:, a])
        if frames.size:
            left = moved[frames, a].copy()
            moved[frames, a] = moved[frames, b]
            moved[frames, b] = left
    return out
