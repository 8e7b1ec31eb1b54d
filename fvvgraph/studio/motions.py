"""The paper's six kinds of motion, cut from real mocap takes by rules over root speed and heading.

The paper animated its avatar with six Mixamo clips (Section 5.1): walk forward (45 frames),
start walking (71), stop walking (72), jump (57), turn 180 degrees (24) and walk in a circle (67).
Here they are found in the long real takes of :func:`fvvgraph.samples.mocap_takes` (30 fps) with
windows of the paper's lengths, from the root's floor speed ``s`` (m/s) and the body's turn rate
``r`` (degrees/s, + = left) of :func:`fvvgraph.detector.segment.root_motion`:

``walk_forward``
    ``s >= 0.6`` in every frame, ``|r| <= 30`` in every frame; the straightest (least summed
    ``|r|``) such window.
``start_walking``
    still (``s < 0.15``) through its first 0.5 s, walking (``s >= 0.6``) through its last 0.5 s,
    turning ``<= 30`` degrees in all; the straightest.
``stop_walking``
    the mirror image: walking through the first 0.5 s, still through the last 0.5 s.
``jump``
    centred on a flight phase: both feet (every foot and toe joint) at least 8 cm above the take's
    floor (its 5th-percentile lowest-foot height) for 3 frames or more; the highest flight.
``turn_180``
    the window whose total turn is closest to 180 degrees (at least 135); if the takes have none,
    ``turn_90`` instead: closest to 90 degrees (at least 60), walking (``s >= 0.6``) in every
    frame, as the takes' turns are made. When poses are shared (below), the
    90-degree turns compete with the 180-degree ones: the paper's 24-frame turn shares poses
    with walking (its Table 1 has AUCs against walking, starting and stopping), while in real
    takes a half turn within 0.8 s is a pivot on the spot, sharing few. The clip keeps the name
    of what it holds (``turn_90``), so it is never compared with the paper's turn as if it were
    one.
``walk_arc``
    ``s >= 0.6`` and ``|r| >= 15`` with one sign in every frame, total turn 60–200 degrees; the
    steadiest (least variance of ``r``). The paper's "walking in a circle".

Every kind but the jump must also be **upright**: the window's mean head height above the
take's floor at least 95 % of the take's walking head height (the 90th percentile over its frames
with ``s >= 0.6``). The paper's clips are one Mixamo character in one upright style; a crouched
walk from a real take would share no pose with the others' walking, whatever the detector does.

The paper chose its motions so that starts, stops, turns and arcs share poses with walking
(Section 5.2). Real takes hold many windows each rule accepts, so once every kind has its rule's
best, each kind in turn (two rounds) takes the accepted window whose poses come closest to the
other kinds' windows: the 10th percentile of its frames' nearest yaw-aligned mean joint distance,
on the mocap skeleton (never the detections, the triangulation or the mesh ground truth), the
rule's own ranking breaking ties. ``share_poses=False`` keeps each rule's own best.

Windows of different kinds never overlap. A kind the takes do not hold is left out (and
:func:`find_motions` says which were found), never replaced by something else. Windows are
searched in every take; ties go to the earliest.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError

__all__ = ["MOTION_KINDS", "PAPER_LENGTHS", "Motion", "cut_motions", "find_motions", "load_takes"]

#: Kinds searched, in the paper's order (Figure 4, Table 1).
MOTION_KINDS = ("walk_forward", "start_walking", "stop_walking", "jump", "turn_180", "walk_arc")
#: The paper's clip lengths, frames at 30 fps (``turn_90`` stands in for ``turn_180``).
PAPER_LENGTHS = {
    "walk_forward": 45,
    "start_walking": 71,
    "stop_walking": 72,
    "jump": 57,
    "turn_180": 24,
    "turn_90": 24,
    "walk_arc": 67,
}

_WALK = 0.6
_STILL = 0.15
_UPRIGHT = 0.95
_FOOT_JOINTS = ("LeftFoot", "LeftToe", "RightFoot", "RightToe")


@dataclass(frozen=True)
class Motion:
    """A window ``[start, stop)`` of take number ``take`` holding one kind of motion.

    ``measure`` is what the rule measured: degrees turned for turns and arcs, metres of flight
    for a jump, summed ``|turn rate|`` (degrees) for straight walks.
    """

    kind: str
    take: int
    take_name: str
    start: int
    stop: int
    measure: float

    def to_dict(self) -> dict[str, object]:
        return {
            "kind": self.kind,
            "take": self.take_name,
            "start": self.start,
            "stop": self.stop,
            "frames": self.stop - self.start,
            "measure": round(self.measure, 3),
        }


def load_takes(paths: Sequence[str] | None = None) -> list[Clip]:
    """The real walking takes (default: :func:`fvvgraph.samples.mocap_takes`) as clips."""
    from fvvgraph.io.bvh import read_bvh

    if paths is None:
        from fvvgraph.samples import mocap_takes

        paths = [str(p) for p in mocap_takes()]
    return [read_bvh(p) for p in paths]


def _windows(x: np.ndarray, width: int) -> np.ndarray:
    return np.lib.stride_tricks.sliding_window_view(x, width)


def _candidates(score: np.ndarray, ok: np.ndarray,
                measure: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    starts = np.flatnonzero(ok)
    return starts, score[starts].astype(np.float64), measure[starts].astype(np.float64)


def _search(kind: str, clip: Clip,
            width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every window of ``kind`` in ``clip``: ``(starts, rank keys, measures)`` (lower key first)."""
    from fvvgraph.detector.segment import root_motion

    none = (np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0))
    if clip.n_frames < width:
        return none
    if kind == "jump":
        return _search_jump(clip, width)
    speed, rate = root_motion(clip)
    sw, rw = _windows(speed, width), _windows(rate, width)
    upright = _windows(_head_height_ratio(clip, speed), width).mean(axis=1) >= _UPRIGHT
    turned = rw.sum(axis=1) / clip.fps  # degrees
    bend = np.abs(rw).sum(axis=1) / clip.fps
    edge = max(1, round(0.5 * clip.fps))
    if kind == "walk_forward":
        ok = (sw.min(axis=1) >= _WALK) & (np.abs(rw).max(axis=1) <= 30) & upright
        return _candidates(bend, ok, bend)
    if kind in ("start_walking", "stop_walking"):
        first, last = sw[:, :edge], sw[:, -edge:]
        if kind == "start_walking":
            ok = (first.max(axis=1) < _STILL) & (last.min(axis=1) >= _WALK)
        else:
            ok = (first.min(axis=1) >= _WALK) & (last.max(axis=1) < _STILL)
        ok &= (np.abs(turned) <= 30) & upright
        return _candidates(bend, ok, bend)
    if kind in ("turn_180", "turn_90"):
        goal, least = (180.0, 135.0) if kind == "turn_180" else (90.0, 60.0)
        miss = np.abs(np.abs(turned) - goal)
        ok = (np.abs(turned) >= least) & upright
        if kind == "turn_90":
            ok &= sw.min(axis=1) >= _WALK
        return _candidates(miss, ok, turned)
    if kind == "walk_arc":
        same_sign = (rw.min(axis=1) >= 15) | (rw.max(axis=1) <= -15)
        ok = (
            (sw.min(axis=1) >= _WALK) & same_sign & (np.abs(turned) >= 60) & (np.abs(turned) <= 200)
            & upright
        )
        return _candidates(rw.var(axis=1), ok, turned)
    raise InputError(f"motion kind: expected one of {[*MOTION_KINDS, 'turn_90']}, got {kind!r}")


def _floor_height(clip: Clip) -> float | None:
    """The take's floor: the 5th percentile of its lowest foot joint's height (None: no feet)."""
    joints = [clip.layout.joints.index(j) for j in _FOOT_JOINTS if j in clip.layout.joints]
    if len(joints) < 2:
        return None
    return float(np.nanpercentile(np.nanmin(clip.positions[:, joints, 1], axis=1), 5))


def _head_height_ratio(clip: Clip, speed: np.ndarray) -> np.ndarray:
    """``(F,)`` head height above the floor over the take's walking head height (1 without a
    head joint, feet or walking frames: nothing to compare with)."""
    floor = _floor_height(clip)
    walking = speed >= _WALK
    if "Head" not in clip.layout.joints or floor is None or not walking.any():
        return np.ones(clip.n_frames)
    height = clip.positions[:, clip.layout.joints.index("Head"), 1] - floor
    typical = float(np.nanpercentile(height[walking], 90))
    return np.nan_to_num(height / typical, nan=0.0) if typical > 0 else np.ones(clip.n_frames)


def _search_jump(clip: Clip, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A window centred on each flight phase; the highest flight first."""
    floor = _floor_height(clip)
    none = (np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0))
    if floor is None:
        return none
    joints = [clip.layout.joints.index(j) for j in _FOOT_JOINTS if j in clip.layout.joints]
    lowest = np.nanmin(clip.positions[:, joints, 1], axis=1)
    flying = lowest - floor >= 0.08
    padded = np.concatenate([[False], flying, [False]])
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    starts, heights = [], []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if b - a < 3:
            continue
        heights.append(float((lowest[a:b] - floor).max()))
        starts.append(int(np.clip((a + b) // 2 - width // 2, 0, clip.n_frames - width)))
    if not starts:
        return none
    h = np.asarray(heights)
    return np.asarray(starts, dtype=np.int64), -h, h


def _pose_sharing(take: Clip, starts: np.ndarray, width: int,
                  chosen: Sequence[Clip]) -> np.ndarray:
    """How closely each window's poses come to the clips already chosen: the 10th percentile over
    its frames of the nearest chosen pose's yaw-aligned mean joint distance (metres, the mocap
    skeleton's: never the detections, the triangulation or the mesh ground truth)."""
    from fvvgraph.detector.matching.distance import frame_distances

    others = np.concatenate([c.positions for c in chosen])
    nearest = np.nanmin(frame_distances(take.positions, others, "paper"), axis=1) / take.n_joints
    return np.array([np.nanpercentile(nearest[k:k + width], 10) for k in starts])


def find_motions(
    takes: Sequence[Clip],
    kinds: Sequence[str] = MOTION_KINDS,
    *,
    lengths: Mapping[str, int] | None = None,
    share_poses: bool = True,
) -> list[Motion]:
    """Find one window of each kind in the takes (rules in the module docstring).

    Parameters
    ----------
    takes : sequence of Clip
        Real takes of the mocap rig, metres, Y up.
    kinds : sequence of str
        From :data:`MOTION_KINDS`.
    lengths : mapping of kind to frames, optional
        Window lengths (default :data:`PAPER_LENGTHS`).
    share_poses : bool
        Among the windows a kind's rule accepts, take the one whose poses come closest to the
        kinds already found (in the order of ``kinds``), as the paper chose its motions to share
        poses with walking; ``False``: the rule's own best (straightest, closest turn, ...).

    Returns
    -------
    list of Motion, in the order of ``kinds``; kinds not found are absent.
    """
    if not takes:
        raise InputError("find_motions: no takes given")
    sizes = {**PAPER_LENGTHS, **(lengths or {})}
    for kind in kinds:
        if kind not in MOTION_KINDS:
            raise InputError(f"motion kind: expected one of {list(MOTION_KINDS)}, got {kind!r}")
    found: dict[str, Motion | None] = {}
    for kind in kinds:
        found[kind] = _find_one(takes, kind, sizes, [m for m in found.values() if m is not None],
                                share_poses=False)
    if share_poses:
        # Two rounds of coordinate descent: each kind in turn takes the accepted window whose
        # poses come closest to the others' current windows (the first round starts from each
        # rule's own best, the second lets the first kinds follow the later ones).
        for _ in range(2):
            for kind in kinds:
                others = [m for k, m in found.items() if k != kind and m is not None]
                if others:
                    found[kind] = _find_one(takes, kind, sizes, others, share_poses=True)
    return [m for m in found.values() if m is not None]


def _find_one(takes: Sequence[Clip], kind: str, sizes: Mapping[str, int],
              others: Sequence[Motion], *, share_poses: bool) -> Motion | None:
    """The window of ``kind`` overlapping none of ``others`` and, with ``share_poses``, sharing
    most poses with them (else the rule's best)."""
    chosen = cut_motions(takes, others) if share_poses and others else []
    found: list[tuple[tuple[float, float, int, int, float], str]] = []
    for name in ([kind, "turn_90"] if kind == "turn_180" else [kind]):
        width = int(sizes[name])
        if width < 3:
            raise InputError(f"motion lengths: {name!r} must be >= 3 frames, got {width}")
        best: tuple[float, float, int, int, float] | None = None
        for t, clip in enumerate(takes):
            starts, keys, measures = _search(name, clip, width)
            free = np.ones(starts.size, dtype=bool)
            for m in others:
                if m.take == t:
                    free &= (starts + width <= m.start) | (starts >= m.stop)
            starts, keys, measures = starts[free], keys[free], measures[free]
            if not starts.size:
                continue
            sharing = (_pose_sharing(clip, starts, width, chosen) if chosen
                       else np.zeros(starts.size))
            # ties (equal sharing, equal key) go to the earliest window and take
            k = int(np.lexsort((starts, keys, sharing))[0])
            hit = (float(sharing[k]), float(keys[k]), t, int(starts[k]), float(measures[k]))
            if best is None or hit[:2] < best[:2]:
                best = hit
        if best is not None:
            found.append((best, name))
            if not chosen:  # the rule's own order: a 180-degree turn if the takes hold one
                break
    if not found:
        return None
    # Sharing poses, a 90-degree turn competes with the 180-degree ones on equal terms (the
    # earlier kind winning a tie): see the module docstring.
    (_, _, t, start, measure), name = min(found, key=lambda hit: hit[0][0])
    return Motion(name, t, takes[t].name, start, start + int(sizes[name]), measure)


def cut_motions(takes: Sequence[Clip], motions: Sequence[Motion]) -> list[Clip]:
    """The clips of ``motions``, named after their kind and labelled with it."""
    return [takes[m.take].slice(m.start, m.stop, name=m.kind, labels=(m.kind,)) for m in motions]
