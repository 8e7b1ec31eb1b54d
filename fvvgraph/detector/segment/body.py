"""The body's measures for the posture, pace and flight rules, in leg lengths and seconds.

* **Leg length** ``L`` (m): hip to knee plus knee to ankle, the median over frames and both legs.
  A layout without a hip-knee-ankle chain has none, and the body rules are not applied.
* **Floor** (m, height): the 5th percentile over frames of the lowest joint's height — the feet's
  joints on the ground, whatever their height above the sole.
* **Standing root height** (m above the floor): the median root height over *upright* frames
  (the trunk's highest joint above 1.3 ``L``), or ``L`` when no frame is upright.
* Per frame, smoothed over ``body_smooth_s``: root and trunk height above the floor in ``L``
  (the trunk is every joint the layout puts on neither side: hips, spine, neck, head), the
  lowest joint's height above the floor in ``L`` (clearance), the root's vertical speed in
  ``sqrt(g L)``, and the mean speed of the joints relative to the root in ``L`` per second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fvvgraph.canonical_math import norm3, ordered_sum
from fvvgraph.clip import Clip
from fvvgraph.conventions import UP_INDEX
from fvvgraph.detector.segment.locomotion import filled_positions, find_joint
from fvvgraph.detector.segment.parameters import SegmentParameters

__all__ = ["GRAVITY", "BodySignals", "body_signals", "leg_length"]

#: Standard gravity, m/s².
GRAVITY = 9.80665

_UPRIGHT_TRUNK = 1.3
_LEGS = (
    (("LeftUpLeg", "LHip", "LeftHip", "LThigh", "LeftThigh", "l_hip", "left_hip"),
     ("LeftLeg", "LKnee", "LeftKnee", "LShin", "LeftShin", "l_knee", "left_knee"),
     ("LeftFoot", "LAnkle", "LeftAnkle", "l_ankle", "left_ankle")),
    (("RightUpLeg", "RHip", "RightHip", "RThigh", "RightThigh", "r_hip", "right_hip"),
     ("RightLeg", "RKnee", "RightKnee", "RShin", "RightShin", "r_knee", "right_knee"),
     ("RightFoot", "RAnkle", "RightAnkle", "r_ankle", "right_ankle")),
)


@dataclass(frozen=True)
class BodySignals:
    """What the body rules read (see the module docstring); per-frame arrays are ``(F,)``."""

    leg_length: float
    floor: float
    standing_root: float
    root_height: np.ndarray
    trunk_height: np.ndarray
    clearance: np.ndarray
    vertical_speed: np.ndarray
    body_speed: np.ndarray


def leg_length(clip: Clip, positions: np.ndarray | None = None) -> float | None:
    """Hip-knee-ankle length (m), median over frames and legs; None without such joints."""
    pos = filled_positions(clip) if positions is None else positions
    joints = clip.layout.joints
    lengths = []
    for names in _LEGS:
        found = [find_joint(joints, n) for n in names]
        if any(j is None for j in found):
            continue
        hip, knee, ankle = (pos[:, j] for j in found)
        lengths.append(norm3(knee - hip) + norm3(ankle - knee))
    if not lengths:
        return None
    value = float(np.median(np.concatenate(lengths)))
    return value if value > 0 else None


def body_signals(clip: Clip, params: SegmentParameters | None = None) -> BodySignals | None:
    """The clip's :class:`BodySignals`, or None if its layout has no legs to measure."""
    from scipy.ndimage import gaussian_filter1d

    p = params or SegmentParameters()
    pos = filled_positions(clip)
    L = leg_length(clip, pos)
    if L is None:
        return None
    sigma = p.body_smooth_s * clip.fps
    root = clip.layout.topological_order[0]
    height = pos[..., UP_INDEX]
    floor = float(np.percentile(height.min(axis=1), 5))
    trunk = [j for j in range(clip.n_joints) if clip.layout.side(j) == "C"] or [root]

    def smooth(x: np.ndarray) -> np.ndarray:
        return gaussian_filter1d(x, sigma, axis=0, mode="nearest") if sigma > 0 else x

    root_height = smooth(height[:, root] - floor) / L
    trunk_height = smooth(height[:, trunk].max(axis=1) - floor) / L
    upright = trunk_height > _UPRIGHT_TRUNK
    standing = float(np.median(root_height[upright])) if upright.any() else 1.0
    clearance = smooth(height.min(axis=1) - floor) / L
    vertical = np.gradient(smooth(height[:, root])) * clip.fps / np.sqrt(GRAVITY * L)
    relative = smooth(pos - pos[:, root : root + 1])
    # summed in joint order (fvvgraph.canonical_math): a value meeting a threshold must not
    # move with the machine's vector width
    body = ordered_sum(norm3(np.gradient(relative, axis=0)).T) / clip.n_joints * clip.fps / L
    return BodySignals(L, floor, standing, root_height, trunk_height, clearance, vertical,
                       smooth(body))
