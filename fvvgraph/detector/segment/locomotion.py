"""Locomotion rules: **stand**, **start**, **walk**, **stop**, **turn**, by root motion.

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
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from fvvgraph.canonical_math import atan2
from fvvgraph.clip import Clip
from fvvgraph.conventions import UP_INDEX
from fvvgraph.detector.segment.parameters import SegmentParameters
from fvvgraph.detector.segment.segments import runs
from fvvgraph.errors import InputError

__all__ = ["FLOOR_AXES", "filled_positions", "find_joint", "interpolate_nan", "locomotion_labels",
           "root_motion"]

#: The two floor-plane axes of a position (the axes other than up).
FLOOR_AXES = [0, 2] if UP_INDEX == 1 else [0, 1]

_LEFT_HIP = ("LeftUpLeg", "LHip", "LeftHip", "LThigh", "LeftThigh", "l_hip", "left_hip")
_RIGHT_HIP = ("RightUpLeg", "RHip", "RightHip", "RThigh", "RightThigh", "r_hip", "right_hip")
_LEFT_SHOULDER = ("LeftArm", "LShoulder", "LeftShoulder", "l_shoulder", "left_shoulder")
_RIGHT_SHOULDER = ("RightArm", "RShoulder", "RightShoulder", "r_shoulder", "right_shoulder")


def find_joint(layout_joints: tuple[str, ...], names: tuple[str, ...]) -> int | None:
    """Index of the first of ``names`` the layout has, or None."""
    for name in names:
        if name in layout_joints:
            return layout_joints.index(name)
    return None


def interpolate_nan(x: np.ndarray) -> np.ndarray:
    """Fill NaN rows of ``x (F, …)`` by linear interpolation (ends held) — for smoothing only."""
    out = np.array(x, dtype=np.float64)
    flat = out.reshape(out.shape[0], -1)
    idx = np.arange(flat.shape[0])
    for k in range(flat.shape[1]):
        ok = np.isfinite(flat[:, k])
        if ok.any() and not ok.all():
            flat[:, k] = np.interp(idx, idx[ok], flat[ok, k])
    return out


def filled_positions(clip: Clip) -> np.ndarray:
    """``(F, J, 3)`` positions with gaps interpolated; refuses a joint missing in every frame."""
    pos = interpolate_nan(clip.positions)
    if not np.isfinite(pos).all():
        raise InputError(f"clip '{clip.name}': a joint is missing in every frame; cannot segment")
    return pos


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
    pos = filled_positions(clip)
    floor = FLOOR_AXES
    trajectory = gaussian_filter1d(
        pos[:, root][:, floor], p.smooth_s * clip.fps, axis=0, mode="nearest"
    )
    # Canonical arithmetic where a value meets a threshold (fvvgraph.canonical_math): numpy's
    # norm and arctan2 use CPU-dependent kernels, and a cut must not move with the machine.
    step = np.gradient(trajectory, axis=0)
    speed = np.sqrt(step[:, 0] * step[:, 0] + step[:, 1] * step[:, 1]) * clip.fps

    left, right = find_joint(joints, _LEFT_HIP), find_joint(joints, _RIGHT_HIP)
    if left is None or right is None:
        left, right = find_joint(joints, _LEFT_SHOULDER), find_joint(joints, _RIGHT_SHOULDER)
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


def locomotion_labels(clip: Clip, speed: np.ndarray, turn_rate: np.ndarray,
                      params: SegmentParameters) -> np.ndarray:
    """``(F,)`` labels stand / start / walk / stop / turn (rules 2 and 3 of the module docstring)
    from ``speed (F,)`` m/s and ``turn_rate (F,)`` degrees/s."""
    p = params
    F = clip.n_frames
    min_run = max(1, round(p.min_run_s * clip.fps))

    # 2. still and moving runs, long enough to count
    found: list[tuple[int, int, str]] = []
    for kind, mask in (("stand", speed < p.stand_speed), ("walk", speed > p.walk_speed)):
        found += [(a, b, kind) for a, b in runs(mask) if b - a >= min_run]
    found.sort()
    labels = np.empty(F, dtype=object)
    if not found:
        labels[:] = "stand" if np.median(speed) < p.walk_speed else "walk"
    else:
        for a, b, kind in found:
            labels[a:b] = kind
        labels[: found[0][0]] = found[0][2]
        labels[found[-1][1] :] = found[-1][2]
        for (a0, b0, k0), (a1, b1, k1) in itertools.pairwise(found):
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

    # 3. turns cut stand and walk segments
    fast = np.abs(turn_rate) > p.turn_rate
    turning = np.abs(turn_rate) > p.turn_rate / 2
    for a, b in runs(fast):
        while a > 0 and turning[a - 1]:
            a -= 1
        while b < F and turning[b]:
            b += 1
        total = abs(math.fsum(turn_rate[a:b].tolist())) / clip.fps
        if b - a >= p.min_turn_s * clip.fps and total >= p.min_turn_deg:
            inside = (labels[a:b] == "stand") | (labels[a:b] == "walk") | (labels[a:b] == "turn")
            labels[a:b][inside] = "turn"
    return labels
