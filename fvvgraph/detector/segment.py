"""Cut long mocap takes into labelled clips — stand, start, walk, stop, turn — by root motion.

The paper filmed short takes of single actions ("start walking", "walking", "stop walking",
"walk arc"); real mocap sessions are long takes that mix them. This module recovers such clips
from the root's floor-plane speed and the body's heading, with rules a designer can read:

1. The root's floor trajectory is smoothed (Gaussian, ``smooth_s`` seconds) and differentiated:
   speed in m/s. The heading is the body's facing direction, ``cross(left_hip - right_hip, up)``
   (shoulders if the layout has no hips, the direction of travel as a last resort), unwrapped,
   smoothed over ``heading_smooth_s`` seconds and differentiated: turn rate in degrees/s.
2. A frame is *still* below ``stand_speed`` and *moving* above ``walk_speed``; runs of either
   shorter than ``min_run_s`` are ignored. Frames between a still run and the next moving run are
   **start**, between a moving run and the next still run **stop**; still runs are **stand**,
   moving runs **walk** (frames between two runs of the same kind join them). A start lasts until
   the speed reaches ``steady_fraction`` of the following walk's median speed, a stop begins where
   it falls below that fraction of the preceding walk's: acceleration belongs to the start,
   deceleration to the stop.
3. A **turn** is a run of frames whose turn rate exceeds ``turn_rate`` (grown while it exceeds
   ``turn_rate / 2``) lasting ``min_turn_s`` or more and turning at least ``min_turn_deg`` in
   total; it cuts the stand or walk segment it falls in (a turn inside a start or stop stays part
   of it).
4. Segments shorter than ``min_clip_s`` join their longer neighbour; segments longer than
   ``max_clip_s`` are split into equal parts.

Clips are named ``<take>_<label>_<nn>`` (numbered per label in time order) and carry their label.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from fvvgraph.canonical_math import atan2
from fvvgraph.clip import Clip
from fvvgraph.conventions import UP_INDEX
from fvvgraph.errors import InputError

__all__ = [
    "SEGMENT_LABELS",
    "Segment",
    "SegmentParameters",
    "root_motion",
    "segment_frames",
    "segment_take",
]

#: Labels :func:`segment_take` gives, in the order of a typical take.
SEGMENT_LABELS = ("stand", "start", "walk", "stop", "turn")

_LEFT_HIP = ("LeftUpLeg", "LHip", "LeftHip", "LThigh", "LeftThigh", "l_hip")
_RIGHT_HIP = ("RightUpLeg", "RHip", "RightHip", "RThigh", "RightThigh", "r_hip")
_LEFT_SHOULDER = ("LeftArm", "LShoulder", "LeftShoulder", "l_shoulder")
_RIGHT_SHOULDER = ("RightArm", "RShoulder", "RightShoulder", "r_shoulder")


@dataclass(frozen=True)
class SegmentParameters:
    """Thresholds of :func:`segment_frames` (m/s, degrees/s and seconds)."""

    stand_speed: float = 0.15
    walk_speed: float = 0.5
    turn_rate: float = 60.0
    min_turn_deg: float = 60.0
    min_turn_s: float = 0.3
    min_run_s: float = 0.4
    steady_fraction: float = 0.8
    min_clip_s: float = 0.4
    max_clip_s: float = 10.0
    smooth_s: float = 0.2
    heading_smooth_s: float = 0.3


@dataclass(frozen=True)
class Segment:
    """Frames ``[start, stop)`` of a take and their label."""

    start: int
    stop: int
    label: str

    @property
    def n_frames(self) -> int:
        return self.stop - self.start


def _find(layout_joints: tuple[str, ...], names: tuple[str, ...]) -> int | None:
    for name in names:
        if name in layout_joints:
            return layout_joints.index(name)
    return None


def _interpolate_nan(x: np.ndarray) -> np.ndarray:
    """Fill NaN rows of ``x (F, …)`` by linear interpolation (ends held) — for smoothing only."""
    out = np.array(x, dtype=np.float64)
    flat = out.reshape(out.shape[0], -1)
    idx = np.arange(flat.shape[0])
    for k in range(flat.shape[1]):
        ok = np.isfinite(flat[:, k])
        if ok.any() and not ok.all():
            flat[:, k] = np.interp(idx, idx[ok], flat[ok, k])
    return out


def root_motion(
    clip: Clip, params: SegmentParameters | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Root floor speed ``(F,)`` in m/s and turn rate ``(F,)`` in degrees/s (signed, + = left).

    The root is the layout's first root joint; hips (or shoulders) give the facing direction.
    """
    from scipy.ndimage import gaussian_filter1d

    p = params or SegmentParameters()
    joints = clip.layout.joints
    root = clip.layout.topological_order[0]
    pos = _interpolate_nan(clip.positions)
    if not np.isfinite(pos).all():
        raise InputError(f"clip '{clip.name}': a joint is missing in every frame; cannot segment")
    floor = [0, 2] if UP_INDEX == 1 else [0, 1]
    trajectory = gaussian_filter1d(
        pos[:, root][:, floor], p.smooth_s * clip.fps, axis=0, mode="nearest"
    )
    # Canonical arithmetic where a value meets a threshold (fvvgraph.canonical_math): numpy's
    # norm and arctan2 use CPU-dependent kernels, and a cut must not move with the machine.
    step = np.gradient(trajectory, axis=0)
    speed = np.sqrt(step[:, 0] * step[:, 0] + step[:, 1] * step[:, 1]) * clip.fps

    left, right = _find(joints, _LEFT_HIP), _find(joints, _RIGHT_HIP)
    if left is None or right is None:
        left, right = _find(joints, _LEFT_SHOULDER), _find(joints, _RIGHT_SHOULDER)
    up = np.zeros(3)
    up[UP_INDEX] = 1.0
    if left is not None and right is not None:
        facing = np.cross(pos[:, left] - pos[:, right], up)
    else:  # no left/right joints: the direction of travel
        facing = np.zeros_like(pos[:, 0])
        facing[:, floor] = np.gradient(trajectory, axis=0)
    heading = np.unwrap(atan2(facing[:, floor[0]], facing[:, floor[1]]))
    heading = gaussian_filter1d(heading, p.heading_smooth_s * clip.fps, mode="nearest")
    turn_rate = np.degrees(np.gradient(heading)) * clip.fps
    return speed, turn_rate


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open ``[start, stop)`` runs of True in a 1D bool array."""
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def segment_frames(clip: Clip, params: SegmentParameters | None = None) -> list[Segment]:
    """Label every frame of ``clip`` and return the segments, contiguous and covering the clip."""
    p = params or SegmentParameters()
    F = clip.n_frames
    speed, turn_rate = root_motion(clip, p)
    min_run = max(1, round(p.min_run_s * clip.fps))

    # 1. still and moving runs, long enough to count
    runs: list[tuple[int, int, str]] = []
    for kind, mask in (("stand", speed < p.stand_speed), ("walk", speed > p.walk_speed)):
        runs += [(a, b, kind) for a, b in _runs(mask) if b - a >= min_run]
    runs.sort()
    labels = np.empty(F, dtype=object)
    if not runs:
        labels[:] = "stand" if np.median(speed) < p.walk_speed else "walk"
    else:
        for a, b, kind in runs:
            labels[a:b] = kind
        labels[: runs[0][0]] = runs[0][2]
        labels[runs[-1][1] :] = runs[-1][2]
        for _k, ((a0, b0, k0), (a1, b1, k1)) in enumerate(itertools.pairwise(runs)):
            if k0 == k1:
                labels[b0:a1] = k0
            elif k0 == "stand":  # start: on until the walk reaches its steady speed
                steady = p.steady_fraction * np.median(speed[a1:b1])
                reached = np.flatnonzero(speed[a1 : b1 - min_run] >= steady)
                end = a1 + (int(reached[0]) if reached.size else 0)
                labels[b0:end] = "start"
            else:  # stop: from where the walk falls below its steady speed
                steady = p.steady_fraction * np.median(speed[a0:b0])
                below = np.flatnonzero(speed[a0 + min_run : b0] >= steady)
                begin = a0 + min_run + (int(below[-1]) + 1 if below.size else 0)
                labels[begin:a1] = "stop"

    # 2. turns cut stand and walk segments
    fast = np.abs(turn_rate) > p.turn_rate
    turning = np.abs(turn_rate) > p.turn_rate / 2
    for a, b in _runs(fast):
        while a > 0 and turning[a - 1]:
            a -= 1
        while b < F and turning[b]:
            b += 1
        total = abs(math.fsum(turn_rate[a:b].tolist())) / clip.fps
        if b - a >= p.min_turn_s * clip.fps and total >= p.min_turn_deg:
            inside = (labels[a:b] == "stand") | (labels[a:b] == "walk") | (labels[a:b] == "turn")
            labels[a:b][inside] = "turn"

    segments = [Segment(a, b, str(labels[a])) for a, b in _label_runs(labels)]
    segments = _merge_short(segments, max(1, round(p.min_clip_s * clip.fps)))
    return _split_long(segments, max(1, round(p.max_clip_s * clip.fps)))


def _label_runs(labels: np.ndarray) -> list[tuple[int, int]]:
    change = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    bounds = np.concatenate([[0], change, [labels.size]])
    return [(int(a), int(b)) for a, b in itertools.pairwise(bounds)]


def _merge_short(segments: list[Segment], min_frames: int) -> list[Segment]:
    """Join segments shorter than ``min_frames`` to their longer neighbour, shortest first."""
    segs = list(segments)
    while len(segs) > 1:
        k = min(range(len(segs)), key=lambda i: (segs[i].n_frames, i))
        if segs[k].n_frames >= min_frames:
            break
        left = segs[k - 1] if k > 0 else None
        right = segs[k + 1] if k + 1 < len(segs) else None
        into_left = right is None or (left is not None and left.n_frames >= right.n_frames)
        if into_left:
            assert left is not None
            segs[k - 1 : k + 1] = [Segment(left.start, segs[k].stop, left.label)]
        else:
            assert right is not None
            segs[k : k + 2] = [Segment(segs[k].start, right.stop, right.label)]
        # neighbours that now share a label become one segment
        merged: list[Segment] = []
        for s in segs:
            if merged and merged[-1].label == s.label:
                merged[-1] = Segment(merged[-1].start, s.stop, s.label)
            else:
                merged.append(s)
        segs = merged
    return segs


def _split_long(segments: list[Segment], max_frames: int) -> list[Segment]:
    out: list[Segment] = []
    for s in segments:
        parts = -(-s.n_frames // max_frames)
        bounds = np.linspace(s.start, s.stop, parts + 1).round().astype(int)
        out += [Segment(int(a), int(b), s.label) for a, b in itertools.pairwise(bounds)]
    return out


def segment_take(
    clip: Clip, params: SegmentParameters | None = None, *, take: str | None = None
) -> list[Clip]:
    """Cut ``clip`` into labelled clips (see the module docstring for the rules).

    Returns clips named ``<take>_<label>_<nn>`` with ``labels=(label,)``, in time order.
    """
    take = take or clip.name
    counters: dict[str, int] = {}
    clips = []
    for seg in segment_frames(clip, params):
        counters[seg.label] = counters.get(seg.label, 0) + 1
        name = f"{take}_{seg.label}_{counters[seg.label]:02d}"
        clips.append(clip.slice(seg.start, seg.stop, name=name, labels=(seg.label,)))
    return clips
